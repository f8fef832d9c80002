"""The run-folder format has one Python reader (scripts/bsw_runfolder.py) and one C++ writer
(common/src/run_folder.cpp). CTest runfolder.format: what the writer writes is what the reader
reads (the files, both CSV headers, the format version), docs/run-folder.md documents the
same, and summary.json's resolved_scenario holds the scenario's numbers, so that the reader needs
neither scenario.yaml's content nor PyYAML."""
import json
import math
import re
import shutil
import subprocess

import pytest

from harness import PYTHON, SOURCE_DIR, read_run

import bsw_runfolder


@pytest.fixture(scope="module")
def written(launcher, build_dir, workdir):
    """A run folder as bsw_simulate writes it."""
    out = workdir / "run"
    p = launcher.run("sim", [build_dir / "sim" / "bsw_simulate", SOURCE_DIR / "scenarios" / "square.yaml",
                             "--duration", 2, "--log-hz", 50, "-q", "--out", out], timeout=60)
    assert p.returncode in (0, 1), p.tail()    # 2 s: phases not reached, the final check may fail
    return out


def test_the_writer_writes_the_files_the_reader_reads(written):
    assert sorted(f.name for f in written.iterdir()) == sorted(bsw_runfolder.FILES)


def test_the_writers_agents_header_is_the_readers_column_list(written):
    header = (written / "agents.csv").read_text().split("\n", 1)[0]
    assert header == ",".join(bsw_runfolder.AGENT_COLUMNS)


def test_the_writers_edges_header_is_the_readers_column_list(written):
    header = (written / "edges.csv").read_text().split("\n", 1)[0]
    assert header == ",".join(bsw_runfolder.EDGE_COLUMNS)


def test_the_writers_format_version_is_the_readers(written):
    assert json.loads((written / "summary.json").read_text())["format_version"] == bsw_runfolder.FORMAT_VERSION


def test_the_reader_accepts_the_written_folder(written):
    run = read_run(written)
    # 2 s at 50 Hz: 101 samples of the square's 4 agents and 6 edges.
    assert (len(run.agents.times), len(run.agents.keys), len(run.edges.keys)) == (101, 4, 6)
    assert run.agents.rows == 404 and run.edges.rows == 606


@pytest.fixture(scope="module")
def quadrotor(launcher, build_dir, workdir):
    """A run folder of square_quadrotor.yaml, with its actuators.csv."""
    out = workdir / "quadrotor"
    p = launcher.run("sim_quadrotor", [build_dir / "sim" / "bsw_simulate", SOURCE_DIR / "scenarios" / "square_quadrotor.yaml",
                                       "--duration", 2, "--log-hz", 50, "-q", "--out", out], timeout=60)
    assert p.returncode in (0, 1), p.tail()
    return out


def test_a_quadrotor_run_adds_actuators_csv_with_the_readers_header(quadrotor):
    assert sorted(f.name for f in quadrotor.iterdir()) == sorted(bsw_runfolder.FILES + ("actuators.csv",))
    header = (quadrotor / "actuators.csv").read_text().split("\n", 1)[0]
    assert header == ",".join(bsw_runfolder.ACTUATOR_COLUMNS)


def test_the_reader_reads_a_quadrotor_folder(quadrotor):
    run = read_run(quadrotor)
    # Every logged sample but the last (no command is computed after it): 100 of 101.
    assert (len(run.actuators.times), len(run.actuators.keys)) == (100, 4)
    assert run.scenario["dynamics"] == "quadrotor"
    q = run.scenario["quadrotor"]
    assert (q["thrust_min"], q["thrust_max"], q["torque_max"], q["motor_time_constant"]) == (0, 16, [20, 20, 20], 0.02)
    assert q["tilt_max_rad"] == pytest.approx(math.radians(35), rel=1e-15)
    # The first row is the command of t = 0: thrust near m g = 7.85 N for agents at rest.
    assert run.actuators.values["thrust"][0] == pytest.approx(0.8 * 9.80665, rel=0.1)


