#!/usr/bin/env bash
# Benchmarks of the swarm over DDS on this machine (figures quoted in BENCHMARKS.md):
#   1. one-way latency of a neighbour's state message, publish->arrival and publish->use, p50/p99,
#      beside a raw Fast DDS ping-pong run at the same time on the same type and QoS;
#   2. real time: the square at a 500 Hz control rate, missed deadlines;
#   3. simulated clock: the 200 s square at 1 kHz, wall time;
#   4. scale: a generated 32-agent formation at 50 Hz in real time: discovery, missed deadlines,
#      convergence;
#   5. transport: the 1 kHz square in real time with the project's participant profile (shared
#      memory, then UDPv4 for the peers it does not reach: idl/dds/transport.hpp), with Fast DDS's
#      own pair (UDPv4+SHM: every same-host sample sent over both), with UDPv4 only and with
#      shared memory only: the agents' CPU and the machine's UDP datagrams per second, 20 to 30 s
#      into the run.
# RT_PRIORITY=N runs the real-time loops under SCHED_FIFO priority N (run_square.sh --rt-priority;
# without it the benchmarks use normal scheduling, --rt-priority 0).
#   6. stop: each executable mid-run, then SIGINT or SIGTERM: the time until it exited.
#   scripts/bench_dds.sh [latency|realtime500|lockstep|scale|transport|stop ...]   (default: all six)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
"$root/scripts/build.sh"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cases=${*:-latency realtime500 lockstep scale transport stop}
run_square() { BUILD_DIR=$build "$root/scripts/run_square.sh" --no-report "$@"; }
missed() {  # total missed deadlines and steps over the agents' logs of a run folder
  cat "$1"/logs/agent_*.log | awk '/^missed deadlines/ { m += $3; s += $5 } END { printf "%d of %d steps (%.3f %%)", m, s, s ? 100 * m / s : 0 }'
}
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"

