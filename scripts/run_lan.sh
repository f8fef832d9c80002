#!/usr/bin/env bash
# Flies a scenario on a small LAN built on this machine, one host per UAV: a network namespace
# for each agent and one for the ground station (the leader process and the monitor), each with
# a veth link to a Linux bridge, addresses in 10.213.0.0/16 inside the namespaces only (nothing
# is routed off them), every process over UDP only: each host's QoS file is the project's with a
# UDPv4 transport bound to its own LAN address (an interface whitelist) and Fast DDS's built-in
# transports, shared memory included, off. Each host has a second interface on a second bridge
# (10.214.0.0/16) that DDS must not use. Runs as root. Everything it made (namespaces, links,
# processes, the discovery server) is removed when it ends, also on Ctrl-C or a failure.
#
#   scripts/run_lan.sh [--discovery multicast|server] [--name NAME] [run_square.sh options]
#
#   --discovery multicast  simple discovery by multicast on the bridge (default)
#   --discovery server     a Fast DDS Discovery Server (fast-discovery-server) in the ground
#                          namespace at 10.213.0.1:11811, itself on that address only, over UDP;
#                          every participant's QoS file points at it, and an nftables rule in
#                          every namespace drops all multicast, which proves that discovery does
#                          not use it (needs the nftables package)
#   --name NAME            prefix of the namespaces and links (default b<PID>): NAME-g is the
#                          ground station, NAME-u<id> agent <id>'s host, NAME-br the bridge
#   and run_square.sh's options, which go to it: --scenario, --clock, --duration, --out,
#   --domain, --rt-priority, --start-delay, --link-drop, --link-burst, --link-delay,
#   --no-report, --no-build, and --qos-file (here: the QoS file the hosts' files are made from).
#
# Besides the run folder, OUT/logs/lan.txt says what crossed the wire, one line per host:
#   HOST ADDRESS eth0_tx_packets eth0_rx_packets eth1_tx_packets eth1_rx_packets multicast_dropped
# (eth1 is the second, unused interface; multicast_dropped counts the UDP datagrams to a
# multicast address that the nftables rule dropped, - when multicast is allowed), and
# OUT/logs/lan_qos/HOST.xml keeps each host's QoS file (discovery_server.xml the server's).
# Exit status: run_square.sh's (0 every phase passed, 1 a phase failed, 4 lost, 130 interrupted),
# 2 when the LAN cannot be made here.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
discovery=multicast name="b$$" pass=() scenario=$root/scenarios/square.yaml out="" qos_file="" build_first=1
while [ $# -gt 0 ]; do
  case $1 in
    --discovery) discovery=$2; shift 2 ;;
    --name) name=$2; shift 2 ;;
    --scenario) scenario=$2; pass+=("$1" "$2"); shift 2 ;;
    --out) out=$2; shift 2 ;;
    --qos-file) qos_file=$2; shift 2 ;;
    --no-build) build_first=0; pass+=("$1"); shift ;;
    --netns-prefix|--qos-dir) echo "run_lan.sh: $1 is this script's to set" >&2; exit 2 ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    --no-report) pass+=("$1"); shift ;;
    --clock|--duration|--domain|--rt-priority|--start-delay|--link-drop|--link-burst|--link-delay)
      [ $# -ge 2 ] || { echo "run_lan.sh: $1 needs a value (see --help)" >&2; exit 2; }
      pass+=("$1" "$2"); shift 2 ;;
    *) echo "run_lan.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case $discovery in multicast|server) ;; *) echo "run_lan.sh: --discovery must be multicast or server" >&2; exit 2 ;; esac
[ "$(id -u)" -eq 0 ] || { echo "run_lan.sh: needs root (network namespaces, veth links, a bridge)" >&2; exit 2; }
command -v ip > /dev/null || { echo "run_lan.sh: needs iproute2 (ip); scripts/setup.sh installs it" >&2; exit 2; }
if [ "$discovery" = server ]; then
  command -v nft > /dev/null || { echo "run_lan.sh: --discovery server blocks multicast with nftables: install it (scripts/setup.sh)" >&2; exit 2; }
  command -v fast-discovery-server > /dev/null || { echo "run_lan.sh: needs fast-discovery-server (package fastdds-tools)" >&2; exit 2; }
