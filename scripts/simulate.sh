#!/usr/bin/env bash
# Runs a scenario in the in-process simulator (building first if needed):
#   scripts/simulate.sh SCENARIO --out DIR [bsw_simulate options...]
# See scripts/simulate.sh --help for every option. Exits 0 when every phase passes.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
"$root/scripts/build.sh" >&2
exec "$build/sim/bsw_simulate" "$@"
