#!/usr/bin/env bash
# Runs a scenario in the in-process simulator (building first, unless --no-build), then draws the
# paper's figures and a report from its run folder (scripts/report.py):
#   scripts/simulate.sh SCENARIO --out DIR [--no-report] [--no-build] [bsw_simulate options...]
#   --no-report  no figures and no report
#   --no-build   run build/sim/bsw_simulate (BUILD_DIR) as it is, without building first
# Every other option goes to bsw_simulate (its options follow). Exits with bsw_simulate's
# status: 0 when every phase passes.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
args=() out="" report=1 build_first=1 help=0
while [ $# -gt 0 ]; do
  case $1 in
    --no-report) report=0; shift ;;
    --no-build) build_first=0; shift ;;
    --out) out=${2:-}; args+=("$1" "${2:-}"); shift $(( $# > 1 ? 2 : 1 )) ;;
    --out=*) out=${1#--out=}; args+=("$1"); shift ;;
    -h|--help) help=1; shift ;;
    *) args+=("$1"); shift ;;
  esac
done
if [ $help -eq 1 ]; then
  sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'
  echo
  if [ -x "$build/sim/bsw_simulate" ]; then
    "$build/sim/bsw_simulate" --help
  else
    echo "(no $build/sim/bsw_simulate yet: scripts/build.sh builds it, and then its options show here)"
  fi
  exit 0
fi
if [ $build_first -eq 1 ]; then
  "$root/scripts/build.sh" >&2
elif [ ! -x "$build/sim/bsw_simulate" ]; then
  echo "simulate.sh: --no-build: $build/sim/bsw_simulate: no such executable" >&2
  exit 2
fi
rc=0
[ -z "$out" ] || rm -f "$out/summary.json" "$out/report.md"   # a reused folder must not report an old run
"$build/sim/bsw_simulate" "${args[@]}" || rc=$?
# An interrupted run (Ctrl-C, exit 130) still has a run folder worth looking at.
if [ $report -eq 1 ] && [ -n "$out" ] && [ -s "$out/summary.json" ]; then
  "$root/scripts/report.py" "$out" -q || echo "simulate.sh: the report could not be made (see above)" >&2
fi
exit $rc
