"""scripts/report.py (CTest report.figures_and_errors): every figure at its exact pixel size, a
report whose table equals summary.json, refusal of malformed run folders with exit status 2 and
a message naming the file and the problem, the scenario's numbers taken from summary.json and none
from scenario.yaml (garbage there changes nothing, PyYAML is not needed), a lost-and-rejoined
agent's gap, and summary bands for a 12-agent formation."""
import json
import re
import shutil
import struct

import numpy as np
import pytest

from harness import PYTHON, SOURCE_DIR, read_run, read_summary

import report                         # scripts/report.py, on the path through harness

FIGURES = ("fig05_trajectories fig06a_bearing_error fig06b_position_error fig07_attitude_error "
           "fig08_linear_velocity fig09_angular_velocity fig10_quaternions fig11_euler_angles graph").split()
SIZE = (1200, 700)                    # FIG_PIXELS of report.py, stated here on purpose
REPORT = SOURCE_DIR / "scripts" / "report.py"


def png_size(path):
    """Width, height from the PNG's IHDR chunk."""
    data = path.read_bytes()[:24]
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR", f"{path}: not a PNG"
    return struct.unpack(">II", data[16:24])


def figure_problems(folder):
    """What is wrong with the figures of a report folder: each exists, is non-empty, has the
    expected size and is linked from report.md (empty: nothing)."""
    problems = []
    text = (folder / "report.md").read_text()
    for f in FIGURES:
        png = folder / "figures" / f"{f}.png"
        if not png.is_file() or png.stat().st_size == 0:
            problems.append(f"missing or empty: {f}.png")
            continue
        if png_size(png) != SIZE:
            problems.append(f"{f}.png is {png_size(png)}")
        if f"](figures/{f}.png)" not in text:
            problems.append(f"report.md does not link {f}.png")
    return problems


def table_equals_summary(report_md, summary):
    """Asserts the report's per-phase table equals summary.json, every phase and final, errors,
    thresholds and result; returns (rows, numbers compared)."""
    rows = {}
    for line in report_md.read_text().split("\n"):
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
    print(f"{report_md}: {len(expected)} rows, {compared} numbers equal")
    return len(expected), compared


def gaps_section(report_md):
    """The lines from '## Gaps' to '## Figures'."""
    text = report_md.read_text()
    return text[text.index("## Gaps"):text.index("## Figures")]


@pytest.fixture(scope="module")
def sim(build_dir):
    return build_dir / "sim" / "bsw_simulate"


def make_report(launcher, name, folder, *options):
    return launcher.run(f"report_{name}", [PYTHON, "-B", REPORT, folder, *options], timeout=300,
                        separate_stderr=True)


# ------------------------------------------------------------------- a 20 s square at 20 Hz

@pytest.fixture(scope="module")
def square(launcher, sim, source_dir, workdir):
    run = workdir / "run"
    simulated = launcher.run("sim_square", [sim, source_dir / "scenarios" / "square.yaml", "--out", run,
                                            "--duration", 20, "--log-hz", 20, "-q"], timeout=120)
    return simulated, make_report(launcher, "square", run), run


def test_simulate_writes_a_20_s_square_at_20_hz(square):
    simulated, _, run = square
    # 20 s is half the acquisition phase: from square.yaml's seeded start the bearing error is
    # still 1.3e-2 at 20 s, above the 1e-2 final threshold, so the run completes and fails (exit 1,
    # deterministic); the report is drawn all the same.
    assert simulated.returncode == 1, simulated.tail()
    assert read_summary(run)["outcome"] == "completed"
    assert (run / "agents.csv").stat().st_size > 0


def test_report_exits_0_on_a_good_run_folder(square):
    _, made, _ = square
    assert made.returncode == 0, made.tail()


def test_the_last_stdout_line_is_report_path(square):
    _, made, run = square
    assert made.output().rstrip("\n").split("\n")[-1] == f"report: {run}/report.md"


def test_report_md_exists(square):
    assert (square[2] / "report.md").stat().st_size > 0


def test_every_figure_exists_has_its_size_and_is_linked(square):
    assert figure_problems(square[2]) == []


def test_nothing_on_stderr(square):
    assert square[1].errors() == ""


