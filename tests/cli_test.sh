#!/usr/bin/env bash
# Tests of the executables: --help, refusal with exit status 2 and a message naming the file, the
# field and the reason, and the generator writing a large formation that converges.
set -u
sim=$1 gen=$2 src=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAILED: $1"; fail=1; fi; }

"$sim" --help > "$tmp/help" 2>&1; check "bsw_simulate --help exits 0" "[ $? -eq 0 ] && grep -q -- --out $tmp/help"
"$gen" --help > "$tmp/help" 2>&1; check "bsw_generate --help exits 0" "[ $? -eq 0 ] && grep -q -- --leaders $tmp/help"

sed 's/^  complete: 1.0/  matrix: [[0, 1, 1, 1], [2, 0, 1, 1], [1, 1, 0, 1], [1, 1, 1, 0]]/' "$src/scenarios/square.yaml" > "$tmp/bad.yaml"
"$sim" "$tmp/bad.yaml" > "$tmp/out" 2>&1; rc=$?
check "a bad scenario exits 2" "[ $rc -eq 2 ]"
check "the error names file, field and reason" "grep -q 'bad.yaml: adjacency.matrix\[0\]\[1\]: asymmetric' $tmp/out"
"$sim" /nonexistent.yaml > "$tmp/out" 2>&1; check "a missing file is refused" "[ $? -ne 0 ]"

"$sim" "$src/scenarios/square.yaml" --check > "$tmp/out" 2>&1; check "--check accepts square.yaml" "[ $? -eq 0 ]"

"$gen" --n 40 --out "$tmp/lattice.yaml" > "$tmp/gen.log" 2>&1; rc=$?
check "bsw_generate writes a 40-agent lattice" "[ $rc -eq 0 ] && grep -q 'name: lattice_40' $tmp/lattice.yaml"
"$sim" "$tmp/lattice.yaml" -q --out "$tmp/run" > "$tmp/out" 2>&1; rc=$?
cat "$tmp/out"
check "the generated lattice converges (every phase passes)" "[ $rc -eq 0 ] && grep -q '^PASS' $tmp/out"
check "its run folder has 151 samples of 40 agents" "[ \$(wc -l < $tmp/run/agents.csv) -eq \$((151 * 40 + 1)) ]"
# Ctrl-C and SIGTERM end a run cleanly: exit 130, complete CSV lines, a summary that says so.
for sig in INT TERM; do
  "$sim" "$src/scenarios/icosahedron.yaml" -q --out "$tmp/int_$sig" > "$tmp/int.log" 2>&1 &
  pid=$!
  for _ in $(seq 100); do [ -s "$tmp/int_$sig/scenario.yaml" ] && break; sleep 0.02; done
  sleep 0.1
  kill -$sig $pid
  wait $pid; rc=$?
  check "SIG$sig stops a run with exit 130" "[ $rc -eq 130 ]"
  check "SIG$sig: summary.json says interrupted" "grep -q '\"interrupted\": true' $tmp/int_$sig/summary.json"
  check "SIG$sig: agents.csv ends with a complete line" "[ \"\$(tail -c1 $tmp/int_$sig/agents.csv | od -An -c | tr -d ' ')\" = '\\n' ] && [ \$(tail -1 $tmp/int_$sig/agents.csv | tr ',' '\n' | wc -l) -eq 17 ]"
done
exit $fail
