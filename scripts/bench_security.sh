#!/usr/bin/env bash
# The cost of DDS-Security on this machine, each figure beside the same measurement without it
# (quoted in BENCHMARKS.md, "DDS-Security"):
#   1. one-way latency: bsw_pingpong, 10000 pings at 1 kHz on loopback (the project's transports),
#      p50 and p99; secured, the ping holds agent 1's identity and the pong agent 2's;
#   2. the square under the simulated clock, 30 simulated seconds, RUNS runs each: the median
#      wall time of the runs that completed, and how many completed (every step logged);
#   3. CPU per agent: the real-time square at 1 kHz on loopback, the agents' user + system CPU
#      over 10 s of flight (20 to 30 s into the run), per agent;
#   4. discovery on the LAN of network namespaces (as root; simple discovery, 4 and 16 UAVs):
#      scripts/bench_lan.sh with and without --secure.
#   scripts/bench_security.sh [RUNS] [latency|lockstep|cpu|lan ...]   (default 5 runs, every case)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
case ${1:-} in -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;; esac
runs=5
[[ "${1:-}" =~ ^[0-9]+$ ]] && { runs=$1; shift; }
cases=${*:-latency lockstep cpu lan}
"$root/scripts/build.sh"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
creds=$tmp/creds
"$root/scripts/make_credentials.sh" --scenario "$root/scenarios/square.yaml" --out "$creds" --no-build > /dev/null 2>&1
run_square() { BUILD_DIR=$build "$root/scripts/run_square.sh" --no-build --no-report "$@"; }
secure_opts() { [ "$1" = secured ] && echo "--secure $creds" || true; }
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'); Fast DDS $(dpkg-query -W -f '${Version}' libfastrtps2.9 2> /dev/null || echo '?')"
for c in $cases; do
  case $c in
    latency)
      echo "== one-way latency, raw ping-pong on loopback, 10000 pings at 1 kHz"
      for mode in open secured; do
        # shellcheck disable=SC2046
        "$build/tests/bench/bsw_pingpong" --pong --domain 94 --timeout 40 $(secure_opts $mode) > /dev/null 2>&1 &
        pong=$!
        sleep 3
        # shellcheck disable=SC2046
        printf '  %-8s %s\n' $mode "$("$build/tests/bench/bsw_pingpong" --ping --domain 94 --count 10000 --period-us 1000 $(secure_opts $mode) 2>&1 | tail -1)"
        kill $pong 2> /dev/null || true; wait $pong 2> /dev/null || true
      done
      ;;
    lockstep)
      echo "== the square under the simulated clock, 30 s, $runs runs each: wall time of the completed runs"
      for mode in open secured; do
        walls=() done_runs=0
        for r in $(seq "$runs"); do
          out=$tmp/ls_${mode}_$r
          # shellcheck disable=SC2046
          run_square --clock sim --duration 30 --domain 95 --out "$out" $(secure_opts $mode) > "$out.log" 2>&1 || true
          rows=$(($(wc -l < "$out/agents.csv") - 1))
          if [ "$rows" -eq 12004 ]; then  # 4 agents x 3001 logged steps at 100 Hz
            done_runs=$((done_runs + 1))
            walls+=("$(awk '/control steps in/ { print $(NF - 4) }' "$out/logs/monitor.log")")
          fi
        done
        median=$(printf '%s\n' "${walls[@]:-}" | sort -g | awk 'NF { a[++n] = $1 } END { print n ? a[int((n + 1) / 2)] : "-" }')
        printf '  %-8s completed %d of %d, median wall time %s s\n' $mode $done_runs "$runs" "$median"
      done
      ;;
    cpu)
      echo "== CPU per agent: the real-time square at 1 kHz on loopback, 10 s of flight (20 to 30 s)"
      hz=$(getconf CLK_TCK)
      agents_cpu() { for p in $(pgrep -f "bsw_agent .*--domain 96 "); do awk '{ print $14 + $15 }' "/proc/$p/stat"; done | awk '{ s += $1 } END { print s + 0 }'; }
      for mode in open secured; do
        # shellcheck disable=SC2046
        run_square --clock real --rt-priority "${RT_PRIORITY:-0}" --duration 40 --domain 96 --out "$tmp/cpu_$mode" $(secure_opts $mode) > "$tmp/cpu_$mode.log" 2>&1 &
        sq=$!
        sleep 24  # 4 s to the common start, then 20 s of flight
        c0=$(agents_cpu); sleep 10; c1=$(agents_cpu)
        rc=0; wait $sq || rc=$?
        printf '  %-8s %5.1f %% of a core per agent; missed deadlines %s; run exit %d\n' $mode \
          "$(echo "100 * ($c1 - $c0) / $hz / 10 / 4" | bc -l)" \
          "$(cat "$tmp/cpu_$mode"/logs/agent_*.log | awk '/^missed deadlines/ { m += $3; s += $5 } END { printf "%.2f %%", s ? 100 * m / s : 0 }')" $rc
      done
      ;;
    lan)
      if [ "$(id -u)" -ne 0 ]; then echo "== lan: skipped (needs root)"; continue; fi
      echo "== discovery on the LAN, simple discovery (scripts/bench_lan.sh)"
      for mode in open secured; do
        echo "  $mode:"
        # shellcheck disable=SC2046
        BUILD_DIR=$build "$root/scripts/bench_lan.sh" "$runs" --modes multicast $([ $mode = secured ] && echo --secure) | sed 's/^/    /'
      done
      ;;
    *) echo "bench_security.sh: unknown case '$c' (latency, lockstep, cpu, lan)" >&2; exit 2 ;;
  esac
done