def test_the_reader_refuses_a_quadrotor_folder_without_its_limits(quadrotor, tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(quadrotor, bad)
    summary = json.loads((bad / "summary.json").read_text())
    summary["resolved_scenario"]["quadrotor"] = None
    (bad / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(bsw_runfolder.RunError, match="quadrotor: given exactly when dynamics is quadrotor"):
        bsw_runfolder.Run(str(bad))
    shutil.copytree(quadrotor, tmp_path / "bits")
    text = (tmp_path / "bits" / "actuators.csv").read_text().split("\n")
    text[1] = text[1].rpartition(",")[0] + ",9"
    (tmp_path / "bits" / "actuators.csv").write_text("\n".join(text))
    with pytest.raises(bsw_runfolder.RunError, match="line 2: saturated is not a set of the bits"):
        bsw_runfolder.Run(str(tmp_path / "bits"))


def test_the_docs_document_the_same_headers_and_version():
    text = (SOURCE_DIR / "docs" / "run-folder.md").read_text()
    section = text[text.index("## Files"):]
    section = section[:section.index("\n## ", 1)]
    assert f"`agents.csv`: header `{','.join(bsw_runfolder.AGENT_COLUMNS)}`" in section
    assert f"`edges.csv`: header `{','.join(bsw_runfolder.EDGE_COLUMNS)}`" in section
    assert f"`actuators.csv`: header `{','.join(bsw_runfolder.ACTUATOR_COLUMNS)}`" in section
    assert re.search(rf"`format_version` \({bsw_runfolder.FORMAT_VERSION};", section)
    assert "`resolved_scenario`" in section


# ------------------------------------------------ summary.json's resolved scenario is square.yaml's

SQUARE_TEXT = (SOURCE_DIR / "scenarios" / "square.yaml").read_text()


def square(pattern):
    """The groups of one line of square.yaml (a tiny parse of its flow mappings, not YAML)."""
    m = re.search(pattern, SQUARE_TEXT, re.M)
    assert m, f"square.yaml no longer has a line matching {pattern!r}: the test must read it another way"
    return [float(g) if re.fullmatch(r"-?[0-9.e+-]+", g) else g for g in m.groups()]


@pytest.fixture(scope="module")
def resolved(written):
    return read_run(written).summary["resolved_scenario"]


def test_the_resolved_gains_are_square_yamls(resolved):
    kp, kv = square(r"^  formation: \{kp: (\S+), kv: (\S+)\}")
    kq, kw = square(r"^  attitude: \{kq: (\S+), kw: (\S+)\}")
    g = resolved["gains"]
    print(g)
    # accel_feedforward and rotating_frame are not in the file: the defaults, laws (22) and (34) as
    # written (feed-forward 1 and 0, no rotating frame); the leaders' gains are not either: the
    # followers' k_p, k_v with feed-forward 1, and the attitude gains.
    paper22 = {"accel_feedforward": 1.0, "rotating_frame": False}
    assert g["formation"] == {"kp": kp, "kv": kv, **paper22} == {"kp": 0.5, "kv": 2.0, **paper22}
    assert g["attitude"] == {"kq": kq, "kw": kw, "accel_feedforward": 0.0} == {"kq": 1.0, "kw": 10.0, "accel_feedforward": 0}
    assert g["leader_position"] == {"kp": kp, "kv": kv, **paper22}
    assert g["leader_attitude"] == {"kq": kq, "kw": kw, "accel_feedforward": 0.0}


def test_the_resolved_rates_seed_and_duration_are_the_files_not_the_runs(resolved, written):
    control, integration, log = square(r"^rates: \{control_hz: (\S+), integration_hz: (\S+), log_hz: (\S+)\}")
    assert resolved["rates"] == {"control_hz": control, "integration_hz": integration, "log_hz": log}
    (seed,), (duration,) = square(r"^seed: (\S+)"), square(r"^duration: (\S+)")
    assert (resolved["seed"], resolved["duration"]) == (seed, duration) == (2022, 210)
    run = read_run(written).summary
    assert (run["duration"], run["rates"]["log_hz"]) == (2, 50)     # --duration 2 --log-hz 50
    assert resolved["link"] == {"max_age_periods": 5, "drop": 0, "burst_length": 0, "delay_periods": 0, "edges": []}
    assert resolved["dynamics"] == "double_integrator"
    assert resolved["quadrotor"] is None
    assert resolved["sensor"] == {"bearing_sigma_rad": 0, "field_of_view_rad": pytest.approx(2 * math.pi, rel=1e-15),
                                  "range_sigma": 0, "velocity_sigma": 0, "attitude_sigma_rad": 0, "period_steps": 1,
                                  "latency_periods": 0, "dropout": 0, "gyro_sigma_rad_s": 0, "gyro_bias_sigma_rad_s": 0}


def test_the_resolved_schedule_is_square_yamls(resolved):
    sch = resolved["schedule"]
    assert sch["base_velocity"] == square(r"^  base_velocity: \[(\S+), (\S+), (\S+)\]")
    assert (sch["origin"], sch["initial_scale"], sch["initial_heading_rad"]) == ([0, 0, 0], 1, 0)
    phases = re.findall(r"^    - \{name: (\w+), t_start: ([0-9.]+)", SQUARE_TEXT, re.M)
    assert [(p["name"], p["t_start"]) for p in sch["phases"]] == [(n, float(t)) for n, t in phases]
    assert [p["t_end"] for p in sch["phases"]] == [float(t) for _, t in phases[1:]] + [210.0]
    # Thresholds: the file's defaults, the rotation's own bearing threshold, the final ones.
    bearing, = square(r"^  max_bearing_error: (\S+)")
    attitude, = square(r"^  max_attitude_error: (\S+)")
    rotation, = square(r"duration: 30\.0\},\n\s+max_bearing_error: (\S+)\}")
    assert [(p["max_bearing_error"], p["max_attitude_error"]) for p in sch["phases"]] == \
        [(bearing, attitude)] * 4 + [(rotation, attitude)] == [(1e-3, 1e-2)] * 4 + [(1e-2, 1e-2)]
    assert resolved["thresholds"]["final"] == dict(zip(("max_bearing_error", "max_attitude_error"),
                                                       square(r"^  final: \{max_bearing_error: (\S+), max_attitude_error: (\S+)\}")))
    manoeuvres = [(p["name"], p["manoeuvres"]) for p in sch["phases"]]
    assert manoeuvres == [
        ("acquisition", []),
        ("scale_down", [{"kind": "scale", "t_start": 40, "duration": 5, "to": 0.5}]),
        ("scale_up", [{"kind": "scale", "t_start": 80, "duration": 5, "to": 1}]),
        ("descent", [{"kind": "altitude", "t_start": 100, "duration": 10, "delta_z": 2}]),
        ("rotation", [{"kind": "heading", "t_start": 150, "duration": 30, "delta_rad": math.radians(90.0)}])]


def test_the_resolved_agents_are_square_yamls(resolved):
    agents = re.findall(r"^  - \{id: (\d+), role: (\w+)", SQUARE_TEXT, re.M)
    assert [(a["id"], a["role"]) for a in resolved["agents"]] == [(int(i), r) for i, r in agents]
    mass, = square(r"^  mass: (\S+)")
    rows = re.search(r"^  inertia: \[\[([^\]]*)\],[^\n]*\n\s*\[([^\]]*)\],[^\n]*\n\s*\[([^\]]*)\]\]", SQUARE_TEXT, re.M)
    assert rows, "square.yaml's defaults.inertia is no longer three rows on three lines"
    inertia = [[float(v) for v in row.split(",")] for row in rows.groups()]
    assert inertia == [[1.0, 0.1, 0.1], [0.1, 0.1, 0.1], [0.1, 0.1, 0.9]]
    for a in resolved["agents"]:
        assert (a["mass"], a["inertia"]) == (mass, inertia)
        assert a["initial"]["random_position"] is True and a["initial"]["position_spread"] == 2
    # The leaders' targets as given; the followers' solved: the 1 m square (z down).
    assert [a["target_given"] for a in resolved["agents"]] == [[0, 0, 0], [1, 0, 0], None, None]
    for a, want in zip(resolved["agents"], ([0, 0, 0], [1, 0, 0], [0, 0, 1], [1, 0, 1])):
        assert all(abs(got - w) < 1e-12 for got, w in zip(a["target"], want)), a["target"]


GARBAGE = "{{{ not: a scenario [\n\tgains: {formation: {kp: 99}}\n"


def test_the_reader_reads_a_folder_whose_scenario_yaml_is_garbage(written, workdir):
    d = workdir / "garbage"
    shutil.copytree(written, d)
    (d / "scenario.yaml").write_text(GARBAGE)
    run = read_run(d)
    assert run.scenario_text == GARBAGE
    assert run.scenario["gains"]["formation"]["kp"] == 0.5


def test_the_reader_works_without_pyyaml(written):
    # yaml made unimportable: importing it raises ImportError in that interpreter.
    code = ("import sys; sys.modules['yaml'] = None; sys.path.insert(0, sys.argv[1]); import bsw_runfolder; "
            "run = bsw_runfolder.Run(sys.argv[2]); print(run.scenario['gains']['attitude']['kw'], len(run.agents.times))")
    p = subprocess.run([PYTHON, "-B", "-c", code, SOURCE_DIR / "scripts", written], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["10", "101"]
