#!/usr/bin/env bash
# Runs a scenario in the in-process simulator (building first if needed), then draws the paper's
# figures and a report from its run folder (scripts/report.py):
#   scripts/simulate.sh SCENARIO --out DIR [--no-report] [bsw_simulate options...]
# See build/sim/bsw_simulate --help for every option. Exits with bsw_simulate's status: 0 when
# every phase passes.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
args=() out="" report=1
while [ $# -gt 0 ]; do
  case $1 in
    --no-report) report=0; shift ;;
    --out) out=${2:-}; args+=("$1" "${2:-}"); shift $(( $# > 1 ? 2 : 1 )) ;;
    --out=*) out=${1#--out=}; args+=("$1"); shift ;;
    -h|--help) sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'; echo; args+=("$1"); shift ;;
    *) args+=("$1"); shift ;;
  esac
done
"$root/scripts/build.sh" >&2
rc=0
[ -z "$out" ] || rm -f "$out/summary.json" "$out/report.md"   # a reused folder must not report an old run
"$build/sim/bsw_simulate" "${args[@]}" || rc=$?
# An interrupted run (Ctrl-C, exit 130) still has a run folder worth looking at.
if [ $report -eq 1 ] && [ -n "$out" ] && [ -s "$out/summary.json" ]; then
  "$root/scripts/report.py" "$out" -q || echo "simulate.sh: the report could not be made (see above)" >&2
fi
exit $rc