def test_the_table_equals_summary_json_20_s(square):
    rows, compared = table_equals_summary(square[2] / "report.md", read_summary(square[2]))
    assert rows >= 2 and compared > 0


def test_the_table_equals_summary_json_full_210_s_every_phase_reached(launcher, sim, source_dir, workdir):
    full = workdir / "full"
    simulated = launcher.run("sim_full", [sim, source_dir / "scenarios" / "square.yaml", "--out", full,
                                          "--log-hz", 10, "-q"], timeout=300)
    assert simulated.returncode == 0, simulated.tail()
    made = make_report(launcher, "full", full, "-q")
    assert made.returncode == 0, made.tail()
    summary = read_summary(full)
    assert all(p["pass"] is not None for p in summary["phases"]), "a phase was not reached"
    table_equals_summary(full / "report.md", summary)


# ------------------------------------------------------- Fig. 5: the path and the formation

@pytest.fixture(scope="module")
def flown(launcher, sim, source_dir, workdir):
    """The whole square (210 s, about 106 m along x, a 1 m square turned by 90 degrees from 150 s)
    at 10 Hz, and its Fig. 5 as report.py draws it."""
    folder = workdir / "fig5"
    simulated = launcher.run("sim_fig5", [sim, source_dir / "scenarios" / "square.yaml", "--out", folder,
                                          "--log-hz", 10, "-q"], timeout=300)
    assert simulated.returncode == 0, simulated.tail()
    run = report.Run(str(folder))
    fig = report.trajectory_figure(run)
    yield run, fig
    report.plt.close(fig)


def test_fig5_has_two_panels_the_path_and_the_formation_in_its_own_frame(flown):
    _, fig = flown
    assert len(fig.axes) == 2
    path, frame = fig.axes
    assert path.get_title() == "the path, world frame"
    assert frame.get_title().startswith("the formation in its own frame")


def test_fig5s_path_panel_spans_the_flight_and_its_formation_panel_the_formation(flown):
    _, fig = flown
    path, frame = fig.axes
    flight = abs(path.get_xlim()[1] - path.get_xlim()[0])
    formation = max(abs(hi - lo) for lo, hi in (frame.get_xlim(), frame.get_ylim(), frame.get_zlim()))
    # The flight's 106 m (117 m with the margins) against the widest snapshot, the random start's
    # (3.6 m with the margins).
    assert flight > 100 and formation < 6, (flight, formation)


def test_fig5s_formation_frame_holds_the_square_through_its_90_degree_turn(flown):
    run, _ = flown
    a = run.agents

    def framed(t):
        s = int(np.searchsorted(a.times, t))
        p, here, _ = report.formation_at(run, s)
        return report.in_formation_frame(p, here, report.heading_at(run, s, here)), p

    before, world_before = framed(140.0)
    after, world_after = framed(210.0)
    # The square is 1 m (scale 1 again after its scale manoeuvres), centred on 0 in its frame.
    assert np.abs(before.mean(axis=0)).max() < 1e-9
    assert np.linalg.norm(before[0] - before[1]) == pytest.approx(1.0, abs=1e-2)
    # In the world the turn moved the agents about their centroid by 0.5 m along an axis (the 1 m
    # square stands in the x-z plane, and turns into the y-z plane); in the formation's frame it is
    # the same square (4e-4 m here), within 1e-2 m.
    turned = (world_after - world_after.mean(axis=0)) - (world_before - world_before.mean(axis=0))
    assert np.abs(turned).max() > 0.4
    assert np.abs(after - before).max() < 1e-2


# ---------------------------------------------------------------- malformed run folders

def set_field(path, line, field, value):
    """Field `field` (1-based) of line `line` (1-based) of a CSV file set to value."""
    lines = path.read_text().split("\n")
    cells = lines[line - 1].split(",")
    cells[field - 1] = value
    lines[line - 1] = ",".join(cells)
    path.write_text("\n".join(lines))


def shorten_line(path, line, chars):
    lines = path.read_text().split("\n")
    lines[line - 1] = lines[line - 1][:chars]
    path.write_text("\n".join(lines))


def edit_summary(folder, change):
    """summary.json of a folder changed in place by change(dict)."""
    path = folder / "summary.json"
    summary = json.loads(path.read_text())
    change(summary)
    path.write_text(json.dumps(summary, indent=1))


