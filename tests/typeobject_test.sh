#!/usr/bin/env bash
# Third-party Fast DDS participants beside a running swarm, on loopback. Fast DDS 2.9 crashes a
# participant that receives the TypeObject of a sequence of structs (eProsima/Fast-DDS#3296);
# the swarm must announce nothing that does (idl/support/dds.cpp, announces_type_object).
#   typeobject_test.sh CASE BUILD_DIR SOURCE_DIR DOMAIN
# Cases:
#   third_party_participant  a plain Fast DDS participant (tests/probe) joins a real-time square
#                            BSW_JOINS times (default 20) with a listener only, and as many times
#                            with the project's types registered: it never crashes, it discovers
#                            every writer each time, and the TypeObjects it is given are those of
#                            every type but Measurements.
#   discovery_server         the square flies through a Discovery Server started as the README
#                            says; the server survives, the agents hear each other through it,
#                            and a plain participant that discovers through the same server only
#                            (a SUPER_CLIENT) is told of every writer.
set -u
case_name=$1 build=$2 src=$3 domain=$4
tmp=$(mktemp -d)
pids=()     # processes to stop with TERM, then KILL
groups=()   # process groups (run_square.sh) to stop with TERM and wait for, then KILL
lo=$((7400 + 250 * domain))
domain_shm() { ls /dev/shm 2>/dev/null | sed -n 's/^\(sem\.\)\{0,1\}fastrtps_port\([0-9]*\).*/\2 &/p' | awk -v lo=$lo '$1 >= lo && $1 < lo + 250 { print $2 }'; }
stop_group() {
  local g=$1
  kill -TERM "$g" 2>/dev/null
  for _ in $(seq 300); do kill -0 "$g" 2>/dev/null || break; sleep 0.1; done
  kill -KILL -- -"$g" 2>/dev/null
  wait "$g" 2>/dev/null
}
cleanup() {
  for g in "${groups[@]}"; do stop_group "$g"; done
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
  sleep 0.5
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done
  wait 2>/dev/null
  # A crashed participant cannot remove its shared memory: remove what is left on this domain,
  # and let Fast DDS remove the segments it recognises as zombies.
  if [ "$(domain_shm | wc -l)" -gt 0 ]; then
    domain_shm | sed 's|^|/dev/shm/|' | xargs -r rm -f
    fastdds shm clean > /dev/null 2>&1
  fi
  rm -rf "$tmp"
}
trap cleanup EXIT
fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAILED: $1"; fail=1; fi; }
probe=$build/tests/probe/bsw_probe_participant
# The real-time square at 200 Hz, as dds_test.sh's realtime_converges runs it (six processes at
# 1 kHz need most of both cores).
sed 's/^rates: .*/rates: {control_hz: 200, integration_hz: 200, log_hz: 100}/' "$src/scenarios/square.yaml" > "$tmp/square200.yaml"
# The square's writers: state, measurements, truth and status of each of its 4 agents, the
# reference of each of its 2 leaders, the monitor's summary.
writers=$((4 * 4 + 2 + 1))
# One join: join LOG [probe options]; prints the probe's exit status.
join() { local log=$1; shift; timeout -s KILL 60 "$probe" --domain "$domain" --seconds 30 --expect-writers $writers "$@" > "$log" 2>&1; echo $?; }
field() { sed -n "s/^probe: .* $1 \([0-9]*\).*/\1/p" "$2"; }

