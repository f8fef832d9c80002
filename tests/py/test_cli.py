"""The executables' own behaviour (CTest cli.executables): --help, refusal with exit status 2 and a
message naming the file, the field and the reason, the generator writing a large formation that
converges with the leader count and lag that loading its file finds, and a clean end on SIGINT and
SIGTERM."""
import argparse
import json
import re
import signal

import numpy as np
import pytest

from harness import SOURCE_DIR, bswlaunch, read_run, read_summary, wait_until

import bsw_runfolder


@pytest.fixture(scope="module")
def sim(build_dir):
    return build_dir / "sim" / "bsw_simulate"


@pytest.fixture(scope="module")
def gen(build_dir):
    return build_dir / "sim" / "bsw_generate"


def test_simulate_help_exits_0(launcher, sim):
    p = launcher.run("sim_help", [sim, "--help"], timeout=30)
    assert p.returncode == 0
    assert "--out" in p.output()


def test_generate_help_exits_0(launcher, gen):
    p = launcher.run("gen_help", [gen, "--help"], timeout=30)
    assert p.returncode == 0
    assert "--leaders" in p.output()


def test_a_bad_scenario_exits_2_naming_file_field_and_reason(launcher, sim, source_dir, workdir):
    text, n = re.subn(r"^  complete: 1\.0", "  matrix: [[0, 1, 1, 1], [2, 0, 1, 1], [1, 1, 0, 1], [1, 1, 1, 0]]",
                      (source_dir / "scenarios" / "square.yaml").read_text(), flags=re.M)
    assert n == 1, "square.yaml no longer has 'complete: 1.0': the test must break it another way"
    (workdir / "bad.yaml").write_text(text)
    p = launcher.run("bad", [sim, workdir / "bad.yaml"], timeout=30)
    assert p.returncode == 2
    assert "bad.yaml: adjacency.matrix[0][1]: asymmetric" in p.output()


# Links with faults of their own (scenarios/README, link.edges) beside the scenario's default.
LINK_EDGES = ("link:\n  drop: 0.3\n  burst_length: 4\n  edges:\n"
              "    - {between: [1, 3], drop: 0.6, burst_length: 8}\n    - {from: 2, to: 4, delay_periods: 3}\n")


def test_link_options_set_every_link_the_ones_with_faults_of_their_own_too(launcher, sim, source_dir, workdir):
    (workdir / "edges.yaml").write_text((source_dir / "scenarios" / "square.yaml").read_text() + LINK_EDGES)
    p = launcher.run("edges", [sim, workdir / "edges.yaml", "--duration", 1, "--out", workdir / "edges", "-q",
                               "--link-drop", 0.2, "--link-delay", 2], timeout=30)
    assert p.returncode == 1, p.output()   # 1 s: the phases are not reached, the final error fails
    link = read_run(workdir / "edges").summary["resolved_scenario"]["link"]
    assert (link["drop"], link["burst_length"], link["delay_periods"]) == (0.2, 4, 2)
    assert link["edges"] == [{"from": 1, "to": 3, "drop": 0.2, "burst_length": 8, "delay_periods": 2},
                             {"from": 3, "to": 1, "drop": 0.2, "burst_length": 8, "delay_periods": 2},
                             {"from": 2, "to": 4, "drop": 0.2, "burst_length": 4, "delay_periods": 2}]
    refused = launcher.run("edges_refused", [sim, workdir / "edges.yaml", "--link-burst", 0.5], timeout=30)
    assert refused.returncode == 2
    assert "error: command line: link.burst_length: must be 0 (independent losses)" in refused.output()


def test_a_missing_file_is_refused_with_exit_2(launcher, sim):
    p = launcher.run("missing", [sim, "/nonexistent.yaml"], timeout=30)
    assert p.returncode == 2
    assert "/nonexistent.yaml" in p.output()


