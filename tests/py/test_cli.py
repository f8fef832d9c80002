"""The executables' own behaviour (CTest cli.executables): --help, refusal with exit status 2 and a
message naming the file, the field and the reason, the generator writing a large formation that
converges, and a clean end on SIGINT and SIGTERM."""
import re
import signal

import pytest

from harness import read_run, wait_until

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


def test_a_missing_file_is_refused(launcher, sim):
    p = launcher.run("missing", [sim, "/nonexistent.yaml"], timeout=30)
    assert p.returncode != 0
    assert "/nonexistent.yaml" in p.output()


def test_check_accepts_square(launcher, sim, source_dir):
    p = launcher.run("check", [sim, source_dir / "scenarios" / "square.yaml", "--check"], timeout=30)
    assert p.returncode == 0, p.tail()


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
