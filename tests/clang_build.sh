#!/usr/bin/env bash
# The core and its Catch2 tests built a second time, with Debian's clang instead of gcc, and run:
# code that only one compiler accepts (or that one compiler evaluates differently, such as the
# order of a call's arguments) fails here. No DDS (BSW_WITH_DDS=OFF), no LTO, warnings as errors
# as in the main build; only the target bsw_tests is built. The folder is kept, so a second run
# only rebuilds what changed.
# Usage: clang_build.sh SOURCE_DIR OUT_DIR CLANGXX
set -euo pipefail
src=$1
out=$2
cxx=${3:-clang++}
if ! command -v "$cxx" > /dev/null 2>&1; then
  echo "clang_build: no clang++ ('$cxx'); scripts/setup.sh installs Debian's clang" >&2
  exit 1
fi
echo "clang_build: $("$cxx" --version | head -1)"
start=$(date +%s)
mkdir -p "$out"
if [ ! -f "$out/CMakeCache.txt" ]; then
  if ! cmake -S "$src" -B "$out" -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=ON \
      -DBSW_WITH_DDS=OFF -DBSW_LTO=OFF -DBSW_WERROR=ON > "$out/configure.log" 2>&1; then
    cat "$out/configure.log"
    exit 1
  fi
fi
if ! grep -q '^CMAKE_CXX_COMPILER:[A-Z]*=.*clang' "$out/CMakeCache.txt"; then
  echo "clang_build: $out is not configured with clang" >&2
  exit 1
fi
if ! cmake --build "$out" --target bsw_tests -j"$(nproc)" > "$out/build.log" 2>&1; then
  grep -E 'error|warning' -A5 "$out/build.log" | head -80
  echo "clang_build: the build failed, see $out/build.log" >&2
  exit 1
fi
echo "clang_build: built in $(( $(date +%s) - start )) s"
# Every Catch2 case, then the golden initial states on their own (the promise of scenarios/README:
# the same initial states on every machine), which must have run and passed.
"$out/tests/bsw_tests"
golden=$("$out/tests/bsw_tests" "[golden]" 2>&1) || { echo "$golden"; exit 1; }
echo "$golden" | tail -2
grep -q "All tests passed ([0-9]* assertions in 1 test case)" <<< "$golden" || { echo "clang_build: the golden test did not run" >&2; exit 1; }
echo "clang_build: golden initial states pass under clang; total $(( $(date +%s) - start )) s"
