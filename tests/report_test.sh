#!/usr/bin/env bash
# Tests of scripts/report.py: every figure at its exact pixel size, a report whose table equals
# summary.json, refusal of malformed run folders with exit status 2 and a message naming the file
# and the problem, a lost-and-rejoined agent's gap, and summary bands for a 12-agent formation.
#   tests/report_test.sh PATH/TO/bsw_simulate SOURCE_DIR
set -u
sim=$1 src=$2
py=/usr/bin/python3                      # Debian's, with matplotlib, numpy and PyYAML
report=$src/scripts/report.py
export PYTHONDONTWRITEBYTECODE=1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAILED: $1"; fail=1; fi; }

figures="fig05_trajectories fig06a_bearing_error fig06b_position_error fig07_attitude_error
  fig08_linear_velocity fig09_angular_velocity fig10_quaternions fig11_euler_angles graph"
size=1200x700                            # FIG_PIXELS of report.py

# Width x height from the PNG's IHDR chunk.
png_size() {
  "$py" -c 'import struct, sys
d = open(sys.argv[1], "rb").read(24)
assert d[:8] == b"\x89PNG\r\n\x1a\n" and d[12:16] == b"IHDR", "not a PNG"
print("%dx%d" % struct.unpack(">II", d[16:24]))' "$1" 2>/dev/null
}
# Every figure exists, is non-empty, has the expected size and is linked from report.md.
check_figures() {
  local dir=$1 f ok=0
  for f in $figures; do
    [ -s "$dir/figures/$f.png" ] || { echo "  missing or empty: $f.png"; ok=1; continue; }
    [ "$(png_size "$dir/figures/$f.png")" = "$size" ] || { echo "  $f.png is $(png_size "$dir/figures/$f.png")"; ok=1; }
    grep -q "](figures/$f.png)" "$dir/report.md" || { echo "  report.md does not link $f.png"; ok=1; }
  done
  return $ok
}

# Cut in the acquisition phase, the run may pass or fail its final threshold (1e-2) depending on
# the seeded start (bearing error 1.3e-2 at 20 s): exit 0 or 1 both write a complete run folder.
"$sim" "$src/scenarios/square.yaml" --out "$tmp/run" --duration 20 --log-hz 20 -q > "$tmp/sim.log" 2>&1
check "bsw_simulate writes a 20 s square at 20 Hz (exit 0 or 1)" "[ $? -le 1 ] && [ -s $tmp/run/agents.csv ] && [ -s $tmp/run/summary.json ]"
"$py" "$report" "$tmp/run" > "$tmp/out" 2> "$tmp/err"; rc=$?
check "report.py exits 0 on a good run folder" "[ $rc -eq 0 ]"
check "the last stdout line is 'report: PATH'" "[ \"\$(tail -1 $tmp/out)\" = 'report: $tmp/run/report.md' ]"
check "report.md exists" "[ -s $tmp/run/report.md ]"
check "every figure exists, is $size and is linked from report.md" "check_figures $tmp/run"
check "nothing on stderr" "[ ! -s $tmp/err ]"

# The table of the report equals summary.json: every phase and final, errors and thresholds.
cat > "$tmp/compare.py" <<'EOF'
import json, sys
summary = json.load(open(sys.argv[1] + "/summary.json"))
rows = {}
for line in open(sys.argv[1] + "/report.md"):
    cells = [c.strip() for c in line.strip().strip("|").split("|")]
    if len(cells) == 8 and cells[0] != "phase" and not cells[0].startswith("---"):
        rows.setdefault(cells[0], cells)
expected = [(p["name"], p) for p in summary["phases"]] + [("final", summary["final"])]
keys = ("t_start", "t_end", "max_bearing_error_end", "threshold_bearing_error",
        "max_attitude_error_end", "threshold_attitude_error")
compared = 0
for name, phase in expected:
    cells = rows.get(name)
    assert cells, f"no row for {name}"
    for key, cell in zip(keys, cells[1:7]):
        want = phase[key]
        got = None if cell == "—" else float(cell)
        assert (want is None and got is None) or (want is not None and got == float(want)), \
            f"{name}.{key}: report {cell} != summary {want}"
        compared += want is not None
    result = {True: "PASS", False: "FAIL", None: "not reached"}[phase["pass"]]
    assert cells[7] == result, f"{name}: result {cells[7]} != {result}"
