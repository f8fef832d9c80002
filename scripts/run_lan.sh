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
#   --loss P               every UAV host drops P % of the UDP datagrams it sends and of those it
#                          receives, at random (nftables numgen; P an integer 0-100). In real
#                          time the default common start is then P/2 s later: discovery's lost
#                          datagrams are resent only once a second (Fast DDS), and at 20 % the
#                          monitor took up to 4.1 s to match every agent, an agent up to 9 s
#                          to match its neighbours (10 runs: BENCHMARKS.md, "Discovery under loss")
#   --cut HOST:AT:FOR      takes HOST's LAN interface down AT seconds into the flight (after the
#                          common start in real time, after the launch under the simulated clock)
#                          and up again FOR seconds later; HOST is g (the ground station) or u<id>;
#                          repeatable. The other hosts forget its hardware address when it goes,
#                          so its return comes with the burst of what they queued for it (README,
#                          "A host's return comes in a burst"). What happened when:
#                          OUT/logs/lan_events.txt
#   and run_square.sh's options, which go to it: --scenario, --clock, --duration, --out,
#   --domain, --rt-priority, --start-delay, --link-drop, --link-burst, --link-delay, --secure,
#   --no-report, --no-build, and --qos-file (here: the QoS file the hosts' files are made from).
#
# Besides the run folder, OUT/logs/lan.txt says what crossed the wire, one line per host:
#   HOST ADDRESS eth0_tx_packets eth0_rx_packets eth1_tx_packets eth1_rx_packets multicast_dropped loss_out loss_in overflow
# (eth1 is the second, unused interface; multicast_dropped counts the UDP datagrams to a
# multicast address that the nftables rule dropped, - when multicast is allowed; loss_out and
# loss_in the datagrams --loss dropped on their way out and in, - without it; eth0_tx counts the
# datagrams that left, eth0_rx those that arrived, before the input rule; overflow the UDP
# datagrams that arrived to a full socket receive buffer and were dropped), and
# OUT/logs/lan_qos/HOST.xml keeps each host's QoS file (discovery_server.xml the server's).
# Exit status: run_square.sh's (0 every phase passed, 1 a phase failed, 4 lost, 130 interrupted),
# 2 when the LAN cannot be made here.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
discovery=multicast name="b$$" pass=() scenario=$root/scenarios/square.yaml out="" qos_file="" build_first=1
loss=0 cuts=() clock=sim start_delay="" secure=""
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
    --loss) loss=$2; shift 2 ;;
    --cut) cuts+=("$2"); shift 2 ;;
    --clock) clock=$2; pass+=("$1" "$2"); shift 2 ;;
    --start-delay) start_delay=$2; shift 2 ;;
    --secure) secure=$2; pass+=("$1" "$2"); shift 2 ;;
    --duration|--domain|--rt-priority|--link-drop|--link-burst|--link-delay)
      [ $# -ge 2 ] || { echo "run_lan.sh: $1 needs a value (see --help)" >&2; exit 2; }
      pass+=("$1" "$2"); shift 2 ;;
    *) echo "run_lan.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case $discovery in multicast|server) ;; *) echo "run_lan.sh: --discovery must be multicast or server" >&2; exit 2 ;; esac
if [ -n "$secure" ] && [ "$discovery" = server ]; then
  # Measured with Fast DDS 2.9.1: a server holding an identity of the swarm (its GUID prefix then
  # derives from its certificate, which the clients were given) matched no client; each logged
  # "Security manager returns an error" for the server's secure builtin endpoints.
  echo "run_lan.sh: --secure works with simple discovery only: Fast DDS 2.9's Discovery Server does not serve a secured swarm (README, \"Credentials\")" >&2
  exit 2
fi
[ "$(id -u)" -eq 0 ] || { echo "run_lan.sh: needs root (network namespaces, veth links, a bridge)" >&2; exit 2; }
command -v ip > /dev/null || { echo "run_lan.sh: needs iproute2 (ip); scripts/setup.sh installs it" >&2; exit 2; }
if [ "$discovery" = server ]; then
  command -v nft > /dev/null || { echo "run_lan.sh: --discovery server blocks multicast with nftables: install it (scripts/setup.sh)" >&2; exit 2; }
  command -v fast-discovery-server > /dev/null || { echo "run_lan.sh: needs fast-discovery-server (package fastdds-tools)" >&2; exit 2; }