for c in $cases; do
  case $c in
    latency)
      echo "== latency: square in real time at 1 kHz for 30 s, raw ping-pong (1 kHz) beside it"
      "$build/tests/bench/bsw_pingpong" --pong --domain 91 --timeout 40 > /dev/null 2>&1 &
      pong=$!
      ( sleep 5; "$build/tests/bench/bsw_pingpong" --ping --domain 91 --count 20000 --period-us 1000 > "$tmp/ping.log" 2>&1 ) &
      ping=$!
      run_square --clock real --rt-priority "${RT_PRIORITY:-0}" --duration 30 --domain 92 --out "$tmp/lat" > "$tmp/lat.log" 2>&1 || true
      wait $ping || true
      kill $pong 2>/dev/null || true
      wait $pong 2>/dev/null || true
      for log in "$tmp"/lat/logs/agent_*.log; do echo "  $(basename "$log" .log): $(grep '^latency' "$log")"; done
      echo "  $(cat "$tmp/ping.log")"
      ;;
    realtime500)
      echo "== real time: square at 500 Hz for 60 s"
      sed 's/^rates: .*/rates: {control_hz: 500, integration_hz: 500, log_hz: 100}/' "$root/scenarios/square.yaml" > "$tmp/square500.yaml"
      rc=0; run_square --scenario "$tmp/square500.yaml" --clock real --rt-priority "${RT_PRIORITY:-0}" --duration 60 --out "$tmp/rt500" > "$tmp/rt500.log" 2>&1 || rc=$?
      echo "  missed deadlines: $(missed "$tmp/rt500"); run exit $rc; $(grep -E '^final' "$tmp/rt500/logs/monitor.log")"
      ;;
    lockstep)
      echo "== simulated clock: square, 200 s at 1 kHz"
      t0=$(date +%s.%N)
      rc=0; run_square --clock sim --duration 200 --out "$tmp/ls" > "$tmp/ls.log" 2>&1 || rc=$?
      t1=$(date +%s.%N)
      echo "  wall $(echo "$t1 - $t0" | bc -l | xargs printf '%.1f') s for 200000 steps (run exit $rc)"
      ;;
    scale)
      # 150 s: the generated timeline then turns at 60 s over 18 s and leaves 72 s to settle. With
      # 100 s the in-process run already ends at 8e-3 against the 1e-2 threshold (the turn's
      # error decays with the attitude sync's ~17 s time constant), and real time adds data age.
      echo "== scale: generated 32-agent formation, 50 Hz, real time, 150 s"
      "$build/sim/bsw_generate" --n 32 --control-hz 50 --log-hz 10 --duration 150 --out "$tmp/l32.yaml" > /dev/null 2>&1
      rc=0; run_square --scenario "$tmp/l32.yaml" --clock real --rt-priority "${RT_PRIORITY:-0}" --out "$tmp/s32" > "$tmp/s32.log" 2>&1 || rc=$?
      disc=$(cat "$tmp"/s32/logs/agent_*.log | awk '/neighbours discovered after/ { x = $(NF - 1) + 0; if (x > m) m = x } END { printf "%.2f", m }')
      echo "  slowest discovery ${disc} s; missed deadlines: $(missed "$tmp/s32"); run exit $rc (0: every phase passed)"
      grep -E '^(rotation|final)' "$tmp/s32/logs/monitor.log" | sed 's/^/  /'
      ;;
    transport)
      echo "== transport: square in real time at 1 kHz, 10 s measured from 20 s (UDP counts are the whole machine's)"
      qos=$build/share/bearingswarm/bearingswarm_qos.xml
      cp "$qos" "$tmp/default.xml"
      # The participant profile with these transports declared (then the project leaves them
      # as they are): UDPv4 only, shared memory only, and both as Fast DDS's built-in pair, which
      # sends to a same-host peer over both.
      for kinds in UDPv4 SHM "UDPv4 SHM"; do
        descriptors="" ids=""
        for k in $kinds; do
          descriptors+="<transport_descriptor><transport_id>$k</transport_id><type>$k</type></transport_descriptor>"
          ids+="<transport_id>$k</transport_id>"
        done
        sed -e "s#^  <profiles>#  <profiles><transport_descriptors>$descriptors</transport_descriptors>#" \
            -e "s#<name>bearingswarm</name>#<name>bearingswarm</name><userTransports>$ids</userTransports><useBuiltinTransports>false</useBuiltinTransports>#" \
            "$qos" > "$tmp/${kinds// /+}.xml"
      done
      udp_out() { awk '/^Udp:/ { getline; print $5 }' /proc/net/snmp; }
      agents_cpu() {  # the run's agents' user + system CPU [clock ticks]
        for p in $(pgrep -f "bsw_agent .*--domain $1 "); do awk '{ print $14 + $15 }' "/proc/$p/stat"; done | awk '{ s += $1 } END { print s + 0 }'
      }
      hz=$(getconf CLK_TCK)
      for v in default UDPv4+SHM UDPv4 SHM; do
        run_square --clock real --rt-priority "${RT_PRIORITY:-0}" --duration 40 --domain 93 --qos-file "$tmp/$v.xml" \
          --out "$tmp/tr_$v" > "$tmp/tr_$v.log" 2>&1 &
        sq=$!
        sleep 24  # 4 s to the common start, then 20 s of flight
        u0=$(udp_out); c0=$(agents_cpu 93); sleep 10; u1=$(udp_out); c1=$(agents_cpu 93)
        rc=0; wait $sq || rc=$?
        printf '  %-10s agents CPU %5.2f s in 10 s, UDP datagrams sent %6d/s; run exit %d\n' "$v" "$(echo "($c1 - $c0) / $hz" | bc -l)" $(( (u1 - u0) / 10 )) $rc
      done
      ;;
    stop)
      echo "== stop: each executable mid-run, alone on its domain, then SIGINT or SIGTERM: seconds until it exited (and its status)"
      for sig in INT TERM; do
        line="  SIG$sig:"
        for exe in agent leader monitor simulate; do
          case $exe in
            agent) argv=("$build/agent/bsw_agent" --id 3 --scenario "$root/scenarios/square.yaml" --clock real --domain 94) ;;
            leader) argv=("$build/leader/bsw_leader" --scenario "$root/scenarios/square.yaml" --clock real --domain 94) ;;
            monitor) argv=("$build/monitor/bsw_monitor" --scenario "$root/scenarios/square.yaml" --clock real --domain 94 --out "$tmp/stop_mon") ;;
            simulate) argv=("$build/sim/bsw_simulate" "$root/scenarios/square.yaml" -q --duration 100000 --out "$tmp/stop_sim") ;;
          esac
          "${argv[@]}" > "$tmp/stop_$exe.log" 2>&1 &
          p=$!
          sleep 3  # well into its run (the agent waits for neighbours that never come: its loop's wait)
          t0=$(date +%s.%N); kill -"$sig" $p; rc=0; wait $p || rc=$?; t1=$(date +%s.%N)
          line+=$(printf ' %s %.3f s (exit %d);' "$exe" "$(echo "$t1 - $t0" | bc -l)" $rc)
        done
        echo "$line"
      done
      ;;
    *) echo "unknown case $c" >&2; exit 2 ;;
  esac
done
