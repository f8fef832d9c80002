"""Every shipped scenario (scenarios/*.yaml) flown in process to its end and its phases judged
(CTest scenarios.every_shipped_scenario). A scenario added to scenarios/ is flown here without an
edit. Each run must complete its whole duration, every agent present at every sample, and every
phase must pass; each phase's numbers are judged against its thresholds here, not only through
the simulator's own verdict. No shipped scenario is designed to fail: one that were would name
here the phase it fails and why."""
import time

import numpy as np
import pytest

from harness import SOURCE_DIR, read_run

SCENARIOS = sorted((SOURCE_DIR / "scenarios").glob("*.yaml"))


def test_every_scenario_the_readme_of_scenarios_lists_ships():
    # The table of scenarios/README.md, "Shipped scenarios", and the folder agree both ways.
    text = (SOURCE_DIR / "scenarios" / "README.md").read_text()
    table = text[text.index("## Shipped scenarios"):]
    table = table[:table.index("\n## ")]
    listed = {line.split("`")[1] for line in table.split("\n") if line.startswith("| `")}
    assert listed == {s.name for s in SCENARIOS}
    assert len(SCENARIOS) >= 11


@pytest.fixture(scope="module")
def sim(build_dir):
    return build_dir / "sim" / "bsw_simulate"


@pytest.mark.parametrize("scenario", SCENARIOS, ids=[s.stem for s in SCENARIOS])
def test_the_scenario_flies_to_its_end_and_passes_every_phase(launcher, sim, workdir, scenario):
    out = workdir / scenario.stem
    start = time.monotonic()
    p = launcher.run(f"fly_{scenario.stem}", [sim, scenario, "--out", out, "-q", "--log-level", "error"], timeout=600)
    print(f"{scenario.name}: exit {p.returncode} after {time.monotonic() - start:.2f} s of wall time")
    assert p.returncode == 0, p.tail()
    run = read_run(out)
    s, resolved = run.summary, run.scenario

    # Flown to its end: the scenario's whole duration, at its control rate, uninterrupted.
    assert s["outcome"] == "completed"
    assert s["duration"] == resolved["duration"] and s["t_end"] == resolved["duration"]
    assert not s["run"]["interrupted"]
    assert s["run"]["control_steps"] == round(resolved["duration"] * resolved["rates"]["control_hz"])
    assert s["losses"] == []
    assert sum(s["rejected"].values()) == 0
    # Every agent at every sample, to the last one at the end.
    a = run.agents
    assert len(a.keys) == s["agents"] == len(resolved["agents"])
    assert a.present.all()
    assert a.times[0] == 0 and a.times[-1] == pytest.approx(resolved["duration"], abs=1e-9)
    assert len(a.times) == round(resolved["duration"] * resolved["rates"]["log_hz"]) + 1
    assert np.isfinite(np.column_stack([a.values[c] for c in ("px", "py", "pz", "qw")])).all()

    # Every phase the scenario schedules, reached and judged, each within its own thresholds.
    phases = resolved["schedule"]["phases"]
    assert [ph["name"] for ph in s["phases"]] == [ph["name"] for ph in phases]
    assert s["phases"][-1]["t_end"] == resolved["duration"]
    for ph, want in zip(s["phases"], phases):
        what = f"{scenario.name}, phase {ph['name']}"
        assert (ph["t_start"], ph["t_end"]) == (want["t_start"], want["t_end"]), what
        assert ph["threshold_bearing_error"] == want["max_bearing_error"], what
        assert ph["threshold_attitude_error"] == want["max_attitude_error"], what
        assert ph["edges_unjudged"] == 0, what
        assert ph["max_bearing_error_end"] < ph["threshold_bearing_error"], what
        assert ph["max_attitude_error_end"] < ph["threshold_attitude_error"], what
        assert ph["pass"] is True, what
    final = s["final"]
    assert final["max_bearing_error_end"] < final["threshold_bearing_error"]
    assert final["max_attitude_error_end"] < final["threshold_attitude_error"]
    assert final["pass"] is True and s["pass"] is True
    print(f"{scenario.name}: {len(phases)} phases passed, {len(a.keys)} agents, {s['edges']} edges, final bearing error "
          f"{final['max_bearing_error_end']:.3g} < {final['threshold_bearing_error']:g}")
