#!/usr/bin/env bash
# Fuzzes the scenario loader (tests/fuzz/fuzz_scenario.cpp) with libFuzzer for a bounded time,
# with the core built by Debian's clang under AddressSanitizer and UndefinedBehaviorSanitizer.
# The corpus starts from every shipped scenario (scenarios/*.yaml); findings (crashes, sanitizer
# reports, other exceptions) are written to OUT_DIR/findings and fail the run.
# Usage: fuzz.sh SOURCE_DIR OUT_DIR [CLANGXX] [SECONDS]
set -euo pipefail
src=$1
out=$2
cxx=${3:-clang++}
seconds=${4:-${BSW_FUZZ_SECONDS:-30}}
if ! command -v "$cxx" > /dev/null 2>&1; then
  echo "fuzz: no clang++ ('$cxx'); scripts/setup.sh installs Debian's clang" >&2
  exit 1
fi
mkdir -p "$out"
if [ ! -f "$out/CMakeCache.txt" ]; then
  if ! cmake -S "$src" -B "$out" -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBUILD_TESTING=OFF \
      -DBSW_WITH_DDS=OFF -DBSW_LTO=OFF -DBSW_WERROR=ON -DBSW_SANITIZE=ON -DBSW_FUZZ=ON > "$out/configure.log" 2>&1; then
    cat "$out/configure.log"
    exit 1
  fi
fi
if ! cmake --build "$out" --target bsw_fuzz_scenario -j"$(nproc)" > "$out/build.log" 2>&1; then
  grep -E 'error' -A5 "$out/build.log" | head -80 || tail -20 "$out/build.log"
  echo "fuzz: the build failed, see $out/build.log" >&2
  exit 1
fi
corpus=$out/corpus
mkdir -p "$corpus" "$out/findings"
cp "$src"/scenarios/*.yaml "$corpus"/
rm -f "$out"/findings/*
echo "fuzz: $("$cxx" --version | head -1); ${seconds} s on the scenario loader, corpus of $(ls "$corpus" | wc -l) inputs"
rc=0
# -timeout: one input taking 10 s is a finding too (a loader must refuse quickly); inputs up to
# 16 KiB (the shipped scenarios are under 8 KiB).
UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 ASAN_OPTIONS=detect_leaks=1 \
  "$out/tests/fuzz/bsw_fuzz_scenario" "$corpus" -max_total_time="$seconds" -timeout=10 -max_len=16384 -rss_limit_mb=4096 \
  -artifact_prefix="$out/findings/" -print_final_stats=1 > "$out/fuzz.log" 2>&1 || rc=$?
grep -E '^stat::number_of_executed_units|^stat::new_units_added|^#[0-9]+ +DONE' "$out/fuzz.log" || true
if [ $rc -ne 0 ] || [ -n "$(ls -A "$out/findings")" ]; then
  tail -40 "$out/fuzz.log"
  echo "fuzz: FOUND a failing input (exit $rc): $(ls "$out/findings")" >&2
  exit 1
fi
echo "fuzz: no finding"
