#!/usr/bin/env bash
# The agent process built with ThreadSanitizer flies the real-time square: its DDS listener
# threads and its control loop share the inbox, and TSan reports any access to it (or to anything
# else) that two threads make without an ordering between them. gcc, BSW_TSAN, -O1 -g1, no LTO;
# only bsw_agent is built, into OUT_DIR/build (kept: a second run rebuilds what changed).
# The four agents are the TSan build's; the leader process and the monitor are the main build's.
# The square flies at 200 Hz for SECONDS (default 20) with normal scheduling: an instrumented loop
# is several times slower, and SCHED_FIFO would let it starve the others. Any TSan report, or a
# run that does not complete with every agent, fails. The executables are checked to be what
# they should be: the agent instrumented, the others not rebuilt (run_square.sh --no-build).
# Usage: tsan.sh [--build-only] SOURCE_DIR MAIN_BUILD_DIR OUT_DIR DOMAIN [SECONDS]
# --build-only: only the build (CTest's dds.tsan_build, which may run beside other cases; the
# flight, dds.tsan_agent, runs alone and finds the agent built).
set -euo pipefail
build_only=0
if [ "${1:-}" = --build-only ]; then build_only=1; shift; fi
src=$1
main=$2
out=$3
domain=$4
seconds=${5:-20}
build=$out/build
start=$(date +%s)
mkdir -p "$build"
if [ ! -f "$build/CMakeCache.txt" ]; then
  # -O1 -g1: enough for TSan's reports (functions and lines), and quicker to build.
  if ! cmake -S "$src" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" \
      -DBUILD_TESTING=OFF -DBSW_LTO=OFF -DBSW_TSAN=ON -DBSW_WERROR=ON > "$build/configure.log" 2>&1; then
    cat "$build/configure.log"
    exit 1
  fi
fi
if ! cmake --build "$build" --target bsw_agent -j"$(nproc)" > "$build/build.log" 2>&1; then
  grep -E 'error' -A5 "$build/build.log" | head -80 || tail -20 "$build/build.log"
  echo "tsan: the build failed, see $build/build.log" >&2
  exit 1
fi
echo "tsan: bsw_agent built with ThreadSanitizer in $(( $(date +%s) - start )) s"
[ "$build_only" -eq 0 ] || exit 0

# run_square.sh takes its executables from one build folder: this one has the TSan agent and the
# main build's other executables.
mixed=$out/mixed
rm -rf "$mixed" "$out/run" "$out"/tsan.*
mkdir -p "$mixed/agent"
for d in sim leader monitor share; do ln -s "$main/$d" "$mixed/$d"; done
ln -s "$build/agent/bsw_agent" "$mixed/agent/bsw_agent"
# Not `nm | grep -q`: under pipefail, grep leaving at the first match can kill nm with SIGPIPE,
# and the pipeline then fails though the symbol is there (it did so in CI).
tsan_symbols=$(nm "$build/agent/bsw_agent" | grep -c ' U __tsan_' || true)
if [ "$tsan_symbols" -eq 0 ]; then
  echo "tsan: $build/agent/bsw_agent is not instrumented" >&2
  exit 1
fi
sed -E 's/^rates: .*/rates: {control_hz: 200, integration_hz: 200, log_hz: 100}/' "$src/scenarios/square.yaml" > "$out/square200.yaml"

rc=0
# Suppressed: what comes from Fast DDS itself, not built with TSan (tests/tsan.supp says what).
TSAN_OPTIONS="log_path=$out/tsan halt_on_error=0 second_deadlock_stack=1 suppressions=$src/tests/tsan.supp" BUILD_DIR=$mixed \
  "$src/scripts/run_square.sh" --clock real --duration "$seconds" --scenario "$out/square200.yaml" --domain "$domain" \
  --out "$out/run" --rt-priority 0 --no-report --no-build > "$out/run_square.log" 2>&1 || rc=$?
tail -4 "$out/run_square.log"
grep -h "stopped at step" "$out"/run/logs/agent_*.log | sed 's/^\[[^]]*\] \[[a-z]*\] /tsan: /' || true
reports=$(cat "$out"/tsan.* 2>/dev/null | grep -c "^WARNING: ThreadSanitizer" || true)
if [ "$reports" -ne 0 ]; then
  cat "$out"/tsan.* | head -120
  echo "tsan: $reports ThreadSanitizer report(s), in $out/tsan.*" >&2
  exit 1
fi
# A short flight ends inside the acquisition phase: the phases fail (exit 1); the run must have
# completed with every agent in every sample.
outcome=$(grep -o '"outcome": *"[a-z]*"' "$out/run/summary.json" 2>/dev/null || true)
if [ "$rc" -gt 1 ] || [[ "$outcome" != *completed* ]]; then
  echo "tsan: the run did not complete with every agent (run_square.sh exit $rc, $outcome)" >&2
  exit 1
fi
echo "tsan: no race reported by 4 instrumented agents over ${seconds} s of real-time flight; total $(( $(date +%s) - start )) s"
