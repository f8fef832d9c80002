#!/usr/bin/env bash
# Discovery on the LAN of scripts/run_lan.sh (one network namespace per UAV, UDP only): how long
# each agent's participant takes, from its creation, until every neighbour's writers (and a leader
# agent's reference) have matched, with simple discovery by multicast and with the Discovery
# Server, for 4 UAVs (the square at 200 Hz) and 16 (a generated lattice at 50 Hz). Each case
# flies a short real-time run (3 s; 15 s secured); the figure is the agents' own log line, at the
# common start or, for an agent that had not found every neighbour by then, in flight
# ("incomplete": runs in which an agent never did, left out of the figures; their logs are kept in
# /tmp/bench_lan_incomplete_*; "mended": participants made anew for a silent pair, over all the
# runs). Runs as root. Quoted in BENCHMARKS.md.
#   scripts/bench_lan.sh [RUNS] [--modes "multicast server"] [--secure]
#   (default 3 runs per case, both modes; --secure: every process under DDS-Security, with
#   credentials made for each scenario, simple discovery only)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
runs=3 modes="multicast server" secure=0 seconds=3
while [ $# -gt 0 ]; do
  case $1 in
    --modes) modes=$2; shift 2 ;;
    --secure) secure=1; shift ;;
    [0-9]*) runs=$1; shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "bench_lan.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
sed 's/^rates: .*/rates: {control_hz: 200, integration_hz: 200, log_hz: 10}/' "$root/scenarios/square.yaml" > "$tmp/square4.yaml"
"$build/sim/bsw_generate" --n 16 --control-hz 50 --log-hz 10 --duration 100 --out "$tmp/lattice16.yaml" 2> /dev/null
secure_opts=()
if [ "$secure" = 1 ]; then
  seconds=15  # a secured pair may take seconds to authenticate: the agents say when, in flight
  for s in square4 lattice16; do
    BUILD_DIR=$build "$root/scripts/make_credentials.sh" --scenario "$tmp/$s.yaml" --out "$tmp/creds_$s" --no-build > /dev/null 2>&1
  done
fi
echo "discovery on the namespace LAN: seconds from each agent's participant creation until its neighbours matched"
printf '%-10s %-8s %5s %10s %8s %8s %8s %s\n' mode uavs runs incomplete median max mended worst_run
for mode in $modes; do
  for n in 4 16; do
    scenario=$tmp/square4.yaml
    [ "$n" -eq 16 ] && scenario=$tmp/lattice16.yaml
    [ "$secure" = 1 ] && secure_opts=(--secure "$tmp/creds_$(basename "$scenario" .yaml)")
    all=() worst=() incomplete=0 mended=0
    for r in $(seq "$runs"); do
      out=$tmp/$mode-$n-$r
      "$root/scripts/run_lan.sh" --no-build --discovery "$mode" --scenario "$scenario" --clock real --duration "$seconds" \
        --domain $((60 + r)) --out "$out" --no-report "${secure_opts[@]}" > "$tmp/run.log" 2>&1 || true
      times=$(cat "$out"/logs/agent_*.log | awk '/discovery took/ { print $(NF - 5) }')
      # Participants made anew for a silent pair (secured: bsw_agent's and bsw_monitor's mend).
      mended=$((mended + $(cat "$out"/logs/agent_*.log "$out"/logs/monitor.log | grep -c "participant anew" || true)))
      if [ "$(echo "$times" | grep -c .)" -ne "$n" ]; then
        # An agent that never found every neighbour (it says so at the start and flies on).
        keep=/tmp/bench_lan_incomplete_${mode}_${n}_$r
        rm -rf "$keep"; cp -r "$out/logs" "$keep"; cp "$tmp/run.log" "$keep/run_lan.log"
        echo "bench_lan.sh: $mode $n run $r: not every agent discovered its neighbours in the run (logs: $keep)" >&2
        incomplete=$((incomplete + 1))
        continue
      fi
      all+=($times)
      worst+=("$(echo "$times" | sort -g | tail -1)")
    done
    median=$(printf '%s\n' "${all[@]:-}" | sort -g | awk 'NF { a[++n] = $1 } END { print n ? a[int((n + 1) / 2)] : "nan" }')
    max=$(printf '%s\n' "${all[@]:-}" | sort -g | tail -1)
    printf '%-10s %-8s %5s %10s %8.3f %8.3f %8s %s\n' "$mode" "$n" "$runs" "$incomplete" "$median" "${max:-nan}" "$mended" "$(printf '%s,' "${worst[@]:-}" | sed 's/,$//')"
  done
done