BREAKERS = {  # name: (the message after FOLDER/, a regular expression; how the copy is broken)
    "missing_agents": (r"agents\.csv: no such file", lambda d: (d / "agents.csv").unlink()),
    "no_qw": (r"agents\.csv: missing column 'qw'",
              lambda d: (d / "agents.csv").write_text((d / "agents.csv").read_text().replace(",qw,", ",qq,", 1))),
    "nan_edge": (r"edges\.csv: line 7: NaN in bearing_error", lambda d: set_field(d / "edges.csv", 7, 4, "nan")),
    "nan_agent": (r"agents\.csv: line 30: NaN in px", lambda d: set_field(d / "agents.csv", 30, 4, "nan")),
    "empty_edges": (r"edges\.csv: empty file", lambda d: (d / "edges.csv").write_bytes(b"")),
    "truncated": (r"agents\.csv: does not end with a newline \(truncated last line\)",
                  lambda d: (d / "agents.csv").write_bytes((d / "agents.csv").read_bytes()[:-25])),
    "short_row": (r"agents\.csv: line 40: truncated: [0-9]+ of 17 fields", lambda d: shorten_line(d / "agents.csv", 40, 30)),
    "empty_summary": (r"summary\.json: empty file", lambda d: (d / "summary.json").write_bytes(b"")),
    "old_summary": (r"summary\.json: format_version 8: this tool reads format_version 9 .*",
                    lambda d: (d / "summary.json").write_text(
                        (d / "summary.json").read_text().replace('"format_version": 9', '"format_version": 8'))),
    "no_resolved_gains": (r"summary\.json: missing key 'resolved_scenario\.gains\.leader_attitude'",
                          lambda d: edit_summary(d, lambda s: s["resolved_scenario"]["gains"].pop("leader_attitude"))),
    "bad_manoeuvre": (r"summary\.json: resolved_scenario\.schedule\.phases\[4\]\.manoeuvres\[0\]\.kind: "
                      r"unknown manoeuvre 'roll'",
                      lambda d: edit_summary(d, lambda s: s["resolved_scenario"]["schedule"]["phases"][4]["manoeuvres"][0]
                                             .update(kind="roll"))),
}


@pytest.mark.parametrize("name", list(BREAKERS))
def test_a_malformed_run_folder_exits_2_naming_file_and_problem(square, launcher, workdir, name):
    want, breaker = BREAKERS[name]
    d = workdir / f"bad_{name}"
    d.mkdir()
    for f in ("agents.csv", "edges.csv", "summary.json", "scenario.yaml"):
        shutil.copy(square[2] / f, d / f)
    breaker(d)
    made = make_report(launcher, f"bad_{name}", d)
    print(made.errors())
    assert made.returncode == 2
    lines = made.errors().rstrip("\n").split("\n")
    assert len(lines) == 1, "one line on stderr"
    assert re.fullmatch(f"report: error: {re.escape(str(d))}/{want}", lines[0])


# ------------------------------------------- every scenario number from summary.json, none from YAML

GARBAGE = "{{{ this is not a scenario: [\n\tgains: {formation: {kp: 99, kv: 99}}\n"


def square_gains():
    """square.yaml's formation and attitude gains, by a tiny parse of its two flow mappings."""
    text = (SOURCE_DIR / "scenarios" / "square.yaml").read_text()
    kp, kv = re.search(r"^  formation: \{kp: (\S+), kv: (\S+)\}", text, re.M).groups()
    kq, kw = re.search(r"^  attitude: \{kq: (\S+), kw: (\S+)\}", text, re.M).groups()
    return float(kp), float(kv), float(kq), float(kw)


def scenario_rows(report_md):
    """The parameter table of the report's Scenario section: {parameter: value}."""
    text = report_md.read_text()
    section = text[text.index("## Scenario"):text.index("Schedule phases")]
    return dict(re.findall(r"^\| (.+?) \| (.*?) \|$", section, re.M))


def gains_of(rows, name):
    """{'kp': 0.5, ...} from a row such as 'kp 0.5, kv 2.0, accel_feedforward 1.0, rotating_frame false'."""
    value = next(v for k, v in rows.items() if k.startswith(f"gains: {name} "))
    return {k: {"true": True, "false": False}.get(v) if v in ("true", "false") else float(v)
            for k, v in (item.split(" ") for item in value.split(", "))}