assert list(rows)[:len(expected)] == [n for n, _ in expected], f"rows {list(rows)}"
print(f"{len(expected)} rows, {compared} numbers equal")
EOF
check "the report's table equals summary.json (20 s run)" "$py $tmp/compare.py $tmp/run"
"$sim" "$src/scenarios/square.yaml" --out "$tmp/full" --log-hz 10 -q > "$tmp/sim.log" 2>&1
"$py" "$report" "$tmp/full" -q > "$tmp/out" 2>&1
check "the report's table equals summary.json (full 210 s run, every phase reached)" "$py $tmp/compare.py $tmp/full"

# Malformed run folders: exit 2, and stderr names the file and the problem.
refused() {  # name, expected message (grep -E), then the command that breaks the copy in $d
  local name=$1 want=$2 d=$tmp/bad_$1
  mkdir -p "$d" && cp "$tmp/run"/{agents.csv,edges.csv,summary.json,scenario.yaml} "$d/"
  eval "$3"
  "$py" "$report" "$d" > "$d.out" 2> "$d.err"; local rc=$?
  grep -qE "^report: error: $d/$want\$" "$d.err"; local named=$?
  check "$name: exit 2 ($(cat "$d.err"))" "[ $rc -eq 2 ] && [ $named -eq 0 ]"
}
refused missing_agents "agents.csv: no such file" 'rm "$d/agents.csv"'
refused no_qw "agents.csv: missing column 'qw'" 'sed -i "1s/,qw,/,qq,/" "$d/agents.csv"'
refused nan_edge "edges.csv: line 7: NaN in bearing_error" \
  'awk -F, -v OFS=, "NR==7{\$4=\"nan\"}1" "$tmp/run/edges.csv" > "$d/edges.csv"'
refused nan_agent "agents.csv: line 30: NaN in px" \
  'awk -F, -v OFS=, "NR==30{\$4=\"nan\"}1" "$tmp/run/agents.csv" > "$d/agents.csv"'
refused empty_edges "edges.csv: empty file" ': > "$d/edges.csv"'
refused truncated "agents.csv: does not end with a newline \(truncated last line\)" \
  'head -c -25 "$tmp/run/agents.csv" > "$d/agents.csv"'
refused short_row "agents.csv: line 40: truncated: [0-9]+ of 17 fields" \
  'awk "NR==40{print substr(\$0, 1, 30); next}1" "$tmp/run/agents.csv" > "$d/agents.csv"'
refused empty_summary "summary.json: empty file" ': > "$d/summary.json"'
refused old_summary "summary.json: format_version 1: this tool reads format_version 2 .*" \
  'sed -i "s/\"format_version\": 2/\"format_version\": 1/" "$d/summary.json"'

