#!/usr/bin/env bash
# The main job: the paper's square flown by the distributed system on this machine. Builds if
# needed, starts the four agents, the leader process and the monitor (one process each, over Fast
# DDS on loopback), shows the monitor's live status, prints a summary per phase with pass/fail,
# stops everything cleanly at the end or on Ctrl-C, then draws the paper's figures and a report
# from the run folder (scripts/report.py). Exits with the run's outcome: 0 every phase passed, 1 a
# phase failed, 4 an agent was lost, 5 the swarm landed early, 130 interrupted.
#
#   scripts/run_square.sh [--out DIR] [--clock sim|real] [--duration SECONDS] [--domain ID]
#                         [--scenario FILE] [--qos-file FILE] [--rt-priority N] [--start-delay S]
#                         [--no-report] [--no-build]
#
#   --out DIR        run folder (default runs/square-<clock>-<date>)
#   --clock sim      lockstep on a simulated clock: deterministic, agents.csv equals the
#                    in-process simulator's bit for bit (default)
#   --clock real     every process on the wall clock at the scenario's control rate
#   --duration S     simulated seconds (default: the scenario's, 210 s)
#   --domain ID      DDS domain (default: derived from this shell's PID, so runs do not meet)
#   --scenario FILE  another scenario (default scenarios/square.yaml)
#   --qos-file FILE  another QoS profile file for every process (default: the build's copy of
#                    idl/bearingswarm_qos.xml, build/share/bearingswarm)
#   --rt-priority N  real time: agents' and leader's loops under SCHED_FIFO priority N, the monitor
#                    at N + 1 (needs root or CAP_SYS_NICE). Default: 50 where SCHED_FIFO is
#                    allowed, else normal scheduling (and the script says so); 0: normal scheduling
#   --start-delay S  real time: every process starts its loop S seconds after launch, at one
#                    common instant (default 4 + N²/40 s for N agents, time to discover each
#                    other: simple discovery's work grows with the square of the processes, and
#                    32 agents took up to 23 s here)
#   --link-drop P, --link-burst L, --link-delay D
#                    link faults for every agent (and the monitor's record): a fraction P of
#                    the neighbours' samples lost, in bursts of mean length L (0: independently),
#                    each usable D control periods late (default: the scenario's link)
#   --no-report      skip the figures and the report
#   --no-build       run the executables in the build folder (BUILD_DIR) as they are, without
#                    building first
#   --netns-prefix P each process on a host of its own (scripts/run_lan.sh makes them): agent ID
#                    in network namespace P-uID, the leader process and the monitor in P-g
#   --qos-dir DIR    with --netns-prefix: each process loads DIR/HOST.xml (HOST: uID or g), its
#                    host's QoS file, instead of --qos-file
#   --secure DIR     DDS-Security on: every process holds its identity in the credentials
#                    directory DIR (scripts/make_credentials.sh; README, "Credentials"); the
#                    processes are launched 0.7 s apart (started together, some pairs never
#                    completed the security handshake), and real time's default start delay
#                    grows by as much, and by 20 s more: a pair still silent 8 s or more
#                    after discovery is mended before the start by a participant made anew
#                    (README, "Credentials")
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
scenario=$root/scenarios/square.yaml
clock=sim duration="" out="" domain=$(( 10 + $$ % 200 )) rt_priority=auto start_delay="" report=1 qos_file="" link=() build_first=1
netns_prefix="" qos_dir="" secure=""
while [ $# -gt 0 ]; do
  case $1 in
    --out) out=$2; shift 2 ;;
    --clock) clock=$2; shift 2 ;;
    --duration) duration=$2; shift 2 ;;
    --domain) domain=$2; shift 2 ;;
    --scenario) scenario=$2; shift 2 ;;
    --rt-priority) rt_priority=$2; shift 2 ;;
    --start-delay) start_delay=$2; shift 2 ;;
    --no-report) report=0; shift ;;
    --no-build) build_first=0; shift ;;
    --qos-file) qos_file=$2; shift 2 ;;
    --netns-prefix) netns_prefix=$2; shift 2 ;;
    --qos-dir) qos_dir=$2; shift 2 ;;
    --secure) secure=$2; shift 2 ;;
    --link-drop|--link-burst|--link-delay) link+=("$1" "$2"); shift 2 ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "run_square.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case $clock in sim|real) ;; *) echo "run_square.sh: --clock must be sim or real" >&2; exit 2 ;; esac
if [ -n "$qos_dir" ] && [ -z "$netns_prefix" ]; then echo "run_square.sh: --qos-dir goes with --netns-prefix" >&2; exit 2; fi
if [ -n "$secure" ]; then
  [ -f "$secure/governance.p7s" ] || { echo "run_square.sh: --secure $secure: not a credentials directory (no governance.p7s; scripts/make_credentials.sh makes one)" >&2; exit 2; }
  secure=$(cd "$secure" && pwd)
  if [ "$clock" = sim ]; then
    # Measured with Fast DDS 2.9.1 (BENCHMARKS.md, "DDS-Security"): some secured lockstep runs
    # never complete, one pair of participants never exchanging data.
    echo "run_square.sh: warning: under the simulated clock a secured swarm sometimes stalls or loses a process's samples for good (Fast DDS 2.9; README, \"Credentials\"): prefer --clock real with --secure" >&2
  fi
