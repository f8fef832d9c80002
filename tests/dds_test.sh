#!/usr/bin/env bash
# Multi-process tests of the swarm over DDS, on loopback. Each case uses its own DDS domain (given
# by CTest) and its own temporary folder, bounds its time, and stops every process it started.
#   dds_test.sh CASE BUILD_DIR SOURCE_DIR DOMAIN
set -u
case_name=$1 build=$2 src=$3 domain=$4
tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
  sleep 0.5
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done
  wait 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT
fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAILED: $1"; fail=1; fi; }
sim=$build/sim/bsw_simulate
run_square() { BUILD_DIR=$build "$src/scripts/run_square.sh" --domain "$domain" --no-report "$@"; }

# Column of agents.csv at time t for agent id: value T ID COLUMN FILE
value() { awk -F, -v t="$1" -v id="$2" -v c="$3" 'NR > 1 && $1 == t && $2 == id { print $c }' "$4"; }

case $case_name in
  lockstep_equals_inprocess)
    # The simulated-clock DDS run of square.yaml equals the in-process simulator, bit for bit.
    duration=${BSW_LOCKSTEP_DURATION:-210}
    # The main job as the README runs it: with its figures and report (no --no-report).
    BUILD_DIR=$build "$src/scripts/run_square.sh" --domain "$domain" --clock sim --duration "$duration" --out "$tmp/dds" > "$tmp/dds.log" 2>&1; rc=$?
    tail -n 10 "$tmp/dds.log"
    "$sim" "$src/scenarios/square.yaml" --duration "$duration" --out "$tmp/inproc" -q > "$tmp/inproc.log" 2>&1; rc_in=$?
    check "the DDS run and the in-process run agree on pass/fail ($rc, $rc_in)" "[ $rc -eq $rc_in ]"
    check "agents.csv is identical, byte for byte" "cmp $tmp/dds/agents.csv $tmp/inproc/agents.csv"
    check "edges.csv is identical, byte for byte" "cmp $tmp/dds/edges.csv $tmp/inproc/edges.csv"
    check "agents.csv has every sample ($(wc -l < $tmp/dds/agents.csv) lines)" \
      "[ \$(wc -l < $tmp/dds/agents.csv) -eq \$(( (${duration%.*} * 100 + 1) * 4 + 1 )) ]"
    # The summaries agree on every measured number (wall time and source aside).
    strip() { grep -v -E '"source"|"run"' "$1"; }
    check "summary.json agrees except source and wall time" "diff <(strip $tmp/dds/summary.json) <(strip $tmp/inproc/summary.json)"
    check "summary.json says source dds" "grep -q '\"source\": \"dds\"' $tmp/dds/summary.json"
    check "run_square.sh drew the figures and the report, and printed its path" \
      "[ -s $tmp/dds/report.md ] && [ \$(ls $tmp/dds/figures/*.png | wc -l) -eq 9 ] && grep -q '^report: $tmp/dds/report.md' $tmp/dds.log"
    ;;

  realtime_converges)
    # A short real-time run converges; loose bounds, for a loaded 2-core machine. At 200 Hz: six
    # processes at 1 kHz need most of both cores, and a loop that cannot keep its rate falls
    # behind the leader process's wall-clock references for good (BENCHMARKS.md).
    sed 's/^rates: .*/rates: {control_hz: 200, integration_hz: 200, log_hz: 100}/' "$src/scenarios/square.yaml" > "$tmp/square200.yaml"
    run_square --scenario "$tmp/square200.yaml" --clock real --duration 45 --out "$tmp/rt" > "$tmp/rt.log" 2>&1; rc=$?
    tail -n 9 "$tmp/rt.log"
    check "the real-time square passes its phases (exit $rc)" "[ $rc -eq 0 ]"
    final=$(grep -A1 '"final"' "$tmp/rt/summary.json" | sed -n 's/.*"max_bearing_error_end": \([^,]*\),.*/\1/p')
    check "final max bearing error $final < 1e-2" "awk -v x='$final' 'BEGIN { exit !(x != \"\" && x < 1e-2) }'"
    # The live view shows what the report shows later: agents alive, loop rates, errors, phase.
    check "the monitor's live status shows 4/4 alive, their loop rates, the errors and the phase" \
      "grep -qE 'alive 4/4  loop Hz \\[[0-9]+ [0-9]+ [0-9]+ [0-9]+\\]  max bearing [0-9.e+-]+  max attitude [0-9.e+-]+  phase [a-z_]+' $tmp/rt/logs/monitor.err"
    for id in 1 2 3 4; do
      line=$(grep "stopped at step" "$tmp/rt/logs/agent_$id.log")
      echo "  agent $id: $line"
    done
    ;;

  signals)
    # Every executable answers --help, and shuts down cleanly, with exit status 130, on SIGINT and
    # on SIGTERM.
    sq=$src/scenarios/square.yaml
    for exe in agent/bsw_agent leader/bsw_leader leader/bsw_command monitor/bsw_monitor tests/bench/bsw_pingpong; do
      "$build/$exe" --help > "$tmp/help.log" 2>&1; rc=$?
      check "$(basename $exe) --help exits 0 and describes its options" "[ $rc -eq 0 ] && grep -q -- '--domain' $tmp/help.log"
    done
    for sig in INT TERM; do
      for exe in "agent/bsw_agent --id 3" "leader/bsw_leader" "monitor/bsw_monitor --out $tmp/mon_$sig" "sim/bsw_simulate"; do
        set -- $exe
        bin=$1; shift
        if [ "$bin" = sim/bsw_simulate ]; then
          "$build/$bin" "$sq" -q --duration 100000 --out "$tmp/sim_$sig" > "$tmp/sig.log" 2>&1 &
        else
          "$build/$bin" "$@" --scenario "$sq" --clock real --domain "$domain" > "$tmp/sig.log" 2>&1 &
        fi
        p=$!
        pids+=("$p")
        sleep 1.5
        kill -$sig $p
        t0=$(date +%s)
        while kill -0 $p 2>/dev/null && [ $(( $(date +%s) - t0 )) -lt 10 ]; do sleep 0.05; done
        wait $p; rc=$?
        check "$(basename $bin) stops on SIG$sig with exit 130 (got $rc)" "[ $rc -eq 130 ]"
      done
    done
    check "the interrupted monitor still wrote a summary" "grep -q '\"interrupted\": true' $tmp/mon_INT/summary.json"
    # The main job on Ctrl-C: every process stops, the run folder says interrupted, the report is
    # drawn. A terminal's Ctrl-C signals the whole process group, so the run gets a group of its
    # own (setsid) and the group gets SIGINT. (A background job of a script ignores SIGINT unless
    # it is reset to its default.)
    setsid env --default-signal=INT "$src/scripts/run_square.sh" --domain "$domain" --clock sim --duration 100 \
      --out "$tmp/sq_int" > "$tmp/sq_int.log" 2>&1 &
    p=$!
    pids+=("$p")
    t0=$(date +%s)
    until grep -q 'acquisition' "$tmp/sq_int/logs/monitor.err" 2>/dev/null || [ $(( $(date +%s) - t0 )) -gt 60 ]; do sleep 0.2; done
    sleep 2
    kill -INT -- -$p
    t0=$(date +%s)
    while kill -0 $p 2>/dev/null && [ $(( $(date +%s) - t0 )) -lt 60 ]; do sleep 0.1; done
    wait $p; rc=$?
    check "run_square.sh stops on SIGINT with exit 130 (got $rc)" "[ $rc -eq 130 ]"
    check "no process of its run is left" "! pgrep -f -- '--domain $domain( |\$)' > /dev/null"
    check "its run folder says interrupted" "grep -q '\"interrupted\": true' $tmp/sq_int/summary.json"
    check "its report was drawn" "[ -s $tmp/sq_int/report.md ] && grep -q INTERRUPTED $tmp/sq_int/report.md"
    ;;

  neighbours_only)
    # Agent i only ever receives its neighbours' samples, and the samples delivered per step are
    # 2 topics x 2 directions x edges: they grow with the edges, not with N^2.
    for n in 8 27; do
      "$build/sim/bsw_generate" --n $n --k 4 --out "$tmp/lattice_$n.yaml" > /dev/null 2>&1
      run_square --scenario "$tmp/lattice_$n.yaml" --clock sim --duration 1 --out "$tmp/run_$n" > "$tmp/run_$n.log" 2>&1
      edges=$(awk '/^  edges:/ { e = 1; next } e && /^    - \[/ { c++ } e && !/^    - \[/ { e = 0 } END { print c }' "$tmp/lattice_$n.yaml")
      total=0 bad=0
      for log in "$tmp/run_$n"/logs/agent_*.log; do
        id=$(basename "$log" .log); id=${id#agent_}
        line=$(grep '^received' "$log")
        heard=$(echo "$line" | grep -o '[0-9]*: ' | tr -d ': ' | sort -n | tr '\n' ' ')
        expect=$(awk -v id=$id '/^    - \[/ { gsub(/[\[\],]/, " "); if ($2 == id) print $3; if ($3 == id) print $2 }' "$tmp/lattice_$n.yaml" | sort -n | tr '\n' ' ')
        [ "$heard" = "$expect" ] || { echo "  agent $id heard from [$heard], neighbours [$expect]"; bad=1; }
        echo "$line" | grep -q 'foreign 0$' || bad=1
        for c in $(echo "$line" | grep -o ': [0-9]*' | tr -d ': '); do total=$((total + c)); done
      done
      steps=1000
      per_step=$(awk -v t=$total -v s=$steps 'BEGIN { printf "%.3f", t / s }')
      echo "  N = $n: $edges edges, N(N-1) = $((n * (n - 1))), samples delivered per step $per_step (4 x edges = $((4 * edges)))"
      check "N = $n: every agent heard exactly its neighbours, nothing foreign" "[ $bad -eq 0 ]"
      check "N = $n: deliveries per step = 4 x edges (+- 1 %)" \
        "awk -v p=$per_step -v e=$edges 'BEGIN { exit !(p >= 4 * e && p <= 4.04 * e) }'"
    done
    ;;

  commands)
    # HOLD freezes the translation and keeps the formation, RESUME continues the schedule, LAND
    # brings every agent to rest. Simulated clock, commands at fixed steps: deterministic.
    out=$tmp/cmd
    ( sleep 2
      "$build/leader/bsw_command" hold --at-step 30000 --domain "$domain" --seq 1 --readers 5 --wait 30 > "$tmp/c1.log" 2>&1
      "$build/leader/bsw_command" resume --at-step 40000 --domain "$domain" --seq 2 --readers 5 --wait 30 > "$tmp/c2.log" 2>&1
      "$build/leader/bsw_command" land --at-step 50000 --domain "$domain" --seq 3 --readers 5 --wait 30 > "$tmp/c3.log" 2>&1 ) &
    pids+=($!)
    run_square --clock sim --duration 80 --out "$out" > "$tmp/cmd.log" 2>&1; rc=$?
    tail -n 4 "$tmp/cmd.log"
    check "the monitor ends the run when the landed agents stop (exit $rc)" "[ $rc -eq 0 ] || [ $rc -eq 1 ]"
    cat "$tmp"/c?.log
    speed() { awk -F, -v t="$1" 'NR > 1 && $1 == t { s = sqrt($7*$7 + $8*$8 + $9*$9); if (s > m) m = s } END { printf "%.6f", m }' "$out/agents.csv"; }
    bearing() { awk -F, -v t="$1" 'NR > 1 && $1 == t { if ($4 > m) m = $4 } END { printf "%.3e", m }' "$out/edges.csv"; }
    echo "  max speed at 29 s $(speed 29), at 40 s $(speed 40), at 49 s $(speed 49), at 70 s $(speed 70)"
    echo "  max bearing error at 40 s $(bearing 40)"
    check "before HOLD the swarm translates (> 0.4 m/s)" "awk 'BEGIN { exit !($(speed 29) > 0.4) }'"
    check "HOLD stops the translation (< 0.05 m/s after 10 s)" "awk 'BEGIN { exit !($(speed 40) < 0.05) }'"
    check "HOLD keeps the formation (bearing error < 1e-3)" "awk 'BEGIN { exit !($(bearing 40) < 1e-3) }'"
    check "RESUME continues the schedule (> 0.4 m/s again)" "awk 'BEGIN { exit !($(speed 49) > 0.4) }'"
    check "LAND brings every agent to rest (< 0.01 m/s)" "awk 'BEGIN { exit !($(speed 70) < 0.01) }'"
    last=$(tail -n 1 "$out/agents.csv" | cut -d, -f1)
    check "after LAND every loop stopped (last sample at $last s, before the 80 s end)" "awk 'BEGIN { exit !($last < 75) }'"
    ;;

  cyclone_subscriber)
    # A subscriber built with another vendor's DDS (Cyclone, its idlc on our IDL) receives every
    # documented topic, with values that check out and equal the run folder's bit for bit.
    listener=$build/tests/cyclone/bsw_cyclone_listener
    "$listener" "$domain" 120 5000 3 4000 1:leader 2:leader 3 4 > "$tmp/cyclone.log" 2>&1 &
    lp=$!
    pids+=($lp)
    sleep 1
    ( sleep 3; "$build/leader/bsw_command" hold --at-step 999999999 --domain "$domain" --readers 5 --wait 30 > "$tmp/cmd.log" 2>&1 ) &
    pids+=($!)
    run_square --clock sim --duration 5 --out "$tmp/run" > "$tmp/run.log" 2>&1
    wait $lp; rc=$?
    cat "$tmp/cyclone.log"
    check "the Cyclone subscriber saw every topic, no wrong sample (exit $rc)" "[ $rc -eq 0 ]"
    check "it saw all $((4 * 4 + 2 + 2)) topics" "[ \$(grep -c '^topic ' $tmp/cyclone.log) -eq 20 ]"
    probe=$(grep '^probe 3 4000 ' "$tmp/cyclone.log" | cut -d' ' -f4-)
    csv=$(awk -F, 'NR > 1 && $1 == 4 && $2 == 3 { for (c = 4; c <= 16; ++c) printf "%s ", $c }' "$tmp/run/agents.csv")
    same=$(awk -v a="$probe" -v b="$csv" 'BEGIN { n = split(a, x, " "); m = split(b, y, " "); if (n != 13 || m != 13) { print 0; exit }
                                                   for (i = 1; i <= n; ++i) if (x[i] + 0 != y[i] + 0) { print 0; exit } print 1 }')
    echo "  Cyclone: $probe"
    echo "  csv:     $csv"
    check "agent 3's truth at step 4000 seen by Cyclone equals agents.csv at t = 4 s" "[ '$same' = 1 ]"
    ;;

  *) echo "unknown case $case_name"; exit 2 ;;
esac
# Every process stopped cleanly: none left shared memory behind on this case's domain.
for p in "${pids[@]}"; do wait "$p" 2>/dev/null; done
lo=$((7400 + 250 * domain))
left=$(ls /dev/shm 2>/dev/null | sed -n 's/^\(sem\.\)\{0,1\}fastrtps_port\([0-9]*\).*/\2/p' | awk -v lo=$lo '$1 >= lo && $1 < lo + 250' | wc -l)
check "no shared-memory files left on domain $domain" "[ $left -eq 0 ]"
exit $fail
