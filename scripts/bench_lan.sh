#!/usr/bin/env bash
# Discovery on the LAN of scripts/run_lan.sh (one network namespace per UAV, UDP only): how long
# each agent's participant takes, from its creation, until every neighbour's writers (and a leader
# agent's reference) have matched, with simple discovery by multicast and with the Discovery
# Server, for 4 UAVs (the square at 200 Hz) and 16 (a generated lattice at 50 Hz). Each case
# flies a short real-time run; the figure is the agents' own log line. Runs as root. Quoted in
# BENCHMARKS.md.
#   scripts/bench_lan.sh [RUNS]     (default 3 runs per case)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
runs=${1:-3}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
sed 's/^rates: .*/rates: {control_hz: 200, integration_hz: 200, log_hz: 10}/' "$root/scenarios/square.yaml" > "$tmp/square4.yaml"
"$build/sim/bsw_generate" --n 16 --control-hz 50 --log-hz 10 --duration 100 --out "$tmp/lattice16.yaml" 2> /dev/null
echo "discovery on the namespace LAN: seconds from each agent's participant creation until its neighbours matched"
printf '%-10s %-8s %5s %8s %8s %8s\n' mode uavs runs median max worst_run
for mode in multicast server; do
  for n in 4 16; do
    scenario=$tmp/square4.yaml
    [ "$n" -eq 16 ] && scenario=$tmp/lattice16.yaml
    all=() worst=()
    for r in $(seq "$runs"); do
      out=$tmp/$mode-$n-$r
      "$root/scripts/run_lan.sh" --no-build --discovery "$mode" --scenario "$scenario" --clock real --duration 3 \
        --domain $((60 + r)) --out "$out" --no-report > "$tmp/run.log" 2>&1 || true
      times=$(cat "$out"/logs/agent_*.log | awk '/discovery took/ { print $(NF - 5) }')
      [ "$(echo "$times" | grep -c .)" -eq "$n" ] || { echo "bench_lan.sh: $mode $n run $r: not every agent discovered its neighbours (see $tmp/run.log)" >&2; cp "$tmp/run.log" /tmp/bench_lan_failed.log; exit 1; }
      all+=($times)
      worst+=("$(echo "$times" | sort -g | tail -1)")
    done
    median=$(printf '%s\n' "${all[@]}" | sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }')
    max=$(printf '%s\n' "${all[@]}" | sort -g | tail -1)
    printf '%-10s %-8s %5s %8.3f %8.3f %8s\n' "$mode" "$n" "$runs" "$median" "$max" "$(printf '%s,' "${worst[@]}" | sed 's/,$//')"
  done
done