# Every shipped executable, with the arguments it needs besides the bad one.
SHIPPED = {"sim/bsw_simulate": ["SQUARE"], "sim/bsw_generate": ["--n", "8"], "agent/bsw_agent": ["--id", "1", "--scenario", "SQUARE"],
           "leader/bsw_leader": ["--scenario", "SQUARE"], "leader/bsw_command": ["hold"],
           "monitor/bsw_monitor": ["--scenario", "SQUARE"], "idl/bsw_permissions": ["--scenario", "SQUARE", "--out", "/tmp/unused"]}


@pytest.mark.parametrize("exe", sorted(SHIPPED))
def test_an_unknown_option_is_refused_with_exit_2_and_named(launcher, build_dir, source_dir, exe):
    # README, "Exit statuses": 2 for every refused option (CLI11's own codes are 105, 106, ...).
    args = [str(source_dir / "scenarios" / "square.yaml") if a == "SQUARE" else a for a in SHIPPED[exe]]
    p = launcher.run(f"badopt_{exe.split('/')[1]}", [build_dir / exe, *args, "--no-such-option"], timeout=30)
    assert p.returncode == 2, p.output()
    assert "--no-such-option" in p.output()


DDS_EXECUTABLES = {"agent/bsw_agent": ["--id", "1", "--scenario", "SQUARE"], "leader/bsw_leader": ["--scenario", "SQUARE"],
                   "monitor/bsw_monitor": ["--scenario", "SQUARE"], "leader/bsw_command": ["hold"]}


@pytest.mark.parametrize("exe", sorted(DDS_EXECUTABLES))
def test_every_dds_executable_takes_the_credentials_directory(launcher, build_dir, workdir, exe):
    p = launcher.run(f"help_{exe.split('/')[1]}", [build_dir / exe, "--help"], timeout=30)
    assert p.returncode == 0 and "--secure" in p.output(), p.output()
    args = [str(SOURCE_DIR / "scenarios" / "square.yaml") if a == "SQUARE" else a for a in DDS_EXECUTABLES[exe]]
    p = launcher.run(f"nosecure_{exe.split('/')[1]}", [build_dir / exe, *args, "--secure", workdir / "no_such_dir"], timeout=30)
    assert p.returncode == 2 and "no_such_dir" in p.output(), p.output()


@pytest.mark.parametrize("script", ["make_credentials.sh", "run_lan.sh", "bench_security.sh", "bench_lan.sh"])
def test_the_scripts_say_how_to_use_them(launcher, script):
    p = launcher.run(f"help_{script}", [SOURCE_DIR / "scripts" / script, "--help"], timeout=30)
    assert p.returncode == 0 and "scripts/" + script in p.output(), p.output()


def test_simulate_sh_help_lists_no_build_and_the_simulators_options(launcher):
    p = launcher.run("help_simulate_sh", [SOURCE_DIR / "scripts" / "simulate.sh", "--help"], timeout=30)
    assert p.returncode == 0, p.output()
    assert "scripts/simulate.sh SCENARIO" in p.output() and "--no-build" in p.output() and "--no-report" in p.output()
    assert "--duration" in p.output(), p.output()   # bsw_simulate's own --help follows


def test_simulate_sh_no_build_runs_the_simulator_as_it_is(launcher, build_dir, source_dir, workdir):
    # A build folder with nothing but the simulator in it: building there would configure a new
    # build (CMakeCache.txt, configure.log); --no-build runs the simulator and leaves it as it was.
    fake = workdir / "prebuilt"
    (fake / "sim").mkdir(parents=True)
    (fake / "sim" / "bsw_simulate").symlink_to(build_dir / "sim" / "bsw_simulate")
    p = launcher.run("simulate_sh_no_build", ["env", f"BUILD_DIR={fake}", SOURCE_DIR / "scripts" / "simulate.sh",
                                              source_dir / "scenarios" / "square.yaml", "--no-build", "--no-report",
                                              "--out", workdir / "nobuild", "--duration", 1, "-q"], timeout=60)
    assert p.returncode == 1, p.output()   # 1 s: no phase reached, the final error fails
    assert read_summary(workdir / "nobuild")["outcome"] == "completed"
    assert sorted(x.name for x in fake.iterdir()) == ["sim"], "simulate.sh --no-build built"
    missing = launcher.run("simulate_sh_no_build_missing", ["env", f"BUILD_DIR={workdir / 'empty'}",
                                                            SOURCE_DIR / "scripts" / "simulate.sh",
                                                            source_dir / "scenarios" / "square.yaml", "--no-build"],
                           timeout=30)
    assert missing.returncode == 2 and "--no-build" in missing.output() and "no such executable" in missing.output()