def copy_run(square, workdir, name):
    d = workdir / name
    d.mkdir()
    for f in ("agents.csv", "edges.csv", "summary.json", "scenario.yaml"):
        shutil.copy(square[2] / f, d / f)
    return d


@pytest.fixture(scope="module")
def garbage(square, launcher, workdir):
    """The 20 s square's folder with scenario.yaml replaced by text no YAML parser reads."""
    d = copy_run(square, workdir, "garbage")
    (d / "scenario.yaml").write_text(GARBAGE)
    return make_report(launcher, "garbage", d, "-q"), d


def test_a_folder_with_a_garbage_scenario_yaml_still_makes_its_report(garbage):
    made, d = garbage
    assert made.returncode == 0, made.tail()
    assert made.errors() == ""
    assert figure_problems(d) == []


def test_its_report_shows_square_yamls_gains(garbage):
    kp, kv, kq, kw = square_gains()
    rows = scenario_rows(garbage[1] / "report.md")
    assert gains_of(rows, "formation") == {"kp": kp, "kv": kv, "accel_feedforward": 1.0, "rotating_frame": False}
    assert gains_of(rows, "attitude") == {"kq": kq, "kw": kw, "accel_feedforward": 0.0}
    assert gains_of(rows, "leader_position") == {"kp": kp, "kv": kv, "accel_feedforward": 1.0, "rotating_frame": False}
    assert gains_of(rows, "leader_attitude") == {"kq": kq, "kw": kw, "accel_feedforward": 0.0}
    assert (kp, kv, kq, kw) == (0.5, 2.0, 1.0, 10.0)      # Table 1


def test_its_report_shows_square_yamls_schedule_and_agents(garbage):
    text = (garbage[1] / "report.md").read_text()
    rows = scenario_rows(garbage[1] / "report.md")
    assert rows["seed"] == "2022" and rows["duration [s]"] == "210.0"
    assert rows["rates [Hz]"] == "control 1000.0, integration 1000.0, log 100.0"
    assert rows["every agent: mass"] == "0.8 kg"
    assert re.search(r"^\| rotation \| 150\.0 \| 210\.0 \| heading 90° over 30\.0 s from 150\.0 s \| "
                     r"max_bearing_error 0\.01, max_attitude_error 0\.01 \|$", text, re.M)
    assert re.search(r"^\| 3 \| follower \| \[0, 0, 1\] \| — \|$", text, re.M)


def test_its_appendix_prints_the_garbage_as_text(garbage):
    assert GARBAGE.rstrip("\n") in (garbage[1] / "report.md").read_text()


def test_the_reports_gains_follow_summary_json_not_scenario_yaml(square, launcher, workdir):
    # GIVEN a folder whose summary.json says k_p = 0.625 (scenario.yaml says 0.5)
    d = copy_run(square, workdir, "edited")
    edit_summary(d, lambda s: s["resolved_scenario"]["gains"]["formation"].update(kp=0.625))
    assert "kp: 0.5," in (d / "scenario.yaml").read_text()
    # WHEN the report is made THEN it shows 0.625
    made = make_report(launcher, "edited", d, "-q")
    assert made.returncode == 0, made.tail()
    assert gains_of(scenario_rows(d / "report.md"), "formation")["kp"] == 0.625


def test_the_report_names_the_links_with_faults_of_their_own(square, launcher, workdir):
    # GIVEN a folder whose links lose 10 %, and 60 % in bursts of 8 from agent 1 to agent 3
    d = copy_run(square, workdir, "link_edges")
    edit_summary(d, lambda s: s["resolved_scenario"]["link"].update(
        drop=0.1, edges=[{"from": 1, "to": 3, "drop": 0.6, "burst_length": 8, "delay_periods": 2}]))
    # WHEN the report is made THEN its scenario table says both
    made = make_report(launcher, "link_edges", d, "-q")
    assert made.returncode == 0, made.tail()
    rows = scenario_rows(d / "report.md")
    assert rows["link: faults"] == "10.0 % of samples lost, independently"
    assert rows["link: from 1 to 3"] == "60.0 % of samples lost, in bursts of 8.0 on average; delayed 2 control periods"


