"""The in-process simulator is deterministic across processes (CTest sim.determinism_across_processes):
two bsw_simulate processes, run at the same time, write the same run folder byte for byte (the
wall time aside). Two processes, not two simulators in one: uninitialised memory, addresses used
as keys, or the writer thread's timing would make them differ."""
import re

from harness import SOURCE_DIR, first_difference, read_run

WALL = re.compile(r'"wall_time_s": [^,}]+')


def test_two_processes_write_identical_run_folders(launcher, build_dir, workdir):
    scenario = SOURCE_DIR / "scenarios" / "square_attitude.yaml"    # random initial attitudes
    sim = build_dir / "sim" / "bsw_simulate"
    a = launcher.start("a", [sim, scenario, "-q", "--out", workdir / "a"], separate_stderr=True)
    b = launcher.start("b", [sim, scenario, "-q", "--out", workdir / "b"], separate_stderr=True)
    assert a.wait(timeout=300) == b.wait(timeout=300) == 0, a.tail() + b.tail()
    run = read_run(workdir / "a")
    duration, hz = run.summary["duration"], run.summary["rates"]["log_hz"]
    assert len(run.agents.times) == round(duration * hz) + 1 and run.agents.rows == 4 * len(run.agents.times)
    for f in ("agents.csv", "edges.csv", "scenario.yaml"):
        assert first_difference(workdir / "a" / f, workdir / "b" / f) is None, f"{f} differs"
    summary_a, summary_b = ((workdir / d / "summary.json").read_text() for d in "ab")
    assert len(WALL.findall(summary_a)) == 1
    assert WALL.sub("", summary_a) == WALL.sub("", summary_b)
    # The printed per-phase tables too (without the log lines, stamped [HH:MM:SS.mmm] as every
    # process logs (bsw/process.hpp), the wall time and the folder's name).
    def table(p):
        return re.sub(r"(?m)^\[\d\d:\d\d:\d\d\.\d{3}\] .*\n|in [0-9.]+ s of wall time|run folder: .*", "", p.output())
    assert table(a) == table(b) and "\nPASS: " in table(a)