@pytest.mark.parametrize("exe", sorted(DDS_EXECUTABLES))
@pytest.mark.parametrize("qos", ["malformed", "without_a_profile"])
def test_a_qos_file_that_does_not_load_or_lacks_a_profile_is_refused_with_exit_2(launcher, build_dir, source_dir, workdir,
                                                                               exe, qos):
    path = workdir / f"{qos}_{exe.split('/')[1]}.xml"
    good = (source_dir / "idl" / "bearingswarm_qos.xml").read_text()
    if qos == "malformed":
        path.write_text(good[: len(good) // 2])  # cut in the middle of an element
        expect = f"{path}: cannot load the QoS profiles"
    else:
        # Every endpoint profile renamed: the first endpoint the executable makes has none.
        path.write_text(re.sub(r'profile_name="bsw\.(?!participant)', 'profile_name="other.', good))
        expect = "(is it in the QoS file?)"
    args = [str(source_dir / "scenarios" / "square.yaml") if a == "SQUARE" else a for a in DDS_EXECUTABLES[exe]]
    p = launcher.run(f"qos_{qos}_{exe.split('/')[1]}", [build_dir / exe, *args, "--domain", 231, "--qos-file", path],
                     timeout=60)
    assert p.returncode == 2, p.output()
    assert expect in p.output()


@pytest.mark.parametrize("exe", ["agent/bsw_agent", "leader/bsw_leader", "monitor/bsw_monitor"])
def test_a_scenario_that_does_not_exist_is_refused_with_exit_2(launcher, build_dir, exe):
    extra = ["--id", "1"] if exe == "agent/bsw_agent" else []
    p = launcher.run(f"noscenario_{exe.split('/')[1]}", [build_dir / exe, *extra, "--scenario", "/nonexistent.yaml"],
                     timeout=30)
    assert p.returncode == 2, p.output()
    assert "/nonexistent.yaml" in p.output()


def test_check_accepts_square(launcher, sim, source_dir):
    p = launcher.run("check", [sim, source_dir / "scenarios" / "square.yaml", "--check"], timeout=30)
    assert p.returncode == 0, p.tail()


# bsw_generate picks the leader count with the analysis' functions (bsw/analysis.hpp) and writes the
# lag and mu_min it found into the file's header; bsw_simulate --check prints the analysis that
# loading the file computes. Both at round-trip precision: they must be the same numbers.
HEADER = re.compile(r"^# A jittered (\d+)-agent lattice, .*, (\d+) leaders spread through the volume\.\n"
                    r"# Feed-forward lag of law \(22\) at (\S+) Hz: (\S+) s \(limit k_v/k_p = (\S+) s\);\n"
                    r"# slowest mode of attitude synchronization mu_min = (\S+) \(overdamped from (\S+)\)\.$", re.M)


def generated_header(path):
    m = HEADER.search(path.read_text())
    assert m, f"{path}: no header with the lag and mu_min"
    n, leaders, hz, lag, limit, mu, mu_wanted = m.groups()
    return dict(n=int(n), leaders=int(leaders), control_hz=float(hz), lag_s=float(lag), limit_s=float(limit),
                mu_min=float(mu), mu_wanted=float(mu_wanted))


def analysis_of(launcher, sim, path, name):
    """bsw_simulate --check's lines 'feedforward: nu_min X, lag_s X, limit_s X' and
    'attitude_sync: ...' as {check: {key: number}}."""
    p = launcher.run(name, [sim, path, "--check"], timeout=60, separate_stderr=True)
    assert p.returncode == 0, p.tail()
    found = {}
    for check in ("feedforward", "attitude_sync"):
        m = re.search(rf"^{check}: (.*)$", p.output(), re.M)
        assert m, f"--check printed no {check} line:\n{p.output()}"
        found[check] = {k: float(v) for k, v in (item.split(" ") for item in m.group(1).split(", "))}
    return found


@pytest.fixture(scope="module")
def generated_216(launcher, gen, sim, workdir):
    """A 216-agent lattice with the automatic leader count (2 and 4 leaders fall short of the
    attitude criterion, 8 meet both), and the same lattice with half that many leaders."""
    auto = workdir / "lattice_216.yaml"
    p = launcher.run("gen_216", [gen, "--n", 216, "--out", auto], timeout=60)
    assert p.returncode == 0, p.tail()
    header = generated_header(auto)
    half = workdir / "lattice_216_half.yaml"
    p = launcher.run("gen_216_half", [gen, "--n", 216, "--leaders", header["leaders"] // 2, "--out", half], timeout=60)
    assert p.returncode == 0, p.tail()
    return dict(file=auto, header=header, analysis=analysis_of(launcher, sim, auto, "check_216"),
                half_header=generated_header(half), half_analysis=analysis_of(launcher, sim, half, "check_216_half"))


def test_the_generators_lag_is_the_analysis_of_the_file_it_wrote(generated_216):
    h, a = generated_216["header"], generated_216["analysis"]["feedforward"]
    print(f"header lag {h['lag_s']!r} limit {h['limit_s']!r}; analysis {a}")
    assert h["control_hz"] == 1000.0
    assert (h["lag_s"], h["limit_s"]) == (a["lag_s"], a["limit_s"])
    assert a["lag_s"] == pytest.approx(1.0 / (h["control_hz"] * a["nu_min"]), rel=1e-12)   # accel_feedforward 1
    assert a["limit_s"] == 2.0 / 0.5                                                       # Table 1's k_v / k_p


def test_the_generators_mu_min_is_the_analysis_of_the_file_it_wrote(generated_216):
    assert generated_216["header"]["mu_min"] == generated_216["analysis"]["attitude_sync"]["mu_min"]


def test_the_leader_count_in_the_header_is_the_files(generated_216):
    text = generated_216["file"].read_text()
    assert generated_216["header"]["leaders"] == len(re.findall(r"role: leader", text)) == 8
    assert generated_216["header"]["n"] == len(re.findall(r"^  - \{id: ", text, re.M)) == 216


def test_the_chosen_count_meets_the_criterion_and_half_of_it_does_not(generated_216):
    # Default --margin 0.25: lag <= 0.25 k_v/k_p, and every attitude mode overdamped.
    def meets(header, analysis):
        ff, sync = analysis["feedforward"], analysis["attitude_sync"]
        return ff["lag_s"] <= 0.25 * ff["limit_s"] and sync["mu_min"] >= header["mu_wanted"]
    assert meets(generated_216["header"], generated_216["analysis"])
    assert not meets(generated_216["half_header"], generated_216["half_analysis"])
    assert generated_216["half_header"]["leaders"] == 4


@pytest.fixture(scope="module")
def quadrotor_64(launcher, gen, workdir):
    """A 64-agent lattice of quadrotors with the automatic leader count."""
    path = workdir / "quadrotor_64.yaml"
    p = launcher.run("gen_q64", [gen, "--n", 64, "--dynamics", "quadrotor", "--out", path], timeout=60)
    assert p.returncode == 0, p.tail()
    return path


def test_a_quadrotor_lattice_gets_the_airframes_lag_in_its_feedforward_and_more_leaders(launcher, gen, sim, workdir,
                                                                                        quadrotor_64):
    header = generated_header(quadrotor_64)
    a = analysis_of(launcher, sim, quadrotor_64, "check_q64")["feedforward"]
    assert (header["lag_s"], header["limit_s"]) == (a["lag_s"], a["limit_s"])
    # The accelerations are one period plus the airframe's 1/k_att = 1/8 s old (no motor lag by default).
    assert a["lag_s"] == pytest.approx((1e-3 + 1 / 8.0) / a["nu_min"], rel=1e-12)
    assert a["lag_s"] <= 0.25 * a["limit_s"]
    di = workdir / "di_64.yaml"
    assert launcher.run("gen_di64", [gen, "--n", 64, "--out", di], timeout=60).returncode == 0
    assert header["leaders"] == 16 and generated_header(di)["leaders"] == 2


def test_a_quadrotor_lattice_with_the_double_integrators_leaders_is_refused(launcher, gen, workdir):
    # Measured by hand before the analysis knew the airframe's lag (BENCHMARKS.md): this lattice
    # flew and diverged, an oscillation of about 10 s growing until the bearing errors reached 2.
    path = workdir / "quadrotor_64_two.yaml"
    p = launcher.run("gen_q64_two", [gen, "--n", 64, "--dynamics", "quadrotor", "--leaders", 2, "--out", path],
                     timeout=60)
    assert p.returncode == 1
    assert re.search(r"rates\.control_hz: the acceleration feed-forward of law \(22\) lags 10\.\d+ s on this graph, "
                     r"beyond k_v/k_p = 4\.0+ s: the formation would diverge", p.output()), p.output()


@pytest.fixture(scope="module")
def lattice(launcher, gen, sim, workdir):
    """A generated 40-agent lattice and its in-process run."""
    generated = launcher.run("gen", [gen, "--n", 40, "--out", workdir / "lattice.yaml"], timeout=60)
    run = launcher.run("lattice", [sim, workdir / "lattice.yaml", "-q", "--out", workdir / "run"], timeout=600)
    print(run.output())
    return generated, run, workdir / "run"


def test_generate_writes_a_40_agent_lattice(lattice, workdir):
    generated, _, _ = lattice
    assert generated.returncode == 0, generated.tail()
    assert "name: lattice_40" in (workdir / "lattice.yaml").read_text()


def test_the_generated_lattice_converges_every_phase_passes(lattice):
    _, run, _ = lattice
    assert run.returncode == 0, run.tail()
    assert re.search(r"^PASS", run.output(), re.M)


def test_its_run_folder_has_151_samples_of_40_agents(lattice):
    _, _, folder = lattice
    assert (folder / "agents.csv").read_bytes().count(b"\n") == 151 * 40 + 1
    agents = read_run(folder).agents
    assert (len(agents.times), len(agents.keys), agents.rows) == (151, 40, 151 * 40)


def largest_bearing_error_from(folder, t0):
    edges = read_run(folder).edges
    return float(np.nanmax(edges.values["bearing_error"][edges.times >= t0]))


def test_a_generated_27_agent_lattice_flies_a_circle_with_the_rotating_frame_terms(launcher, gen, sim, source_dir, workdir):
    # scenarios/lattice27_circle.yaml, which is bsw_generate's output for the command in its first
    # line (written to standard output, the log to standard error): at rest until 80 s, then a
    # circle of 19 m at 0.5 m/s (0.026 rad/s), with the rotating-frame terms and the attitude
    # feed-forward; without the feed-forward the turn's onset lags, and without both (laws (22) and
    # (34)) the formation lags for good.
    path = source_dir / "scenarios" / "lattice27_circle.yaml"
    text = path.read_text()
    command = text.splitlines()[0].removeprefix("# Generated by: bsw_generate ").split()
    assert command == ["--n", "27", "--control-hz", "100", "--log-hz", "10", "--duration", "200", "--path", "circle",
                       "--name", "lattice27_circle"]
    made = launcher.run("gen_l27c", [gen, *command], timeout=60, separate_stderr=True)
    assert made.returncode == 0, made.tail()
    assert made.output() == text                                  # the shipped file is the generator's
    assert "2 leaders: unique true" in made.errors()
    assert "path: {shape: circle, radius: 19, speed: 0.5, turn: right, start_s: 80, ramp_s: 10}" in text
    assert "rotating_frame: true" in text and "base_velocity" not in text
    assert text.count(", accel_feedforward: 1}") == 1
    lagging = workdir / "l27_circle_lag.yaml"
    lagging.write_text(text.replace(", accel_feedforward: 1}", "}"))
    plain = workdir / "l27_circle_22.yaml"
    plain.write_text(lagging.read_text().replace("rotating_frame: true", "rotating_frame: false"))
    runs = {}
    for name, scenario in (("rotating", path), ("lagging", lagging), ("law22", plain)):
        runs[name] = workdir / f"l27c_{name}"
        runs[name + "_rc"] = launcher.run(f"l27c_{name}", [sim, scenario, "-q", "--out", runs[name]], timeout=300).returncode
    assert (runs["rotating_rc"], runs["lagging_rc"], runs["law22_rc"]) == (0, 0, 1)
    circling = read_summary(runs["rotating"])["phases"][3]
    assert circling["name"] == "circling" and circling["pass"] is True
    # Measured, with both: 4.8e-3 at worst from the turn's onset at 80 s on, 1.1e-4 from 110 s.
    # Without the feed-forward the followers' headings lag at the onset: the largest error, at
    # 90 s, is 9.8e-2, decaying with the slowest mode of attitude synchronization (about 17 s) to
    # 1.4e-4 at 200 s. Without both, 0.13 all along.
    assert circling["max_bearing_error_end"] < 5e-4
    assert largest_bearing_error_from(runs["rotating"], 80.0) < 1e-2
    assert largest_bearing_error_from(runs["rotating"], 110.0) < 5e-4
    assert largest_bearing_error_from(runs["lagging"], 80.0) > 5e-2
    assert read_summary(runs["law22"])["phases"][3]["max_bearing_error_end"] > 0.1
    assert largest_bearing_error_from(runs["lagging"], 160.0) < 2e-3 < 0.1 < largest_bearing_error_from(runs["law22"], 160.0)


# Ctrl-C and SIGTERM end a run cleanly: exit 130, complete CSV lines, a summary that says so.
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["INT", "TERM"])
def test_a_signal_stops_a_run_with_exit_130_and_a_complete_run_folder(launcher, sim, source_dir, workdir, sig):
    out = workdir / f"int_{sig.name}"
    p = launcher.start(f"int_{sig.name}", [sim, source_dir / "scenarios" / "icosahedron.yaml", "-q", "--out", out])
    # Mid-run: the writer has written rows beyond the header (it writes in chunks of 1 MiB).
    header = len(",".join(bsw_runfolder.AGENT_COLUMNS)) + 1
    wait_until(lambda: (out / "agents.csv").exists() and (out / "agents.csv").stat().st_size > header,
               timeout=120, what="rows in agents.csv", interval=0.01, process=p)
    p.signal(sig)
    assert p.wait(timeout=60) == 130, p.tail()
    assert read_run(out).summary["run"]["interrupted"] is True
    data = (out / "agents.csv").read_bytes()
    assert data.endswith(b"\n"), "agents.csv ends with a truncated line"
    last = data[:-1].rsplit(b"\n", 1)[1]
    assert last.count(b",") + 1 == len(bsw_runfolder.AGENT_COLUMNS) == 17


# ---------------------------------------------------------------- the launcher's shared facts

NODE_EXECUTABLES = ["agent/bsw_agent", "leader/bsw_leader", "monitor/bsw_monitor"]


@pytest.mark.parametrize("exe", NODE_EXECUTABLES)
def test_the_launchers_facts_are_every_executables_describe(launcher, build_dir, exe):
    # No scenario needed: --describe answers before any other option is checked.
    p = launcher.run(f"describe_{exe.split('/')[1]}", [build_dir / exe, "--describe"], timeout=30)
    assert p.returncode == 0, p.output()
    assert json.loads(p.output()) == bswlaunch.read_facts(build_dir).data


def test_the_facts_are_the_documented_statuses_and_the_launchers_own(build_dir):
    f = bswlaunch.read_facts(build_dir)
    # README, "Exit statuses": the run's outcomes, and bad input and a failed run.
    assert f.exit == {"passed": 0, "failed": 1, "lost": 4, "landed": 5, "interrupted": 130, "refused": 2,
                      "runtime_error": 3}
    # The statuses the launcher gives before it can read the facts (a refused option, a signal
    # before any process started) are the same.
    assert bswlaunch.cli.REFUSED == f.exit["refused"] and f.outcome_name(130) == "interrupted"
    assert f.run_policy["liveness_timeout_s"] > f.run_policy["status_period_s"] > 0
    # The rule as a function of the facts: the launcher restates none of its numbers.
    d = 7
    base = f.dds["port_base"] + f.dds["domain_id_gain"] * d
    assert (f.discovery_port(d), f.user_multicast_port(d)) == (base + f.dds["offset_d0"], base + f.dds["offset_d2"])
    assert f.participant_ports(d, 3) == {"discovery_unicast": base + f.dds["offset_d1"] + 3 * f.dds["participant_id_gain"],
                                         "user_unicast": base + f.dds["offset_d3"] + 3 * f.dds["participant_id_gain"]}
    assert f.silent_pair_mend_s() == 20


@pytest.mark.parametrize("script", ["run_square.sh", "run_lan.sh"])
def test_the_runners_help_gives_every_options_default(launcher, script):
    p = launcher.run(f"help_{script}", [SOURCE_DIR / "scripts" / script, "--help"], timeout=30)
    assert p.returncode == 0, p.output()
    parser = bswlaunch.cli.parser("square" if script == "run_square.sh" else "lan")
    for action in parser._actions:
        if action.option_strings and action.nargs != 0 and action.help != argparse.SUPPRESS:
            assert "default" in action.help, action.option_strings
            assert action.option_strings[0] in p.output()
    text = re.sub(r"\s+", " ", p.output())
    assert "--domain ID DDS domain (default: 10 +" in text and "(default: sim)" in text


@pytest.mark.parametrize("script", ["run_square.sh", "run_lan.sh"])
def test_the_runners_refuse_an_unknown_option_with_exit_2(launcher, script):
    p = launcher.run(f"bad_{script}", [SOURCE_DIR / "scripts" / script, "--no-such-option"], timeout=30)
    assert p.returncode == 2 and "--no-such-option" in p.output(), p.output()


def test_the_launchers_api_refuses_what_the_runner_would(build_dir):
    with pytest.raises(ValueError, match="--clock"):
        bswlaunch.command("square", "--clock", "wall")
    assert bswlaunch.command("square", "--clock", "real")[-3:] == ["square", "--clock", "real"]


@pytest.mark.parametrize("exe", NODE_EXECUTABLES)
def test_the_dds_executables_help_gives_the_domain_and_clock_defaults(launcher, build_dir, exe):
    out = launcher.run(f"defaults_{exe.split('/')[1]}", [build_dir / exe, "--help"], timeout=30).output()
    # CLI11 shows a default as OPTION TYPE=DEFAULT.
    assert re.search(r"--domain INT:INT in \[0 - 232\]=0\s", out), out
    assert re.search(r"--clock TEXT:\{sim,real\}=real\s", out), out


def test_bsw_command_help_gives_its_defaults(launcher, build_dir):
    out = launcher.run("defaults_bsw_command", [build_dir / "leader" / "bsw_command", "--help"], timeout=30).output()
    for option, default in (("--domain", "0"), ("--wait", "5"), ("--readers", "1")):
        assert re.search(rf"{option} [^=\n]+={default}\s", out), (option, out)