def test_the_report_runs_with_pyyaml_unimportable(square, launcher, workdir):
    d = copy_run(square, workdir, "no_yaml")
    code = ("import os, runpy, sys; sys.modules['yaml'] = None; sys.argv = sys.argv[1:]; "
            "sys.path.insert(0, os.path.dirname(sys.argv[0])); runpy.run_path(sys.argv[0], run_name='__main__')")
    made = launcher.run("report_no_yaml", [PYTHON, "-B", "-c", code, REPORT, d, "-q"], timeout=300, separate_stderr=True)
    assert made.returncode == 0, made.tail()
    assert made.output().rstrip("\n").split("\n")[-1] == f"report: {d}/report.md"
    assert read_run(d).scenario["gains"]["attitude"]["kw"] == 10


# ------------------------------------------------------------ a lost and rejoined agent

@pytest.fixture(scope="module")
def gap(square, launcher, workdir):
    """Agent 3's rows and its edges' rows removed for 5 <= t < 8 s."""
    run, g = square[2], workdir / "gap"
    g.mkdir()
    for f in ("summary.json", "scenario.yaml"):
        shutil.copy(run / f, g / f)

    def keep(path, drop):
        lines = (run / path).read_text().split("\n")
        kept = [lines[0]] + [line for line in lines[1:-1] if not drop(line.split(","))]
        (g / path).write_text("\n".join(kept) + "\n")
    keep("agents.csv", lambda c: c[1] == "3" and 5 <= float(c[0]) < 8)
    keep("edges.csv", lambda c: "3" in (c[1], c[2]) and 5 <= float(c[0]) < 8)
    return make_report(launcher, "gap", g, "-q"), g


def test_the_gap_case_exits_0_with_every_figure(gap):
    made, g = gap
    assert made.returncode == 0, made.tail()
    assert figure_problems(g) == []


def test_the_gaps_section_names_agent_3_from_5_to_7_95_s_60_samples(gap):
    assert re.search(r"^\| 3 \| 5\.0 \| 7\.95 \| 60 \| 4\.95 \| 8\.0 \|", gaps_section(gap[1] / "report.md"), re.M)


def test_the_gaps_section_lists_no_other_agent(gap):
    assert len(re.findall(r"^\| [0-9]+ \|", gaps_section(gap[1] / "report.md"), re.M)) == 1


def test_the_gaps_section_names_agent_3s_edges(gap):
    assert "1–3, 2–3, 3–4" in gaps_section(gap[1] / "report.md")


def test_the_20_s_run_reports_no_gaps(square):
    assert re.search(r"^None", gaps_section(square[2] / "report.md"), re.M)


def test_the_plotted_series_of_agent_3_and_its_edges_are_nan_in_the_gap_finite_elsewhere(gap):
    run = report.Run(str(gap[1]))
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
    # The same through decimation (100 samples of 401, stride 5): a gap still breaks the line.
    t, (vx,) = report.decimate(a.times, [a.values["vx"]], limit=100)
    assert len(t) <= 100, len(t)
    inside = (t >= 5) & (t < 8)        # samples 0.25 s apart: each stands for the 5 samples from it
    assert inside.sum() == 12 and np.isnan(vx[inside, k]).all() and np.isfinite(vx[~inside, k]).all(), \
        "decimated agent 3"


# ------------------------------------------------------- 12 agents and 30 edges: summary bands

@pytest.fixture(scope="module")
def ico(launcher, sim, source_dir, workdir):
    run, out = workdir / "ico", workdir / "ico_report"
    simulated = launcher.run("sim_ico", [sim, source_dir / "scenarios" / "icosahedron.yaml", "--out", run,
                                         "--duration", 10, "--log-hz", 20, "-q"], timeout=120)
    # 10 s are too short for the final thresholds (exit 1): the folder is what matters here.
    assert simulated.returncode in (0, 1) and (run / "summary.json").is_file(), simulated.tail()
    return make_report(launcher, "ico", run, "--out", out, "-q"), run, out


def test_the_icosahedron_exits_0_and_out_holds_every_figure(ico):
    made, _, out = ico
    assert made.returncode == 0, made.tail()
    assert figure_problems(out) == []