fi
[[ "$loss" =~ ^[0-9]+$ ]] && [ "$loss" -le 100 ] || { echo "run_lan.sh: --loss: an integer percentage, 0-100" >&2; exit 2; }
for c in "${cuts[@]}"; do
  [[ "$c" =~ ^(g|u[0-9]+):[0-9]+(\.[0-9]+)?:[0-9]+(\.[0-9]+)?$ ]] || { echo "run_lan.sh: --cut $c: expected HOST:AT:FOR, HOST g or u<id>, AT and FOR in seconds" >&2; exit 2; }
done
[ ${#name} -le 8 ] && [[ "$name" =~ ^[a-z][a-z0-9]*$ ]] || { echo "run_lan.sh: --name: 1-8 lower-case letters and digits, from a letter (link names are at most 15 characters)" >&2; exit 2; }
[ -f "$scenario" ] || { echo "run_lan.sh: $scenario: no such file" >&2; exit 2; }
[ "$build_first" -eq 1 ] && "$root/scripts/build.sh"
[ -n "$qos_file" ] || qos_file=$build/share/bearingswarm/bearingswarm_qos.xml
[ -f "$qos_file" ] || { echo "run_lan.sh: $qos_file: no such QoS file" >&2; exit 2; }
ids=$("$build/sim/bsw_simulate" "$scenario" --describe --log-level error | cut -d' ' -f1) || exit 2
for c in "${cuts[@]}"; do
  h=${c%%:*}
  [ "$h" = g ] || echo "$ids" | grep -qx "${h#u}" || { echo "run_lan.sh: --cut $c: the scenario has no agent ${h#u}" >&2; exit 2; }
done
# The common start of a real-time flight: run_square.sh's default delay, given to it explicitly so
# that the cuts know when the flight starts.
if [ "$clock" = real ]; then
  n_agents=$(echo "$ids" | wc -w)
  # run_square.sh's default, with its 0.7 s between secured processes' launches and 20 s for the
  # silent pairs' mend, and P/2 s more under --loss P (discovery's resends).
  [ -n "$start_delay" ] || start_delay=$(echo "$(( 4 + n_agents * n_agents / 40 )) + $([ -n "$secure" ] && echo "0.7 * ($n_agents + 2) + 20" || echo 0) + $loss / 2" | bc -l)
  pass+=(--start-delay "$start_delay")
fi
[ -n "$out" ] || out=$root/runs/lan-$discovery-$(date +%Y%m%d-%H%M%S)
mkdir -p "$out/logs/lan_qos"

# ---------------------------------------------------------------- teardown, on every exit
made_ns=() made_links=() server="" cutters=()
teardown() {
  local ns p
  trap - EXIT INT TERM
  for p in "${cutters[@]}"; do kill -TERM "$p" 2> /dev/null || true; done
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
# Every host's UDP sockets may hold 4 MiB of datagrams (Fast DDS's receiveBufferSize; see the
# QoS files below). The kernel grants at most net.core.rmem_max.
rcvbuf=4194304
rmem_max=$(cat /proc/sys/net/core/rmem_max)
[ "$rmem_max" -ge "$rcvbuf" ] || echo "run_lan.sh: warning: net.core.rmem_max is $rmem_max bytes, so each socket gets that much, not $rcvbuf: a host back from a cut may lose part of the burst its peers send it (sysctl -w net.core.rmem_max=$rcvbuf)" >&2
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
host_index() { local i; for i in "${!hosts[@]}"; do [ "${hosts[$i]}" = "$1" ] && echo "$i" && return; done; }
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
  if [ "$loss" -gt 0 ] && [ "$h" != g ]; then
    ip netns exec "$ns" nft -f - <<EOF
table inet bsw_loss {
  counter dropped_in {}
  counter dropped_out {}
  chain in { type filter hook input priority 0; meta l4proto udp numgen random mod 100 < $loss counter name dropped_in drop; }
  chain out { type filter hook output priority 0; meta l4proto udp numgen random mod 100 < $loss counter name dropped_out drop; }
}
EOF
  fi
  # The host's QoS file: the project's, with a UDPv4 transport on this host's LAN address only,
  # no built-in transport, and in server mode the discovery server as the only discovery peer.
  /usr/bin/python3 - "$qos_file" "$out/logs/lan_qos/$h.xml" "$(address 10.213 "$k")" "$discovery" "$(address 10.213 0)" "$rcvbuf" <<'EOF'
import sys
src, dst, addr, discovery, server, rcvbuf = sys.argv[1:]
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
        <!-- A host back on the LAN gets, in one burst, the datagrams its peers' kernels queued
             while they looked its address up again (ARP): at the default 208 KiB the ground
             station's socket overflowed on the return of a 5 s cut. The kernel caps this at
             net.core.rmem_max. -->
        <receiveBufferSize>{rcvbuf}</receiveBufferSize>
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
t_launch=$(date +%s.%N)
BUILD_DIR=$build "$root/scripts/run_square.sh" "${pass[@]}" --no-build --out "$out" --netns-prefix "$name" --qos-dir "$out/logs/lan_qos" &
flight=$!
# The cuts: each in the background, on the wall clock from the flight's start.
t_flight=$(echo "$t_launch + ${start_delay:-0}" | bc -l)
: > "$out/logs/lan_events.txt"
for c in "${cuts[@]}"; do
  IFS=: read -r h at for <<< "$c"
  (
    # Sleeps in the background, so that the teardown's SIGTERM ends this at once (with its sleep).
    trap 'kill $! 2> /dev/null; exit 0' TERM
    sleep "$(echo "$t_flight + $at - $(date +%s.%N)" | bc -l | sed 's/^-.*/0/')" & wait $!
    ip -n "$name-$h" link set eth0 down
    echo "$h down $(echo "$(date +%s.%N) - $t_flight" | bc -l)" >> "$out/logs/lan_events.txt"
    # The other hosts forget its hardware address, as they do over a longer outage (or over a
    # short one, depending on where their ARP entry was in its cycle): they queue what they send
    # it while they look it up again, and send the queue in one burst when it is back. Every cut
    # ends with that burst, the worst case of a real LAN, instead of by chance.
    for o in "${hosts[@]}"; do
      [ "$o" = "$h" ] || ip -n "$name-$o" neigh flush to "$(address 10.213 "$(host_index "$h")")" 2> /dev/null || true
    done
    # Up FOR seconds after the planned down, however long the flush took (on a loaded machine,
    # a third of a second).
    sleep "$(echo "$t_flight + $at + $for - $(date +%s.%N)" | bc -l | sed 's/^-.*/0/')" & wait $!
    ip -n "$name-$h" link set eth0 up
    echo "$h up $(echo "$(date +%s.%N) - $t_flight" | bc -l)" >> "$out/logs/lan_events.txt"
  ) &
  cutters+=($!)
done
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
  dropped=- lost=
  [ "$discovery" = server ] && dropped=$(ip netns exec "$ns" nft list counter inet bsw_lan multicast | awk '/packets/ {print $2}')
  if [ "$loss" -gt 0 ] && [ "$h" != g ]; then
    lost="$(ip netns exec "$ns" nft list counter inet bsw_loss dropped_out | awk '/packets/ {print $2}') $(ip netns exec "$ns" nft list counter inet bsw_loss dropped_in | awk '/packets/ {print $2}')"
  else
    lost="- -"
  fi
  # Datagrams the kernel dropped because a socket's receive buffer was full (/proc/net/snmp).
  overflow=$(ip netns exec "$ns" awk '/^Udp:/ { if (!n) { for (i = 1; i <= NF; i++) col[$i] = i; n = 1 } else print $col["RcvbufErrors"] }' /proc/net/snmp)
  echo "$h $(address 10.213 "$k") ${stats[*]} $dropped $lost $overflow"
  k=$((k + 1))
done > "$out/logs/lan.txt"
echo "run_lan.sh: packets per host (eth0 tx rx, the unused eth1 tx rx, multicast dropped, lost to --loss out and in, socket overflows): $out/logs/lan.txt"
exit "$rc"
