#!/usr/bin/env bash
# Where the test suite's time went, from the last CTest run of a build folder: each test's time,
# longest first, and how the tests add up against the wall time CTest reported (BENCHMARKS.md,
# "The test suite's time"). Reads BUILD_DIR/Testing/Temporary/LastTest.log; runs nothing.
#   scripts/suite_times.sh [BUILD_DIR] [--top N]   (default: build/, the 25 longest)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$root/build top=25
while [ $# -gt 0 ]; do
  case "$1" in
    --top) top=$2; shift 2 ;;
    -h|--help) sed -n '2,5p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) build=$1; shift ;;
  esac
done
log=$build/Testing/Temporary/LastTest.log
[ -f "$log" ] || { echo "suite_times.sh: $log: no CTest run in $build (run scripts/test.sh, or ctest there)" >&2; exit 2; }
[[ "$top" =~ ^[0-9]+$ ]] || { echo "suite_times.sh: --top takes a number" >&2; exit 2; }
# A test's block: "N/M Test: NAME", then its output, then "Test time = S sec".
awk '/^[0-9]+\/[0-9]+ Test: / { name = substr($0, index($0, "Test: ") + 6) } /^Test time = / { print $4, name }' "$log" | sort -rn |
  awk -v top="$top" '
    { n++; sum += $1; if (n <= top) printf "%8.1f s  %s\n", $1, substr($0, index($0, " ") + 1) }
    END { printf "%d tests, %.0f s of test time in all\n", n, sum }'
# The wall time: CTest's own line in the suite's output is not in the log; its start and end are.
start=$(sed -n 's/^Start testing: //p' "$log" | head -1)
end=$(sed -n 's/^End testing: //p' "$log" | tail -1)
if [ -n "$start" ] && [ -n "$end" ]; then
  echo "CTest ran from $start to $end ($(( ($(date -d "$end" +%s) - $(date -d "$start" +%s)) / 60 )) min, to the minute)"
fi
