#!/usr/bin/env bash
# Benchmark of the in-process simulator: prints wall times of the bsw_simulate executable itself
# (not of this script), the median of several runs, and checks that every run converged: the
# square and a generated lattice, each under the double integrator and under the quadrotor.
#   scripts/bench_sim.sh [--runs N] [--n AGENTS]
#   scripts/bench_sim.sh --against OTHER_BSW_SIMULATE [--runs N]
# The second form compares this build with another binary (an older commit's, say) on the
# square: both in turn, ABAB..., N times each, so that a shared machine's load falls on both
# alike; it prints each one's median and minimum CPU time (user + system, from wait4) and the
# ratio. Figures are quoted in BENCHMARKS.md.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
runs=5 n=1000 against=""
while [ $# -gt 0 ]; do
  case $1 in
    --runs) runs=$2; shift 2 ;;
    --n) n=$2; shift 2 ;;
    --against) against=$2; shift 2 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
"$root/scripts/build.sh"
sim=$build/sim/bsw_simulate

if [ -n "$against" ]; then
  [ -x "$against" ] || { echo "--against $against: not an executable" >&2; exit 2; }
  echo "square.yaml, 210 s simulated, no run folder: $runs runs each, interleaved"
  /usr/bin/python3 - "$sim" "$against" "$runs" "$root/scenarios/square.yaml" <<'PY'
import os, statistics, subprocess, sys
this, other, runs, scenario = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
cpu = {this: [], other: []}
for i in range(runs):
    for exe in ((this, other) if i % 2 == 0 else (other, this)):
        p = subprocess.Popen([exe, scenario, "-q", "--log-level", "warn"], stdout=subprocess.DEVNULL)
        _, status, usage = os.wait4(p.pid, 0)
        if status != 0:
            sys.exit(f"{exe}: exit status {status >> 8} (the square must pass)")
        cpu[exe].append(usage.ru_utime + usage.ru_stime)
for name, exe in (("this build", this), ("against", other)):
    print(f"  {name:10} {statistics.median(cpu[exe]):.4f} s CPU median, {min(cpu[exe]):.4f} s minimum  ({exe})")
print(f"  this / against: {statistics.median(cpu[this]) / statistics.median(cpu[other]):.3f} median, "
      f"{min(cpu[this]) / min(cpu[other]):.3f} minimum")
PY
  exit 0
fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

# Wall time of one command in seconds (GNU time is not always installed; bash's clock is enough).
wall() {
  local t0 t1
  t0=$(date +%s.%N)
  "$@" > "$out/last.log" 2>&1 || { cat "$out/last.log"; echo "FAILED (did not converge): $*" >&2; exit 1; }
  t1=$(date +%s.%N)
  echo "$t1 - $t0" | bc -l
}
median() { sort -g | awk '{a[NR]=$1} END {m=(NR%2)?a[(NR+1)/2]:(a[NR/2]+a[NR/2+1])/2; printf "%.3f", m}'; }

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"
for scenario in square square_quadrotor; do
  echo "$scenario.yaml: 210 s simulated, 4 agents, 1 kHz control and integration, median of $runs runs"
  for mode in "no run folder" "run folder at 100 Hz"; do
    times=()
    for _ in $(seq "$runs"); do
      if [ "$mode" = "no run folder" ]; then
        times+=("$(wall "$sim" "$root/scenarios/$scenario.yaml" -q --log-level warn)")
      else
        times+=("$(wall "$sim" "$root/scenarios/$scenario.yaml" -q --log-level warn --out "$out/$scenario")")
      fi
    done
    printf '  %-22s %s s wall\n' "$mode:" "$(printf '%s\n' "${times[@]}" | median)"
  done
done

for dynamics in double_integrator quadrotor; do
  lattice=$out/lattice_${n}_$dynamics.yaml
  "$build/sim/bsw_generate" --n "$n" --log-hz 1 --dynamics "$dynamics" --out "$lattice" > "$out/gen.log" 2>&1
  grep -E '^# (A jittered|Feed-forward|slowest)' "$lattice" | sed 's/^# /  /'
  duration=$(sed -n 's/^duration: //p' "$lattice")
  t=$(wall "$sim" "$lattice" -q --log-level warn --out "$out/lattice")
  grep -E '^(rotation|final|PASS|FAIL)' "$out/last.log" | sed 's/^/  /'
  echo "lattice_$n ($dynamics): $duration s simulated at 1 kHz, run folder at 1 Hz: $(printf '%.2f' "$t") s wall," \
       "$(echo "$duration / $t" | bc -l | xargs printf '%.2f')x real time"
done