# A lost and rejoined agent: agent 3's rows and its edges' rows removed for 5 <= t < 8 s.
mkdir -p "$tmp/gap" && cp "$tmp/run"/{summary.json,scenario.yaml} "$tmp/gap/"
awk -F, 'NR == 1 || !($2 == 3 && $1 >= 5 && $1 < 8)' "$tmp/run/agents.csv" > "$tmp/gap/agents.csv"
awk -F, 'NR == 1 || !(($2 == 3 || $3 == 3) && $1 >= 5 && $1 < 8)' "$tmp/run/edges.csv" > "$tmp/gap/edges.csv"
"$py" "$report" "$tmp/gap" -q > "$tmp/out" 2>&1; rc=$?
check "the gap case exits 0 with every figure" "[ $rc -eq 0 ] && check_figures $tmp/gap"
sed -n '/^## Gaps/,/^## Figures/p' "$tmp/gap/report.md" > "$tmp/gaps.md"
check "the Gaps section names agent 3 from 5 to 7.95 s, 60 samples" "grep -qE '^\| 3 \| 5\.0 \| 7\.95 \| 60 \| 4\.95 \| 8\.0 \|' $tmp/gaps.md"
check "the Gaps section lists no other agent" "[ \$(grep -cE '^\| [0-9]+ \|' $tmp/gaps.md) -eq 1 ]"
check "the Gaps section names agent 3's edges" "grep -q '1–3, 2–3, 3–4' $tmp/gaps.md"
check "the 20 s run reports no gaps" "sed -n '/^## Gaps/,/^## Figures/p' $tmp/run/report.md | grep -q '^None'"
# The plotted series break there (NaN), and only there.
cat > "$tmp/gap.py" <<'EOF'
import sys
import numpy as np
sys.path.insert(0, sys.argv[1] + "/scripts")
import report
run = report.Run(sys.argv[2])
a, e = run.agents, run.edges
t, (vx,) = report.decimate(a.times, [a.values["vx"]])
k = list(a.keys).index(3)
inside = (t >= 5) & (t < 8)
assert np.isnan(vx[inside, k]).all() and np.isfinite(vx[~inside, k]).all(), "agent 3's line"
assert np.isfinite(np.delete(vx, k, axis=1)).all(), "the other agents' lines"
et, (bearing,) = report.decimate(e.times, [e.values["bearing_error"]])
with3 = np.array([3 in pair for pair in e.pairs])
assert np.isnan(bearing[(et >= 5) & (et < 8)][:, with3]).all(), "agent 3's edges"
assert np.isfinite(bearing[:, ~with3]).all() and np.isfinite(bearing[~((et >= 5) & (et < 8))]).all()
EOF
# The same through decimation (100 samples of 401, stride 5): a gap still breaks the line.
cat >> "$tmp/gap.py" <<'EOF'
t, (vx,) = report.decimate(a.times, [a.values["vx"]], limit=100)
assert len(t) <= 100, len(t)
inside = (t >= 5) & (t < 8)        # samples 0.25 s apart: each stands for the 5 samples from it
assert inside.sum() == 12 and np.isnan(vx[inside, k]).all() and np.isfinite(vx[~inside, k]).all(), "decimated agent 3"
EOF
check "the plotted series of agent 3 and its edges are NaN in the gap, finite elsewhere" "$py $tmp/gap.py $src $tmp/gap"

# 12 agents and 30 edges: summary bands, every figure.
"$sim" "$src/scenarios/icosahedron.yaml" --out "$tmp/ico" --duration 10 --log-hz 20 -q > "$tmp/sim.log" 2>&1
"$py" "$report" "$tmp/ico" --out "$tmp/ico_report" -q > "$tmp/out" 2>&1; rc=$?
check "the icosahedron run exits 0, --out holds every figure" "[ $rc -eq 0 ] && check_figures $tmp/ico_report"
check "--out: the last line names its report.md" "[ \"\$(tail -1 $tmp/out)\" = 'report: $tmp/ico_report/report.md' ]"
check "its edge figures are summary bands" "grep -A2 'figures/fig06a_bearing_error.png' $tmp/ico_report/report.md | grep -q 'summary bands'"
check "its agent figures are summary bands" "grep -A2 'figures/fig08_linear_velocity.png' $tmp/ico_report/report.md | grep -q 'summary bands'"
check "the square's figures are not" "! grep -q 'summary bands' $tmp/run/report.md"
check "the icosahedron's table equals summary.json" "cp $tmp/ico/summary.json $tmp/ico_report/ && $py $tmp/compare.py $tmp/ico_report"

# --animate: an animated GIF of the formation, 640x480, shown in the report.
"$py" "$report" "$tmp/ico" --out "$tmp/ico_anim" --animate -q > "$tmp/out" 2>&1; rc=$?
check "--animate exits 0" "[ $rc -eq 0 ]"
check "animation.gif is a 640x480 GIF of 120 frames" "$py -c 'import sys; from PIL import Image
im = Image.open(sys.argv[1]); assert im.format == \"GIF\" and im.size == (640, 480) and im.n_frames == 120, (im.format, im.size, im.n_frames)' $tmp/ico_anim/figures/animation.gif"
check "the report shows it" "grep -q '](figures/animation.gif)' $tmp/ico_anim/report.md"
check "without --animate there is none" "[ ! -e $tmp/ico_report/figures/animation.gif ] && ! grep -q animation.gif $tmp/ico_report/report.md"

[ $fail -eq 0 ] && echo "report_test: all passed" || echo "report_test: FAILED"
exit $fail
