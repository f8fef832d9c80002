#!/usr/bin/env bash
# The test suite: installs dependencies, builds, runs the tests with CTest, and ends with the count
# of the tests that passed, failed and were skipped (each skipped and failed one named).
#   scripts/test.sh [--quick] [CTEST_OPTIONS...]
#   --quick   the quick tier, a few minutes: the tests labelled quick (ctest -L quick): every
#             Catch2 case (core.*), harness.skips, cli.executables, runfolder.format, dds.registry,
#             scenarios.every_shipped_scenario, and dds.lockstep_equals_inprocess over 20 s of the
#             square instead of 210 (BSW_LOCKSTEP_DURATION)
#   CTEST_OPTIONS go to ctest, e.g. -R '^dds\.commands$' or -L quick.
# A test that cannot run here (it needs root, network namespaces or a tool) exits 77 and CTest
# reports it skipped, its reason in its output. BSW_REQUIRE_ALL=1 (CI: .ci/run) makes a skip a
# failure: such a test fails saying why, and any test still skipped or not run fails the suite.
# Exit status: CTest's (0: no test failed), or 1 when BSW_REQUIRE_ALL=1 and a test was skipped.
# BUILD_DIR overrides the build folder.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
quick=()
if [ "${1:-}" = --quick ]; then
  shift
  quick=(-L quick)
  export BSW_LOCKSTEP_DURATION=${BSW_LOCKSTEP_DURATION:-20}
fi
case "${1:-}" in -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;; esac
"$root/scripts/setup.sh"
"$root/scripts/build.sh"
cd "$build"
junit=$build/Testing/test-results.xml
rm -f "$junit"
rc=0
start=$SECONDS
ctest --output-on-failure -j"$(nproc)" --timeout 600 --output-junit "$junit" "${quick[@]}" "$@" || rc=$?
# The count, from CTest's JUnit file: status run (passed), fail, notrun or disabled (skipped).
count=""
if [ -s "$junit" ]; then
  count=$(/usr/bin/python3 - "$junit" <<'EOF'
import sys
import xml.etree.ElementTree as ET
by = {"passed": [], "failed": [], "skipped": []}
for c in ET.parse(sys.argv[1]).getroot().iter("testcase"):
    status = c.get("status")
    kind = "passed" if status == "run" else "failed" if status == "fail" else "skipped"
    why = c.find("skipped")
    by[kind].append(c.get("name") + (f" ({why.get('message')})" if why is not None and why.get("message") else ""))
for kind in ("failed", "skipped"):
    for name in by[kind]:
        print(f"test.sh: {kind}: {name}")
print(f"test.sh: {len(by['passed'])} passed, {len(by['failed'])} failed, {len(by['skipped'])} skipped")
EOF
  ) || count=""
fi
if [ -n "$count" ]; then
  echo "$count, in $(( SECONDS - start )) s of CTest"
else
  echo "test.sh: no count: CTest wrote no readable $junit (ctest exit $rc)" >&2
fi
if [ "${BSW_REQUIRE_ALL:-0}" = 1 ] && [ "$rc" -eq 0 ]; then
  skipped=$(sed -n 's/^test.sh: [0-9]* passed, [0-9]* failed, \([0-9]*\) skipped$/\1/p' <<< "$count")
  if [ "${skipped:-unknown}" != 0 ]; then
    echo "test.sh: BSW_REQUIRE_ALL=1: ${skipped:-an unknown number of} test(s) skipped or not run, and every test must run here" >&2
    rc=1
  fi
fi
exit $rc