case $case_name in
  third_party_participant)
    joins=${BSW_JOINS:-20}
    setsid env BUILD_DIR="$build" "$src/scripts/run_square.sh" --scenario "$tmp/square200.yaml" --clock real \
      --duration 3600 --domain "$domain" --no-report --out "$tmp/run" > "$tmp/run.log" 2>&1 &
    sq=$!
    groups+=("$sq")
    t0=$(date +%s)
    until grep -q 'alive 4/4' "$tmp/run/logs/monitor.err" 2>/dev/null || [ $(( $(date +%s) - t0 )) -gt 120 ]; do sleep 0.5; done
    for mode in listener types_registered; do
      flag=(); [ $mode = types_registered ] && flag=(--register-types)
      crashed=0 short=0 typed_ok=0
      for i in $(seq "$joins"); do
        log=$tmp/probe_${mode}_$i.log
        rc=$(join "$log" "${flag[@]}")
        w=$(field writers "$log")
        [ "$rc" -ge 128 ] && crashed=$((crashed + 1))
        [ "$rc" -eq 0 ] && [ "${w:-0}" -eq $writers ] || short=$((short + 1))
        # Every writer's TypeObject but the 4 Measurements writers' (a listener only: the types
        # announced are those of the 15 other writers' topics, and the 6 types it is told of).
        if [ $mode = listener ]; then
          [ "$(field typeobjects "$log")" = 15 ] && [ "$(field types_discovered "$log")" = 6 ] &&
            ! grep -q '^typeobject on .*/measurements$' "$log" && typed_ok=$((typed_ok + 1))
        fi
        [ "$rc" -eq 0 ] || echo "  join $mode $i: exit $rc, $(head -n 1 "$log")"
      done
      echo "  $mode: $crashed of $joins joins crashed, $short did not discover all $writers writers"
      check "a plain participant ($mode) never crashed ($crashed/$joins)" "[ $crashed -eq 0 ]"
      check "it discovered all $writers writers every time ($((joins - short))/$joins)" "[ $short -eq 0 ]"
      if [ $mode = listener ]; then
        echo "  last join:"; sed 's/^/    /' "$tmp/probe_listener_$joins.log"
        check "every join was given the TypeObjects of 15 writers, Measurements' excepted, and discovered 6 types ($typed_ok/$joins)" \
          "[ $typed_ok -eq $joins ]"
      fi
    done
    check "the swarm kept flying: still running, the monitor sees 4/4 alive" \
      "kill -0 $sq && tail -n 1 $tmp/run/logs/monitor.err | grep -q 'alive 4/4'"
    tail -n 1 "$tmp/run/logs/monitor.err"
    stop_group "$sq"
    groups=()
    ;;

  discovery_server)
    # The server exactly as the README starts it, on a port of this test's own.
    port=$((11811 + domain))
    fast-discovery-server -i 0 -l 127.0.0.1 -p $port > "$tmp/server.log" 2>&1 &
    server=$!
    pids+=("$server")
    sleep 1
    check "the Discovery Server runs on 127.0.0.1:$port" "kill -0 $server"
    export ROS_DISCOVERY_SERVER=127.0.0.1:$port
    # A tool joins mid-flight through the same server only (no multicast discovery), as a
    # SUPER_CLIENT: a CLIENT (ROS_DISCOVERY_SERVER) is told only of the participants it shares a
    # topic with, none for a tool without endpoints.
    ( sleep 12; join "$tmp/probe.log" --super-client 127.0.0.1:$port > "$tmp/probe.rc" ) &
    pids+=($!)
    # 30 s: at 20 s the bearing error of the acquisition is still 9.9e-3, against a 1e-2 bound.
    BUILD_DIR=$build "$src/scripts/run_square.sh" --scenario "$tmp/square200.yaml" --clock real --duration 30 \
      --domain "$domain" --no-report --out "$tmp/ds" > "$tmp/ds.log" 2>&1; rc=$?
    tail -n 9 "$tmp/ds.log"
    wait "${pids[-1]}"
    cat "$tmp/probe.log"
    check "the Discovery Server is still running after the flight" "kill -0 $server"
    check "the square through the Discovery Server passes its phases (exit $rc)" "[ $rc -eq 0 ]"
    check "its summary says every phase passed" "grep -q '^  \"pass\": true' $tmp/ds/summary.json"
    steps=$(sed -n 's/.*"control_steps": \([0-9]*\).*/\1/p' "$tmp/ds/summary.json")
    check "the monitor logged control steps ($steps)" "[ '${steps:-0}' -gt 0 ]"
    # Each agent of the square has the 3 others as neighbours, and heard every one of them.
    for id in 1 2 3 4; do
      line=$(grep '^received' "$tmp/ds/logs/agent_$id.log")
      heard=$(echo "$line" | grep -o ': [1-9][0-9]*' | wc -l)
      check "agent $id heard its 3 neighbours through the server ($line)" "[ $heard -eq 3 ]"
    done
    check "a super client of the server discovered all $writers writers and survived (exit $(cat $tmp/probe.rc))" \
      "[ '$(cat $tmp/probe.rc)' = 0 ] && [ '$(field writers $tmp/probe.log)' = $writers ]"
    # The server stops cleanly on SIGINT (it handles no other signal).
    kill -INT "$server"
    wait "$server"; server_rc=$?
    check "the server shut down cleanly on SIGINT (exit $server_rc)" "[ $server_rc -eq 0 ] && grep -q 'Server shut down' $tmp/server.log"
    ;;

  *) echo "unknown case $case_name"; exit 2 ;;
esac
for p in "${pids[@]}"; do wait "$p" 2>/dev/null; done
left=$(domain_shm | wc -l)
check "no shared-memory files left on domain $domain" "[ $left -eq 0 ]"
exit $fail
