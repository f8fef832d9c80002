#!/usr/bin/env bash
# Makes (or brings up to date) the DDS-Security credentials of a scenario's swarm with openssl:
# the swarm's CA, one identity per agent, one for the leader process, the monitor and the
# operator (bsw_command), the governance and one permissions document per identity, signed by
# the CA (the grants: idl/dds/permissions.hpp; docs/security.md).
#
#   scripts/make_credentials.sh --scenario FILE --out DIR [--days N] [--revoke IDENTITY]...
#                               [--rotate] [--no-build]
#
#   --scenario FILE    the swarm: its agents and graph decide who may publish and read what
#   --out DIR          the credentials directory; run again on the same DIR after the scenario
#                      changed (a UAV added or removed): the CA and every existing key are kept,
#                      new identities get theirs, and every permissions document is signed again
#   --days N           certificates and permissions valid for N days (default 365)
#   --revoke ID        revoke identity ID's certificate (a lost or stolen UAV): the CA lists it
#                      in DIR/ca/crl.pem, which every participant checks; if ID is still in the
#                      scenario it gets a new key and certificate (its replacement). Repeatable
#   --rotate           new keys and certificates for every identity (the CA is kept); the old
#                      certificates are revoked
#   --no-build         use the build folder's bsw_permissions as it is
#
# The layout (dds/security.hpp): DIR/ca/ca.pem, DIR/ca/crl.pem and DIR/governance.p7s go to every
# host; DIR/<identity>/ (cert.pem, key.pem, permissions.p7s) only to the host of that identity.
# DIR/ca/ca.key signs everything: keep it off the hosts.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
scenario="" out="" days=365 rotate=0 build_first=1 revoke=()
while [ $# -gt 0 ]; do
  case $1 in
    --scenario) scenario=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --days) days=$2; shift 2 ;;
    --revoke) revoke+=("$2"); shift 2 ;;
    --rotate) rotate=1; shift ;;
    --no-build) build_first=0; shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "make_credentials.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[ -n "$scenario" ] && [ -n "$out" ] || { echo "make_credentials.sh: --scenario and --out are required (see --help)" >&2; exit 2; }
[ -f "$scenario" ] || { echo "make_credentials.sh: $scenario: no such file" >&2; exit 2; }
[[ "$days" =~ ^[1-9][0-9]*$ ]] || { echo "make_credentials.sh: --days must be a positive number" >&2; exit 2; }
command -v openssl > /dev/null || { echo "make_credentials.sh: openssl is not installed (apt-get install openssl)" >&2; exit 2; }
if [ "$build_first" = 1 ]; then "$root/scripts/build.sh" > /dev/null; fi
[ -x "$build/idl/bsw_permissions" ] || { echo "make_credentials.sh: $build/idl/bsw_permissions is not built" >&2; exit 2; }
mkdir -p "$out"
dir=$(cd "$out" && pwd)
ca=$dir/ca
quiet() { local log; log=$("$@" 2>&1) || { echo "make_credentials.sh: failed: $*" >&2; echo "$log" >&2; exit 1; }; }

# The CA: a self-signed EC P-256 certificate and a small openssl ca database (index, serials,
# the revocation list's number).
if [ ! -f "$ca/ca.key" ]; then
  mkdir -p "$ca/issued"
  : > "$ca/index.txt"
  echo 1000 > "$ca/serial"
  echo 1000 > "$ca/crlnumber"
  cat > "$ca/ca.cnf" <<CNF
[ ca ]
default_ca = bsw
[ bsw ]
dir = $ca
database = \$dir/index.txt
new_certs_dir = \$dir/issued
serial = \$dir/serial
crlnumber = \$dir/crlnumber
certificate = \$dir/ca.pem
private_key = \$dir/ca.key
default_md = sha256
default_crl_days = $days
policy = policy_swarm
unique_subject = no
copy_extensions = none
[ policy_swarm ]
organizationName = supplied
commonName = supplied
[ identity ]
basicConstraints = critical, CA:FALSE
keyUsage = critical, digitalSignature, keyAgreement
CNF
  quiet openssl ecparam -name prime256v1 -genkey -noout -out "$ca/ca.key"
  chmod 600 "$ca/ca.key"
  quiet openssl req -x509 -new -key "$ca/ca.key" -sha256 -days "$days" -subj "/O=BearingSwarm/CN=BearingSwarm CA" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature" -out "$ca/ca.pem"
  echo "make_credentials.sh: new CA in $ca"
fi

issue() {  # issue ID: a new key and a certificate for identity ID
  local id=$1 d=$dir/$1
  mkdir -p "$d"
  quiet openssl ecparam -name prime256v1 -genkey -noout -out "$d/key.pem"
  chmod 600 "$d/key.pem"
  quiet openssl req -new -key "$d/key.pem" -subj "/O=BearingSwarm/CN=$id" -out "$d/cert.csr"
  quiet openssl ca -batch -config "$ca/ca.cnf" -extensions identity -days "$days" -notext -in "$d/cert.csr" -out "$d/cert.pem"
  rm -f "$d/cert.csr"
}

for id in "${revoke[@]}"; do
  [ -f "$dir/$id/cert.pem" ] || { echo "make_credentials.sh: --revoke $id: no certificate $dir/$id/cert.pem" >&2; exit 2; }
  quiet openssl ca -config "$ca/ca.cnf" -revoke "$dir/$id/cert.pem"
  rm -f "$dir/$id/cert.pem" "$dir/$id/key.pem"
  echo "make_credentials.sh: revoked $id"
done
# The revocation list, always there (empty at first), so that every participant checks it (each
# identity's third-party profile names it only if it exists); written again below, after --rotate.
quiet openssl ca -config "$ca/ca.cnf" -gencrl -out "$ca/crl.pem"
"$build/idl/bsw_permissions" --scenario "$scenario" --out "$dir" --days "$days"
issued=0
while read -r id; do
  if [ "$rotate" = 1 ] && [ -f "$dir/$id/cert.pem" ]; then quiet openssl ca -config "$ca/ca.cnf" -revoke "$dir/$id/cert.pem"; fi
  if [ "$rotate" = 1 ] || [ ! -f "$dir/$id/key.pem" ] || [ ! -f "$dir/$id/cert.pem" ]; then issue "$id"; issued=$((issued + 1)); fi
  quiet openssl smime -sign -in "$dir/$id/permissions.xml" -text -out "$dir/$id/permissions.p7s" -signer "$ca/ca.pem" -inkey "$ca/ca.key"
done < "$dir/identities.txt"
quiet openssl smime -sign -in "$dir/governance.xml" -text -out "$dir/governance.p7s" -signer "$ca/ca.pem" -inkey "$ca/ca.key"
quiet openssl ca -config "$ca/ca.cnf" -gencrl -out "$ca/crl.pem"
echo "make_credentials.sh: $(wc -l < "$dir/identities.txt") identities in $dir ($issued new keys); every host gets ca/ca.pem, ca/crl.pem and governance.p7s, each its own <identity>/ folder; ca/ca.key stays off the hosts"