def test_out_the_last_line_names_its_report_md(ico):
    made, _, out = ico
    assert made.output().rstrip("\n").split("\n")[-1] == f"report: {out}/report.md"


def caption_after(report_md, figure):
    """The link line of a figure and the two lines after it."""
    lines = report_md.read_text().split("\n")
    k = next(k for k, line in enumerate(lines) if f"figures/{figure}.png" in line)
    return "\n".join(lines[k:k + 3])


def test_its_edge_figures_are_summary_bands(ico):
    assert "summary bands" in caption_after(ico[2] / "report.md", "fig06a_bearing_error")


def test_its_agent_figures_are_summary_bands(ico):
    assert "summary bands" in caption_after(ico[2] / "report.md", "fig08_linear_velocity")


def test_the_squares_figures_are_not(square):
    assert "summary bands" not in (square[2] / "report.md").read_text()


def test_the_icosahedrons_table_equals_summary_json(ico):
    _, run, out = ico
    table_equals_summary(out / "report.md", read_summary(run))


# ------------------------------------------------- --animate: an animated GIF of the formation

@pytest.fixture(scope="module")
def animated(ico, launcher, workdir):
    return make_report(launcher, "ico_anim", ico[1], "--out", workdir / "ico_anim", "--animate", "-q"), \
        workdir / "ico_anim"


def test_animate_exits_0(animated):
    assert animated[0].returncode == 0, animated[0].tail()


def test_animation_gif_is_a_640x480_gif_of_120_frames(animated):
    from PIL import Image
    with Image.open(animated[1] / "figures" / "animation.gif") as im:
        assert (im.format, im.size, im.n_frames) == ("GIF", (640, 480), 120)


def test_the_report_shows_it(animated):
    assert "](figures/animation.gif)" in (animated[1] / "report.md").read_text()


def test_without_animate_there_is_none(ico):
    out = ico[2]
    assert not (out / "figures" / "animation.gif").exists()
    assert "animation.gif" not in (out / "report.md").read_text()


# ------------------------------------------- a quadrotor under tight limits: the actuators

@pytest.fixture(scope="module")
def tight(launcher, sim, source_dir, workdir):
    """square_quadrotor.yaml with a 4 degree tilt limit, 7.7 to 8 N of thrust and 5 N m of torque
    for 10 s at 20 Hz: the acquisition saturates the tilt and the torque in its first second."""
    d = workdir / "tight"
    d.mkdir()
    text = (source_dir / "scenarios" / "square_quadrotor.yaml").read_text()
    for a, b in (("thrust: {min: 0.0, max: 16.0}", "thrust: {min: 7.7, max: 8.0}"), ("tilt_max_deg: 35.0", "tilt_max_deg: 4.0"),
                 ("torque_max: 20.0", "torque_max: 5.0")):
        assert a in text
        text = text.replace(a, b)
    (d / "tight.yaml").write_text(text)
    run = d / "run"
    simulated = launcher.run("sim_tight", [sim, d / "tight.yaml", "--out", run, "--duration", 10, "--log-hz", 20, "-q"],
                             timeout=120)
    assert simulated.returncode in (0, 1), simulated.tail()
    return make_report(launcher, "tight", run), run


def actuator_rows(report_md):
    text = report_md.read_text()
    section = text[text.index("## Actuators"):text.index("## Figures")]
    rows = [[c.strip() for c in line.strip().strip("|").split("|")] for line in section.split("\n") if line.startswith("| ")]
    return section, {r[0]: r for r in rows[1:]}


def test_a_quadrotor_report_draws_the_actuators_figure(tight):
    report_run, run = tight
    assert report_run.returncode == 0, report_run.tail()
    png = run / "figures" / "actuators.png"
    assert png.is_file() and png_size(png) == SIZE
    assert "](figures/actuators.png)" in (run / "report.md").read_text()
    assert figure_problems(run) == []