fi
# on_host HOST (g, or u<id>): `host` becomes the argv prefix that runs a process on that host
# (its network namespace; nothing on this one), and `host_opts` its QoS file (and credentials) options.
host=() host_opts=()
on_host() {
  host=() host_opts=()
  [ -n "$netns_prefix" ] && host=(ip netns exec "$netns_prefix-$1")
  if [ -n "$qos_dir" ]; then host_opts=(--qos-file "$qos_dir/$1.xml"); elif [ -n "$qos_file" ]; then host_opts=(--qos-file "$qos_file"); fi
  [ -n "$secure" ] && host_opts+=(--secure "$secure")
  return 0
}
[[ "$rt_priority" =~ ^(auto|[0-9]+)$ ]] || { echo "run_square.sh: --rt-priority must be a number (0: normal scheduling)" >&2; exit 2; }
# Real time on one host: the loops under SCHED_FIFO where that is allowed (README, "Clocks",
# "Overload"); the simulated clock does not need it.
if [ "$rt_priority" = auto ]; then
  rt_priority=0
  if [ "$clock" = real ]; then
    if chrt -f 51 true 2> /dev/null; then
      rt_priority=50
    else
      echo "run_square.sh: SCHED_FIFO is not allowed here (root or CAP_SYS_NICE): the loops run with normal scheduling" >&2
    fi
  fi
fi
[ -f "$scenario" ] || { echo "run_square.sh: $scenario: no such file" >&2; exit 2; }
[ -n "$out" ] || out=$root/runs/square-$clock-$(date +%Y%m%d-%H%M%S)

if [ "$build_first" -eq 1 ]; then
  "$root/scripts/build.sh"
else
  for exe in sim/bsw_simulate agent/bsw_agent leader/bsw_leader monitor/bsw_monitor; do
    [ -x "$build/$exe" ] || { echo "run_square.sh: --no-build: $build/$exe: no such executable" >&2; exit 2; }
  done
fi
"$build/sim/bsw_simulate" "$scenario" --check --log-level error "${link[@]}" || exit 2
# The agents' ids, as the core reads the scenario (any YAML style).
ids=$("$build/sim/bsw_simulate" "$scenario" --describe | cut -d' ' -f1)
mkdir -p "$out/logs"
common=(--scenario "$scenario" --clock "$clock" --domain "$domain")
# Secured, the processes start 0.7 s apart: started together, some pairs of Fast DDS 2.9
# participants never completed DDS-Security's handshake and exchanged nothing for the whole run
# (measured on the namespace LAN: 1 of 4 runs with a pair that never did, 3 of 5 in another series;
# 0.7 s apart, 0 of 4; README, "Credentials").
# What is still silent is mended before the start (bsw_agent, bsw_monitor: a pair known 8 s to
# 14 s, plus 0.25 s per rank, with nothing matched makes a participant anew, at least 6 s before
# the start): 20 s more for it.
stagger=0 mend=0
[ -n "$secure" ] && stagger=0.7 mend=20
[ -n "$duration" ] && common+=(--duration "$duration")
common+=("${link[@]}")
if [ "$clock" = real ]; then
  # One common start for every process, after they have had time to discover each other.
  n_agents=$(echo "$ids" | wc -w)
  [ -n "$start_delay" ] || start_delay=$(echo "$(( 4 + n_agents * n_agents / 40 )) + $stagger * ($n_agents + 2) + $mend" | bc -l)
  common+=(--start-at "$(echo "$(date +%s.%N) + $start_delay" | bc -l)")
fi

