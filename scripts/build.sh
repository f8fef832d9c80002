#!/usr/bin/env bash
# Configures (once) and builds the project into build/ (Release); incremental afterwards. Extra
# arguments go to CMake's configure step, e.g. scripts/build.sh -DBSW_SANITIZE=ON. BUILD_DIR
# overrides the folder. The full compiler output is in $BUILD_DIR/build.log.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
mkdir -p "$build"
# A configure step that failed (a missing package) leaves a cache but no build system: redo it.
if { [ ! -f "$build/Makefile" ] && [ ! -f "$build/build.ninja" ]; } || [ $# -gt 0 ]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=ON "$@" > "$build/configure.log" 2>&1 \
    || { cat "$build/configure.log"; exit 1; }
fi
if ! cmake --build "$build" -j"$(nproc)" > "$build/build.log" 2>&1; then
  grep -E 'error|Error|Stop' -A5 "$build/build.log" | head -80 || tail -20 "$build/build.log"
  echo "build failed: see $build/build.log" >&2
  exit 1
fi