def test_the_actuators_section_counts_what_actuators_csv_says(tight):
    _, run = tight
    section, rows = actuator_rows(run / "report.md")
    assert "tilt ≤ 4°, thrust 7.7 – 8 N" in section
    c = read_run(run).actuators
    assert sorted(rows) == [str(int(a)) for a in c.keys]
    for k, agent in enumerate(c.keys):
        sat = c.values["saturated"][:, k].astype(int)
        row = rows[str(int(agent))]
        assert row[1] == str(int(c.present[:, k].sum()))
        for cell, bit in zip(row[2:5], (1, 2, 4)):
            assert cell == f"{100.0 * np.count_nonzero(sat & bit) / len(sat):.2f} %"
        assert float(row[7]) == pytest.approx(np.degrees(np.nanmax(c.values["tilt"][:, k])), abs=0.005)
        assert float(row[7]) <= 4.0 + 0.05
    # The limits acted: some agent's acceleration was cut and some torque clipped, for a while.
    assert any(float(r[2].rstrip(" %")) > 0 for r in rows.values())
    assert any(float(r[4].rstrip(" %")) > 0 for r in rows.values())
    assert max(float(r[6]) for r in rows.values()) >= 0.05


def test_a_double_integrator_report_has_no_actuators(square):
    _, _, run = square
    text = (run / "report.md").read_text()
    assert "## Actuators" not in text and not (run / "figures" / "actuators.png").exists()


# ------------------------------------------------- two runs side by side (--compare): the circle

@pytest.fixture(scope="module")
def compared(launcher, sim, source_dir, workdir):
    """circle.yaml for 100 s with the rotating-frame terms and the attitude feed-forward, and
    without (laws (22) and (34) as the paper writes them), and the first's report drawn beside
    the second."""
    circle = source_dir / "scenarios" / "circle.yaml"
    plain = workdir / "circle_22.yaml"
    text = circle.read_text()
    assert "rotating_frame: true" in text and "accel_feedforward: 1}" in text
    plain.write_text(text.replace("rotating_frame: true", "rotating_frame: false").replace("accel_feedforward: 1}", "accel_feedforward: 0}"))
    runs = {}
    for name, scenario in (("rotating", circle), ("law22", plain)):
        runs[name] = workdir / f"circle_{name}"
        launcher.run(f"sim_{name}", [sim, scenario, "--out", runs[name], "--duration", 100, "--log-hz", 10, "-q"], timeout=120)
    made = make_report(launcher, "compared", runs["rotating"], "--compare", runs["law22"],
                       "--labels", "rotating-frame terms", "law (22)")
    return made, runs


def test_compare_draws_both_runs_side_by_side_and_tables_each_phase(compared):
    made, runs = compared
    assert made.returncode == 0, made.tail()
    assert figure_problems(runs["rotating"]) == []
    assert png_size(runs["rotating"] / "figures" / report.COMPARE_FIGURE) == report.FIG_PIXELS
    md = (runs["rotating"] / "report.md").read_text()
    assert f"(figures/{report.COMPARE_FIGURE})" in md
    assert "| schedule: path (SI units) | {shape: circle, radius: 10, speed: 0.5, turn: right, start_s: 0, ramp_s: 20} |" in md
    section = md[md.index("## Compared: rotating-frame terms and law (22)"):md.index("## Figures")]
    rows = {r.split("|")[1].strip(): [c.strip() for c in r.split("|")[2:4]] for r in section.splitlines() if r.startswith("| ")}
    ours, theirs = read_summary(runs["rotating"]), read_summary(runs["law22"])
    for k, phase in enumerate(ours["phases"]):
        for cell, summary in zip(rows[phase["name"]], (ours, theirs)):
            p = summary["phases"][k]
            assert cell == ("—" if p is None else f"{report.num(p['max_bearing_error_end'])} ({report.result_of(p)})")
    # The circle's lag under (22) (0.198) against its settled error with the terms (2.3e-4 at 80 s).
    assert theirs["phases"][0]["max_bearing_error_end"] > 0.15
    assert ours["phases"][0]["max_bearing_error_end"] < 1e-3
    largest = [float(c) for c in rows["largest logged after the first phase"]]
    assert largest[1] > 10 * largest[0]


def test_compare_refuses_a_missing_folder(square, launcher, workdir):
    made = make_report(launcher, "compare_missing", square[2], "--compare", workdir / "nowhere", "--out", workdir / "cmp_missing")
    assert made.returncode == 2
    assert re.search(r"nowhere: no such folder", made.errors())