pids=() names=()
stop_all() {
  # Terminate, give every process 20 s to stop cleanly (it flushes and removes its DDS
  # resources), then kill what is left and remove the shared memory it leaves behind.
  local p alive
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for _ in $(seq 200); do
    alive=0
    for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ $alive -eq 0 ] && break
    sleep 0.1
  done
  for p in "${pids[@]}"; do
    if kill -0 "$p" 2>/dev/null; then
      echo "run_square.sh: process $p did not stop; killing it" >&2
      kill -KILL "$p" 2>/dev/null || true
      killed=1
    fi
  done
  # Say which process died of a signal (SIGKILL from outside, an abort): the run's outcome says
  # what the swarm saw, this says why. A process that handles SIGTERM exits 130; the monitor's
  # status was taken by the main wait (127 here).
  local i st
  for i in "${!pids[@]}"; do
    st=0
    wait "${pids[$i]}" 2>/dev/null || st=$?
    if [ "$st" -gt 128 ] && [ "$st" -ne 130 ]; then
      echo "run_square.sh: ${names[$i]} (pid ${pids[$i]}) died of signal $((st - 128)) ($(kill -l $((st - 128)) 2>/dev/null || echo ?))" >&2
      killed=1
    fi
  done
  pids=() names=()
  # A killed process cannot remove its shared memory: remove this domain's (no other run uses
  # the domain), and let Fast DDS clean any other zombie segment it recognises as such.
  if [ "${killed:-0}" -eq 1 ]; then
    "$root/scripts/domain_shm.sh" "$domain" --remove > /dev/null
    command -v fastdds > /dev/null && fastdds shm clean > /dev/null 2>&1 || true
  fi
}
trap stop_all EXIT
# Ctrl-C or SIGTERM: every process is asked to stop (they write what they have: the monitor its
# run folder, with the run marked interrupted), and the script goes on to the summary and report.
interrupted=0
on_signal() {
  [ ${#pids[@]} -gt 0 ] || exit 130     # nothing started yet
  interrupted=1
  echo; echo "run_square.sh: interrupted, stopping every process" >&2
  local p
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
}
trap on_signal INT TERM

echo "square over DDS: agents $(echo $ids | tr '\n' ' '), leader, monitor; $clock clock, domain $domain"
echo "run folder: $out (process logs in $out/logs)"
rm -f "$out/summary.json" "$out/report.md"   # a reused folder must not report an old run
# With real-time loops (--rt-priority N), the monitor runs all its threads (its DDS receivers
# included) under SCHED_FIFO N + 1: on one host the loops it judges must not starve it of the
# samples they send (32 agents at N on 2 cores left it gaps of a logged tick, read as losses).
# It only reads and sleeps between polls. On a LAN it has a ground-station host of its own.
judge=()
if [ "$rt_priority" -gt 0 ]; then
  if chrt -f $((rt_priority + 1)) true 2>/dev/null; then
    judge=(chrt -f $((rt_priority + 1)))
  else
    echo "run_square.sh: SCHED_FIFO not allowed here (root or CAP_SYS_NICE): the monitor runs with normal scheduling" >&2
  fi
fi
# tee ignores Ctrl-C: it must outlive the monitor, which still writes after the signal.
on_host g
"${judge[@]}" "${host[@]}" "$build/monitor/bsw_monitor" "${common[@]}" "${host_opts[@]}" --out "$out" > "$out/logs/monitor.log" 2> >(trap '' INT TERM; exec tee "$out/logs/monitor.err" >&2) &
monitor=$!
pids+=("$monitor") names+=(monitor)
sleep "$stagger"
# Where the schedule is, kept in its record, so that a leader process killed in flight can be
# replaced: bsw_leader --restart --schedule-file RUN/logs/leader.schedule (and these options).
"${host[@]}" "$build/leader/bsw_leader" "${common[@]}" "${host_opts[@]}" --rt-priority "$rt_priority" \
  --schedule-file "$out/logs/leader.schedule" > "$out/logs/leader.log" 2>&1 &
pids+=($!) names+=("leader process")
sleep "$stagger"
for id in $ids; do
  # Each airframe is kept in its record, so that a process killed in flight can be replaced:
  #   bsw_agent --id ID --rejoin --airframe-file RUN/logs/agent_ID.airframe (and these options)
  on_host "u$id"
  "${host[@]}" "$build/agent/bsw_agent" --id "$id" "${common[@]}" "${host_opts[@]}" --rt-priority "$rt_priority" \
    --airframe-file "$out/logs/agent_$id.airframe" > "$out/logs/agent_$id.log" 2>&1 &
  pids+=($!) names+=("agent $id")
  sleep "$stagger"
done

set +e
wait "$monitor"
rc=$?
while kill -0 "$monitor" 2>/dev/null; do wait "$monitor"; rc=$?; done  # a signal ended the wait
set -e
[ $interrupted -eq 1 ] && rc=130
if [ "$rc" -gt 128 ] && [ "$rc" -ne 130 ]; then
  echo "run_square.sh: the monitor (pid $monitor) died of signal $((rc - 128))" >&2
  killed=1
fi
echo
cat "$out/logs/monitor.log"
stop_all
if [ $report -eq 1 ] && [ -s "$out/summary.json" ]; then
  "$root/scripts/report.py" "$out" -q || echo "run_square.sh: the report could not be made (see above)" >&2
fi
# The monitor's exit status is the run's outcome (README, "Run policy").
case $rc in
  0) echo "run_square.sh: every phase passed" ;;
  1) echo "run_square.sh: the formation FAILED a threshold (see above)" ;;
  4) echo "run_square.sh: an agent was LOST (see the losses above and $out/logs)" ;;
  5) echo "run_square.sh: the swarm LANDED before the end of the run (a LAND command)" ;;
  130) echo "run_square.sh: interrupted" ;;
  *) echo "run_square.sh: the monitor failed (exit $rc); see $out/logs" ;;
esac
exit $rc