fi
[ ${#name} -le 8 ] && [[ "$name" =~ ^[a-z][a-z0-9]*$ ]] || { echo "run_lan.sh: --name: 1-8 lower-case letters and digits, from a letter (link names are at most 15 characters)" >&2; exit 2; }
[ -f "$scenario" ] || { echo "run_lan.sh: $scenario: no such file" >&2; exit 2; }
[ "$build_first" -eq 1 ] && "$root/scripts/build.sh"
[ -n "$qos_file" ] || qos_file=$build/share/bearingswarm/bearingswarm_qos.xml
[ -f "$qos_file" ] || { echo "run_lan.sh: $qos_file: no such QoS file" >&2; exit 2; }
ids=$("$build/sim/bsw_simulate" "$scenario" --describe --log-level error | cut -d' ' -f1) || exit 2
[ -n "$out" ] || out=$root/runs/lan-$discovery-$(date +%Y%m%d-%H%M%S)
mkdir -p "$out/logs/lan_qos"

# ---------------------------------------------------------------- teardown, on every exit
made_ns=() made_links=() server=""
teardown() {
  local ns p
  trap - EXIT INT TERM
  if [ -n "$server" ]; then kill -TERM "$server" 2> /dev/null || true; wait "$server" 2> /dev/null || true; fi
  for ns in "${made_ns[@]}"; do
    # Anything still running in a namespace (a process run_square.sh could not stop) goes first.
    for p in $(ip netns pids "$ns" 2> /dev/null); do kill -KILL "$p" 2> /dev/null || true; done
    ip netns del "$ns" 2> /dev/null || true
  done
  for l in "${made_links[@]}"; do ip link del "$l" 2> /dev/null || true; done
}
trap teardown EXIT
trap 'exit 130' INT TERM   # while the LAN is being made; replaced below

# ---------------------------------------------------------------- the LAN
# Host k (0: the ground station, then the agents in the scenario's order) is 10.213.A.B on eth0
# and 10.214.A.B on eth1, A = k / 250 and B = k % 250 + 1: the ground station is 10.213.0.1.
address() { echo "$1.$(( $2 / 250 )).$(( $2 % 250 + 1 ))"; }
bridge() {
  ip link add "$1" type bridge
  made_links+=("$1")
  # The bridge only forwards: no address, no multicast snooping (every port gets every group).
  echo 0 > "/sys/class/net/$1/bridge/multicast_snooping"
  echo 1 > "/proc/sys/net/ipv6/conf/$1/disable_ipv6"   # no IPv6 chatter on the LAN
  ip link set "$1" up
}
bridge "$name-br"
bridge "$name-b2"
hosts=(g) k=0
for id in $ids; do hosts+=("u$id"); done
for h in "${hosts[@]}"; do
  ns=$name-$h
  ip netns add "$ns"
  made_ns+=("$ns")
  ip -n "$ns" link set lo up
  ip netns exec "$ns" sysctl -q -w net.ipv6.conf.all.disable_ipv6=1 net.ipv6.conf.default.disable_ipv6=1
  for side in 0 1; do
    link=$name-$k-$side
    ip link add "$link" type veth peer name "eth$side" netns "$ns"
    made_links+=("$link")
    ip link set "$link" master "$([ $side -eq 0 ] && echo "$name-br" || echo "$name-b2")"
    echo 1 > "/proc/sys/net/ipv6/conf/$link/disable_ipv6"
    ip link set "$link" up
    ip -n "$ns" addr add "$(address "10.$((213 + side))" "$k")/16" dev "eth$side"
    ip -n "$ns" link set "eth$side" up
  done
  ip -n "$ns" route add 224.0.0.0/4 dev eth0   # multicast leaves by the LAN interface
  if [ "$discovery" = server ]; then
    ip netns exec "$ns" nft -f - <<EOF
table inet bsw_lan {
  counter multicast {}
  chain out {
    type filter hook output priority 0;
    ip daddr 224.0.0.0/4 meta l4proto udp counter name multicast drop
    ip daddr 224.0.0.0/4 drop
  }
}
EOF
  fi
  # The host's QoS file: the project's, with a UDPv4 transport on this host's LAN address only,
  # no built-in transport, and in server mode the discovery server as the only discovery peer.
  /usr/bin/python3 - "$qos_file" "$out/logs/lan_qos/$h.xml" "$(address 10.213 "$k")" "$discovery" "$(address 10.213 0)" <<'EOF'
import sys
src, dst, addr, discovery, server = sys.argv[1:]
text = open(src).read()
def insert(after, block):
    global text
    if text.count(after) != 1:
        sys.exit(f"run_lan.sh: {src}: cannot find '{after}' once: is it the project's QoS file?")
    text = text.replace(after, after + block)
insert("<profiles>", f"""
    <!-- run_lan.sh: this host's LAN address only, over UDP; no shared memory. -->
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>bsw_lan_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>{addr}</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>""")
insert('<participant profile_name="bsw.participant">\n      <rtps>', """
        <userTransports><transport_id>bsw_lan_udp</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>""")
if discovery == "server":
    # The server's GUID prefix is fast-discovery-server's for -i 0.
    insert("<discovery_config>", f"""
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>{server}</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>""")
open(dst, "w").write(text)
EOF
  k=$((k + 1))
done
if [ "$discovery" = server ]; then
  # The server, too, on the ground station's LAN address only, over UDP: with its default
  # transports it announces every interface and shared memory, and clients bound to one interface
  # (Fast DDS 2.9) then barely exchange anything (measured: about 500 datagrams a host in 60 s,
  # the lockstep stuck at step 0).
  cat > "$out/logs/lan_qos/discovery_server.xml" <<EOF
<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>bsw_lan_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>$(address 10.213 0)</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="bsw.discovery_server" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>bsw_lan_udp</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin><discovery_config><discoveryProtocol>SERVER</discoveryProtocol></discovery_config></builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
EOF
  ip netns exec "$name-g" fast-discovery-server -i 0 -l "$(address 10.213 0)" -p 11811 -x "$out/logs/lan_qos/discovery_server.xml" \
    > "$out/logs/discovery_server.log" 2>&1 &
  server=$!
fi
echo "run_lan.sh: ${#hosts[@]} hosts on bridge $name-br (10.213.0.0/16): ground $name-g at $(address 10.213 0), agents $(echo $ids | tr '\n' ' ')in $name-u<id>; discovery: $discovery"

# ---------------------------------------------------------------- the flight
# run_square.sh runs in the background so that a signal to this script reaches it too, as SIGTERM
# (a background job of a script ignores SIGINT): it stops every process and writes the run
# folder, and the LAN goes after it.
rc=0
BUILD_DIR=$build "$root/scripts/run_square.sh" "${pass[@]}" --no-build --out "$out" --netns-prefix "$name" --qos-dir "$out/logs/lan_qos" &
flight=$!
trap 'kill -TERM "$flight" 2> /dev/null || true' INT TERM
while :; do
  set +e
  wait "$flight"
  rc=$?
  set -e
  kill -0 "$flight" 2> /dev/null || break   # a signal ended the wait: wait again
done
if [ -n "$server" ] && ! kill -0 "$server" 2> /dev/null; then
  echo "run_lan.sh: the discovery server is no longer running (see $out/logs/discovery_server.log)" >&2
  [ "$rc" -eq 0 ] && rc=1
fi

# ---------------------------------------------------------------- what crossed the wire
k=0
for h in "${hosts[@]}"; do
  ns=$name-$h
  stats=()
  for side in 0 1; do
    for dir in tx rx; do stats+=("$(ip netns exec "$ns" cat "/sys/class/net/eth$side/statistics/${dir}_packets")"); done
  done
  dropped=-
  [ "$discovery" = server ] && dropped=$(ip netns exec "$ns" nft list counter inet bsw_lan multicast | awk '/packets/ {print $2}')
  echo "$h $(address 10.213 "$k") ${stats[*]} $dropped"
  k=$((k + 1))
done > "$out/logs/lan.txt"
echo "run_lan.sh: packets per host (eth0 tx rx, the unused eth1 tx rx, multicast dropped): $out/logs/lan.txt"
exit "$rc"
