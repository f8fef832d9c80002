"""Multi-process tests of the swarm over DDS, on loopback (CTest dds.<case>, one class per case,
each on its own DDS domain given by --domain). Every case runs its processes in its class
fixture, under deadlines, stops every process it started (also on failure), and then checks that
none left Fast DDS shared memory behind on its domain."""
import concurrent.futures
import math
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from harness import (QUADROTOR, SENSORS, SQUARE, NetworkNamespace, assert_no_leftovers, discovery_port, first_difference, flown,
                     processes_on_domain, read_run, read_summary, remove_shared_memory, run_square, shared_memory_files,
                     square_200hz, stop_and_check_shared_memory, text_of, udp_port_bound, wait_until)

import bsw_runfolder


# ------------------------------------------------------------------------------------------

class TestLockstepEqualsInprocess:
    """The simulated-clock DDS run of square.yaml equals the in-process simulator, bit for bit."""

    @pytest.fixture(scope="class")
    def runs(self, launcher, build_dir, domain, workdir):
        duration = int(os.environ.get("BSW_LOCKSTEP_DURATION", "210"))
        d = workdir / "lockstep"
        # The main job as the README runs it, by its entry point scripts/run_square.sh: with its
        # figures and report (no --no-report).
        dds = run_square(launcher, "lockstep_dds", build_dir, domain, "--clock", "sim",
                         "--duration", duration, "--out", d / "dds", build=True, script=True)
        rc = dds.wait(timeout=720)
        print("\n".join(dds.output().rstrip("\n").split("\n")[-10:]))
        inproc = launcher.run("lockstep_inproc", [build_dir / "sim" / "bsw_simulate", SQUARE, "--duration", duration,
                                                  "--out", d / "inproc", "-q"], timeout=120)
        return dict(rc=rc, rc_in=inproc.returncode, dds=d / "dds", inproc=d / "inproc", duration=duration,
                    log=dds.output(), leftovers=stop_and_check_shared_memory(launcher, domain))

    def test_the_dds_run_and_the_in_process_run_agree_on_pass_fail(self, runs):
        assert runs["rc"] == runs["rc_in"]

    def test_agents_csv_is_identical_byte_for_byte(self, runs):
        assert first_difference(runs["dds"] / "agents.csv", runs["inproc"] / "agents.csv") is None

    def test_edges_csv_is_identical_byte_for_byte(self, runs):
        assert first_difference(runs["dds"] / "edges.csv", runs["inproc"] / "edges.csv") is None

    def test_agents_csv_has_every_sample(self, runs):
        lines = (runs["dds"] / "agents.csv").read_bytes().count(b"\n")
        assert lines == (runs["duration"] * 100 + 1) * 4 + 1

    def test_summary_json_agrees_except_source_and_wall_time(self, runs):
        dds, inproc = read_summary(runs["dds"]), read_summary(runs["inproc"])
        for s in (dds, inproc):
            del s["source"], s["run"]["wall_time_s"]
        assert dds == inproc

    def test_summary_json_says_source_dds(self, runs):
        assert read_summary(runs["dds"])["source"] == "dds"

    def test_run_square_drew_the_figures_and_the_report_and_printed_its_path(self, runs):
        d = runs["dds"]
        assert (d / "report.md").stat().st_size > 0
        assert len(list((d / "figures").glob("*.png"))) == 9
        assert re.search(rf"^report: {re.escape(str(d))}/report\.md", runs["log"], re.M)

    def test_no_process_killed_no_shared_memory_left(self, runs):
        assert_no_leftovers(runs["leftovers"])


# ------------------------------------------------------------------------------------------

class TestQuadrotorLockstep:
    """The thrust-coupled quadrotor (square_quadrotor.yaml, model (6) and its cascade) with the
    noisy, slow, late and lossy sensors and biased gyros of square_sensors.yaml, as agent processes
    under the simulated clock, equals its in-process run bit for bit. The agents start tilted and
    with differing headings (up to 30 degrees about random axes), so that the tilt loop and the
    heading form of (34) both act from the first step."""

    DURATION = 15

    @pytest.fixture(scope="class")
    def runs(self, launcher, build_dir, domain, workdir):
        d = workdir / "quadrotor"
        d.mkdir()
        scenario = d / "square_quadrotor_tilted.yaml"
        text = QUADROTOR.read_text()
        spread = "  initial: {position_spread: 2.0}\n"
        assert spread in text
        # With sensors as square_sensors.yaml has them: the noise is the seed's, in both runs.
        sensors = SENSORS.read_text()
        block = sensors[sensors.index("sensor:"):sensors.index("gains:")]
        text = text.replace(spread, "  initial: {position_spread: 2.0, attitude_spread_deg: 30.0}\n")
        scenario.write_text(text.replace("gains:", block + "gains:", 1))
        dds = run_square(launcher, "quadrotor_dds", build_dir, domain, "--scenario", scenario, "--clock", "sim",
                         "--duration", self.DURATION, "--out", d / "dds", "--no-report")
        rc = dds.wait(timeout=600)
        print("\n".join(dds.output().rstrip("\n").split("\n")[-10:]))
        inproc = launcher.run("quadrotor_inproc", [build_dir / "sim" / "bsw_simulate", scenario, "--duration",
                                                   self.DURATION, "--out", d / "inproc", "-q"], timeout=120)
        return dict(rc=rc, rc_in=inproc.returncode, dir=d, leftovers=stop_and_check_shared_memory(launcher, domain))

    def test_both_runs_end_alike(self, runs):
        # 15 s is far from enough for 30 degrees of heading to synchronize at (34)'s rate (about
        # k_q / (2 k_omega) = 0.05 1/s): both runs fail the final threshold, the same way.
        assert runs["rc"] == runs["rc_in"] == 1

    def test_agents_csv_is_identical_byte_for_byte(self, runs):
        assert first_difference(runs["dir"] / "dds" / "agents.csv", runs["dir"] / "inproc" / "agents.csv") is None

    def test_edges_csv_is_identical_byte_for_byte(self, runs):
        assert first_difference(runs["dir"] / "dds" / "edges.csv", runs["dir"] / "inproc" / "edges.csv") is None

    def test_summary_json_agrees_and_records_the_quadrotor(self, runs):
        dds, inproc = read_summary(runs["dir"] / "dds"), read_summary(runs["dir"] / "inproc")
        for s in (dds, inproc):
            del s["source"], s["run"]["wall_time_s"]
        assert dds == inproc
        assert dds["resolved_scenario"]["dynamics"] == "quadrotor"
        assert dds["resolved_scenario"]["quadrotor"]["thrust_max"] == 16.0
        assert dds["resolved_scenario"]["sensor"]["period_steps"] == 20

    def test_the_agents_really_tilted_and_turned(self, runs):
        a = read_run(runs["dir"] / "dds").agents.values
        b3z = a["qw"] ** 2 - a["qx"] ** 2 - a["qy"] ** 2 + a["qz"] ** 2
        tilt = np.degrees(np.arccos(np.clip(b3z, -1, 1)))
        assert np.nanmax(tilt) > 10.0
        assert np.nanmax(np.abs(a["wz"])) > 0.05
        # The quadrotors' demands and applied commands crossed DDS (bsw/v1/agent/<id>/actuators).
        tilt = read_run(runs["dir"] / "dds").actuators.values["tilt"]
        assert np.nanmax(tilt) > np.radians(10.0)

    def test_actuators_csv_is_identical_byte_for_byte(self, runs):
        dds = runs["dir"] / "dds" / "actuators.csv"
        assert dds.exists()
        assert first_difference(dds, runs["dir"] / "inproc" / "actuators.csv") is None
        rows = dds.read_text().count("\n") - 1
        assert rows == 4 * self.DURATION * 100  # every agent at every logged tick but the last (100 Hz)

    def test_no_process_killed_no_shared_memory_left(self, runs):
        assert_no_leftovers(runs["leftovers"])


# ------------------------------------------------------------------------------------------

class TestRealtimeConverges:
    """A short real-time run converges; loose bounds, for a loaded 2-core machine. At 200 Hz: six
    processes at 1 kHz need most of both cores, and a loop that cannot keep its rate falls behind
    the leader process's wall-clock references for good (BENCHMARKS.md)."""

    @pytest.fixture(scope="class")
    def rt(self, launcher, build_dir, domain, spare_domain, workdir):
        d = workdir / "realtime"
        d.mkdir()
        # Two swarms at once, on two domains: the perfect link's, and one with 30 % of the samples
        # lost on every link (the core's seeded link model). At 200 Hz the two together need a
        # fraction of the two cores (dds.overload flies this square beside two CPU hogs).
        p = run_square(launcher, "realtime", build_dir, domain, "--scenario", square_200hz(d / "square200.yaml"),
                       "--clock", "real", "--duration", 45, "--out", d / "rt", "--no-report")
        lossy = run_square(launcher, "realtime_lossy", build_dir, spare_domain, "--scenario", d / "square200.yaml",
                           "--clock", "real", "--duration", 45, "--out", d / "lossy", "--no-report", "--link-drop", 0.3)
        # The run folder as it flies: what the monitor has recorded is in agents.csv within 0.5 s.
        # (11 s of flight are 0.7 MiB of rows, under the 1 MiB it would otherwise keep in memory.)
        wait_until(lambda: flown(d / "rt", 11.0), timeout=120, what="the square to fly 11 s", process=p, interval=0.1)
        live = (d / "rt" / "agents.csv").read_bytes()
        live_t = float(live[:live.rfind(b"\n")].rsplit(b"\n", 1)[-1].split(b",")[0]) if live.count(b"\n") > 1 else None
        rc, lossy_rc = p.wait(timeout=400), lossy.wait(timeout=400)
        for run in (p, lossy):
            print("\n".join(run.output().rstrip("\n").split("\n")[-9:]))
        for i in (1, 2, 3, 4):
            print(f"  agent {i}:", *re.findall(r".*stopped at step.*", text_of(d / "rt" / "logs" / f"agent_{i}.log")))
        killed, shm = stop_and_check_shared_memory(launcher, domain)
        return dict(rc=rc, out=d / "rt", lossy_rc=lossy_rc, lossy=d / "lossy", live_t=live_t,
                    leftovers=(killed, shm + shared_memory_files(spare_domain)))

    def test_the_real_time_square_passes_its_phases(self, rt):
        assert rt["rc"] == 0

    def test_final_max_bearing_error_below_1e_2(self, rt):
        final = read_summary(rt["out"])["final"]["max_bearing_error_end"]
        print(f"final max bearing error {final}")
        assert final is not None and final < 1e-2

    def test_with_30_percent_of_the_samples_lost_it_passes_its_phases_too(self, rt):
        summary = read_summary(rt["lossy"])
        assert rt["lossy_rc"] == 0
        assert summary["resolved_scenario"]["link"]["drop"] == 0.3
        print(f"lossy: acquisition {summary['phases'][0]['max_bearing_error_end']:.3g}, "
              f"final {summary['final']['max_bearing_error_end']:.3g}")
        assert summary["phases"][0]["pass"] is True and summary["final"]["max_bearing_error_end"] < 1e-2

    def test_the_live_status_shows_4_of_4_alive_their_loop_rates_the_errors_and_the_phase(self, rt):
        # The live view shows what the report shows later: agents alive, loop rates, errors, phase.
        assert re.search(r"alive 4/4  loop Hz \[[0-9]+ [0-9]+ [0-9]+ [0-9]+\]  max bearing [0-9.e+-]+  "
                         r"max attitude [0-9.e+-]+  phase [a-z_]+", text_of(rt["out"] / "logs" / "monitor.err"))

    def test_agents_csv_was_written_while_it_flew(self, rt):
        # Read when the live status said t = 11 s: the rows up to then (at least 10 s) were in it.
        assert rt["live_t"] is not None and rt["live_t"] >= 10.0, rt["live_t"]

    def test_no_process_killed_no_shared_memory_left(self, rt):
        assert_no_leftovers(rt["leftovers"])


# ------------------------------------------------------------------------------------------

EXECUTABLES = ("agent/bsw_agent", "leader/bsw_leader", "leader/bsw_command", "monitor/bsw_monitor",
               "tests/bench/bsw_pingpong")
# Each process, and how to tell it has started (its handlers are installed before that).
STOPPABLE = {"bsw_agent": "agent 3 (", "bsw_leader": "leader process: ", "bsw_monitor": "monitor: ",
             "bsw_simulate": None}      # None: its run folder's scenario.yaml


class TestSignals:
    """Every executable answers --help, and shuts down cleanly, with exit status 130, on SIGINT and
    on SIGTERM; so does the main job on a group SIGINT (a terminal's Ctrl-C). An agent killed with
    SIGKILL ends the main job lost, and the script says which process died of what. An agent
    stopped with SIGSTOP (lockstep: on the spare domain, at the same time as the rest; real time:
    once the rest is done) until its neighbours
    have found it lost and flown on 3 s (beyond its 1 s step window), then continued, finds itself
    left behind, takes off again at rest where it was and rejoins: under the simulated clock ahead
    of its neighbours, in real time (200 Hz) at the grid's step. The formation converges again."""

    STOP_SECONDS = {"sim": 30, "real": 25}

    @staticmethod
    def stop_and_continue(launcher, build_dir, on, out, clock, scenario):
        """The square with agent 4 stopped 2 s into its flight and continued once its neighbours
        have flown on 3 s without it."""
        p = run_square(launcher, f"run_square_stop_{clock}", build_dir, on, "--clock", clock, "--scenario", scenario,
                       "--duration", TestSignals.STOP_SECONDS[clock], "--out", out, "--no-report")
        wait_until(lambda: flown(out, 2.0), timeout=120, what="the square to fly 2 s", process=p, interval=0.05)
        [pid] = [pid for pid, cmd in processes_on_domain(on) if "bsw_agent" in cmd and " --id 4 " in f"{cmd} "]
        os.kill(pid, signal.SIGSTOP)
        logs = [out / "logs" / f"agent_{j}.log" for j in (1, 2, 3)]
        try:
            wait_until(lambda: all("neighbour 4 lost" in text_of(f) for f in logs), timeout=60,
                       what="the neighbours to find agent 4 lost", process=p)
            lost = int(re.search(r"neighbour 4 lost at step (\d+)", text_of(logs[0])).group(1))
            hz = 1000 if clock == "sim" else 200
            wait_until(lambda: flown(out, lost / hz + 3.0), timeout=120, what="the swarm to fly on 3 s", process=p)
        finally:
            os.kill(pid, signal.SIGCONT)
        return dict(rc=p.wait(timeout=600), out=out, log=p.output(), lost=lost)

    @pytest.fixture(scope="class")
    def results(self, launcher, build_dir, domain, spare_domain, workdir):
        d = workdir / "signals"
        d.mkdir()
        pool = concurrent.futures.ThreadPoolExecutor(max_workers=1)
        stopped_run = pool.submit(self.stop_and_continue, launcher, build_dir, spare_domain, d / "sq_stop_sim", "sim", SQUARE)
        helps = {exe: launcher.run(f"help_{exe.split('/')[1]}", [build_dir / exe, "--help"], timeout=30)
                 for exe in EXECUTABLES}
        stopped = {}
        for sig in (signal.SIGINT, signal.SIGTERM):
            for exe in STOPPABLE:
                name = f"{exe}_{sig.name}"
                if exe == "bsw_simulate":
                    out = d / f"sim_{sig.name}"
                    argv = [build_dir / "sim" / exe, SQUARE, "-q", "--duration", 100000, "--out", out]
                    started = lambda p, out=out: (out / "scenario.yaml").is_file() and \
                        (out / "scenario.yaml").stat().st_size > 0
                else:
                    folder = {"bsw_agent": "agent", "bsw_leader": "leader", "bsw_monitor": "monitor"}[exe]
                    extra = {"bsw_agent": ["--id", 3], "bsw_monitor": ["--out", d / f"mon_{sig.name}"]}.get(exe, [])
                    argv = [build_dir / folder / exe, *extra, "--scenario", SQUARE, "--clock", "real",
                            "--domain", domain]
                    started = lambda p, line=STOPPABLE[exe]: line in p.output()
                p = launcher.start(name, argv)
                wait_until(lambda: started(p), timeout=60, what=f"{exe} to start", process=p)
                p.signal(sig)
                try:
                    stopped[name] = p.popen.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    stopped[name] = None           # still running: fails its test, killed below
        # The main job on Ctrl-C: every process stops, the run folder says interrupted, the report
        # is drawn. A terminal's Ctrl-C signals the whole process group: the run has a group of its
        # own (the launcher's), and the group gets SIGINT.
        out = d / "sq_int"
        p = run_square(launcher, "run_square_int", build_dir, domain, "--clock", "sim", "--duration", 100, "--out", out)
        wait_until(lambda: flown(out, 2.0), timeout=120, what="the square to fly 2 s", process=p, interval=0.1)
        p.signal_group(signal.SIGINT)
        try:
            rc = p.popen.wait(timeout=60)
        except subprocess.TimeoutExpired:
            rc = None
        left = processes_on_domain(domain)
        # An agent killed with SIGKILL in mid-flight (simulated clock): the others fly on without it
        # (TestAgentKilled), the run ends lost, the script says which process died of what, and
        # removes the shared memory the dead process could not (the leftovers check below).
        killed_out = d / "sq_kill"
        k = run_square(launcher, "run_square_kill", build_dir, domain, "--clock", "sim", "--duration", 8,
                       "--out", killed_out, "--no-report")
        wait_until(lambda: flown(killed_out, 2.0), timeout=120, what="the square to fly 2 s", process=k, interval=0.1)
        agent3 = [pid for pid, cmd in processes_on_domain(domain) if "bsw_agent" in cmd and " --id 3 " in f"{cmd} "]
        assert len(agent3) == 1, processes_on_domain(domain)
        os.kill(agent3[0], signal.SIGKILL)
        killed = dict(rc=k.popen.wait(timeout=120), pid=agent3[0], log=k.output(), out=killed_out)
        try:
            continued = {"real": self.stop_and_continue(launcher, build_dir, domain, d / "sq_stop_real", "real",
                                                        square_200hz(d / "square200.yaml")),
                         "sim": stopped_run.result(timeout=600)}
        finally:
            pool.shutdown(wait=False)
        killed_all, shm = stop_and_check_shared_memory(launcher, domain)
        return dict(helps=helps, stopped=stopped, rc=rc, left=left, out=out, mon=d / "mon_SIGINT",
                    killed=killed, continued=continued, leftovers=(killed_all, shm + shared_memory_files(spare_domain)))

    @pytest.mark.parametrize("exe", EXECUTABLES)
    def test_help_exits_0_and_describes_its_options(self, results, exe):
        p = results["helps"][exe]
        assert p.returncode == 0 and "--domain" in p.output()

    @pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
    @pytest.mark.parametrize("exe", list(STOPPABLE))
    def test_it_stops_on_the_signal_with_exit_130(self, results, exe, sig):
        assert results["stopped"][f"{exe}_{sig}"] == 130

    def test_the_interrupted_monitor_still_wrote_a_summary(self, results):
        assert read_summary(results["mon"])["run"]["interrupted"] is True

    def test_run_square_stops_on_a_group_sigint_with_exit_130(self, results):
        assert results["rc"] == 130

    def test_no_process_of_its_run_is_left(self, results):
        assert results["left"] == []

    def test_its_run_folder_says_interrupted(self, results):
        assert read_run(results["out"]).summary["run"]["interrupted"] is True

    def test_its_report_was_drawn(self, results):
        report = text_of(results["out"] / "report.md")
        assert report and "INTERRUPTED" in report

    @pytest.mark.parametrize("clock", ["sim", "real"])
    def test_a_stopped_agent_continued_took_off_again_and_rejoined(self, results, clock):
        run = results["continued"][clock]
        text = text_of(run["out"] / "logs" / "agent_4.log")
        if clock == "sim":
            m = re.search(r"agent 4: left behind at step (\d+): this process did not run for ([\d.]+) s and its neighbours "
                          r"flew on to step (\d+); its airframe takes off again at rest", text)
            assert m, text[-3000:]
            assert int(m.group(3)) - int(m.group(1)) > 3000
            assert re.search(r"rejoining the lockstep at step \d+", text)
        else:
            m = re.search(r"agent 4: this process did not run for ([\d.]+) s at step (\d+): its neighbours have found it "
                          r"lost; it goes on at step (\d+) of the grid, its airframe taken off again at rest", text)
            assert m, text[-3000:]
            assert int(m.group(3)) - int(m.group(2)) > 3 * 200
        print(f"{clock}: {m.group(0)}")
        # Its own stall is not its neighbours' silence: none lost up to its take-off. (Later, on
        # a loaded host, it once found neighbour 1 lost after its rejoin: printed, not asserted.)
        assert "neighbour 1 lost" not in text[:m.end()]
        print(*re.findall(r"^.*neighbour \d lost.*$", text, re.M), sep="\n")
        assert re.search(r"^left behind 1$", text, re.M)
        for j in (1, 2, 3):
            back = re.findall(r"neighbour 4 is back at step (\d+)", text_of(run["out"] / "logs" / f"agent_{j}.log"))
            assert len(back) == 1 and int(back[0]) > run["lost"], (j, back)

    # The bound at the end: under the simulated clock the run's final threshold (at 25 s: 8.5e-3,
    # too close; where the stall ends depends on the wall clock); in real time, with about 17 s
    # left after the take-off at rest while the swarm flies on at 0.5 m/s, 0.1 (1.9e-2 in the
    # test; 5.4e-3 with 22 s left, 3.8e-2 with 14 s, by hand).
    STOP_BOUND = {"sim": 1e-2, "real": 0.1}

    @pytest.mark.parametrize("clock", ["sim", "real"])
    def test_the_continued_agents_run_ends_lost_and_back_and_in_formation_again(self, results, clock):
        run = results["continued"][clock]
        assert run["rc"] == 4, run["log"]
        summary = read_summary(run["out"])
        [loss] = summary["losses"]
        assert (loss["agent"], loss["reason"]) == (4, "silent") and loss["step_back"] > loss["step"]
        final = summary["final"]
        print(f"{clock}: final bearing error {final['max_bearing_error_end']:.3g}, edges unjudged {final['edges_unjudged']}")
        assert final["edges_unjudged"] == 0 and final["max_bearing_error_end"] < self.STOP_BOUND[clock]

    def test_a_killed_agent_ends_the_run_lost_and_run_square_says_it_died_of_sigkill(self, results):
        k = results["killed"]
        assert k["rc"] == 4, k["log"]
        assert f"agent 3 (pid {k['pid']}) died of signal 9 (KILL)" in k["log"]
        summary = read_summary(k["out"])
        assert summary["outcome"] == "lost"
        assert [(l["agent"], l["reason"]) for l in summary["losses"]] == [(3, "silent")]

    def test_no_process_killed_no_shared_memory_left(self, results):
        assert_no_leftovers(results["leftovers"])


# ------------------------------------------------------------------------------------------

class TestNeighboursOnly:
    """Agent i only ever receives its neighbours' samples, and the samples delivered per step are
    2 topics x 2 directions x edges: they grow with the edges, not with N^2."""

    STEPS = 1000            # 1 s at the generator's 1 kHz control rate

    @pytest.fixture(scope="class")
    def lattices(self, launcher, build_dir, domain, workdir):
        d = workdir / "neighbours"
        d.mkdir()
        found = {}
        for n in (8, 27):
            scenario = d / f"lattice_{n}.yaml"
            g = launcher.run(f"gen_{n}", [build_dir / "sim" / "bsw_generate", "--n", n, "--k", 4, "--out", scenario],
                             timeout=60)
            assert g.returncode == 0, g.tail()
            p = run_square(launcher, f"lattice_{n}", build_dir, domain, "--scenario", scenario, "--clock", "sim",
                           "--duration", 1, "--out", d / f"run_{n}", "--no-report")
            p.wait(timeout=300)
            # The scenario as the run resolved it (summary.json): rates, agents and the graph.
            summary = read_summary(d / f"run_{n}")
            found[n] = (dict(summary["resolved_scenario"], edges=summary["graph"]["edges"], outcome=summary["outcome"],
                             losses=summary["losses"]), d / f"run_{n}")
        return dict(lattices=found, leftovers=stop_and_check_shared_memory(launcher, domain))

    @pytest.mark.parametrize("n", [8, 27])
    def test_the_lockstep_flew_every_step_with_nobody_lost(self, lattices, n):
        # A second of flight judges no formation (its phases fail their thresholds); the run
        # must end completed, not lost: a datagram lost on a full shared-memory port and repaired
        # late once stalled the 27-agent lockstep for long enough to read agents as silent.
        scenario, _ = lattices["lattices"][n]
        assert (scenario["outcome"], scenario["losses"]) == ("completed", [])

    @pytest.mark.parametrize("n", [8, 27])
    def test_every_agent_heard_exactly_its_neighbours_nothing_foreign(self, lattices, n):
        scenario, run = lattices["lattices"][n]
        assert scenario["rates"]["control_hz"] == self.STEPS
        edges = [(e["i"], e["j"]) for e in scenario["edges"]]
        bad = []
        for agent in scenario["agents"]:
            i = agent["id"]
            line = re.search(r"^received .*$", text_of(run / "logs" / f"agent_{i}.log"), re.M)
            assert line, f"agent {i}: no 'received' line"
            heard = sorted(int(k) for k, _ in re.findall(r"(\d+): (\d+)", line.group(0)))
            expect = sorted([b for a, b in edges if a == i] + [a for a, b in edges if b == i])
            if heard != expect or not line.group(0).endswith("foreign 0"):
                bad.append(f"agent {i} heard from {heard}, neighbours {expect}: {line.group(0)}")
        assert bad == []

    @pytest.mark.parametrize("n", [8, 27])
    def test_deliveries_per_step_are_4_x_edges_within_1_percent(self, lattices, n):
        scenario, run = lattices["lattices"][n]
        edges = len(scenario["edges"])
        total = 0
        for agent in scenario["agents"]:
            line = re.search(r"^received .*$", text_of(run / "logs" / f"agent_{agent['id']}.log"), re.M).group(0)
            total += sum(int(c) for _, c in re.findall(r"(\d+): (\d+)", line))
        per_step = total / self.STEPS
        print(f"N = {n}: {edges} edges, N(N-1) = {n * (n - 1)}, samples delivered per step {per_step:.3f} "
              f"(4 x edges = {4 * edges})")
        assert 4 * edges <= per_step <= 4.04 * edges

    def test_no_process_killed_no_shared_memory_left(self, lattices):
        assert_no_leftovers(lattices["leftovers"])


# ------------------------------------------------------------------------------------------

class TestLossyLockstep:
    """Link faults (30 % of the samples lost, in bursts of 4 on average, and a delay of one control
    period on every link; 60 % in bursts of 8 between agents 1 and 3, and a delay of 3 periods from
    agent 2 to agent 4, link.edges) are the core's link, in the agent processes as in-process: the
    simulated-clock DDS run with them equals bsw_simulate with them, bit for bit, and differs from
    the perfect link's and from the run with the default faults on every link."""

    LINK = ("link:\n  drop: 0.3\n  burst_length: 4\n  delay_periods: 1\n  edges:\n"
            "    - {between: [1, 3], drop: 0.6, burst_length: 8}\n    - {from: 2, to: 4, delay_periods: 3}\n")
    DURATION = 30

    @pytest.fixture(scope="class")
    def runs(self, launcher, build_dir, domain, workdir):
        d = workdir / "lossy"
        d.mkdir()
        scenario = d / "square_lossy.yaml"
        scenario.write_text(SQUARE.read_text() + self.LINK)
        dds = run_square(launcher, "lossy_dds", build_dir, domain, "--scenario", scenario, "--clock", "sim",
                         "--duration", self.DURATION, "--out", d / "dds", "--no-report")
        rc = dds.wait(timeout=600)
        print("\n".join(dds.output().rstrip("\n").split("\n")[-10:]))
        sim = build_dir / "sim" / "bsw_simulate"
        inproc = launcher.run("lossy_inproc", [sim, scenario, "--duration", self.DURATION, "--out", d / "inproc", "-q"],
                              timeout=120)
        perfect = launcher.run("perfect_inproc", [sim, SQUARE, "--duration", self.DURATION, "--out", d / "perfect",
                                                  "-q"], timeout=120)
        uniform = launcher.run("uniform_inproc", [sim, SQUARE, "--duration", self.DURATION, "--out", d / "uniform", "-q",
                                                  "--link-drop", 0.3, "--link-burst", 4, "--link-delay", 1], timeout=120)
        return dict(rc=rc, rc_in=inproc.returncode, rc_perfect=perfect.returncode, rc_uniform=uniform.returncode, dir=d,
                    leftovers=stop_and_check_shared_memory(launcher, domain))

    def test_both_runs_passed_and_so_did_the_perfect_links(self, runs):
        # 30 s of the 40 s acquisition phase: the final threshold (1e-2) is met (6.3e-4), faults or not.
        assert runs["rc"] == runs["rc_in"] == runs["rc_perfect"] == runs["rc_uniform"] == 0

    def test_agents_csv_is_identical_byte_for_byte(self, runs):
        assert first_difference(runs["dir"] / "dds" / "agents.csv", runs["dir"] / "inproc" / "agents.csv") is None

    def test_edges_csv_is_identical_byte_for_byte(self, runs):
        assert first_difference(runs["dir"] / "dds" / "edges.csv", runs["dir"] / "inproc" / "edges.csv") is None

    def test_summary_json_agrees_and_records_the_faults(self, runs):
        dds, inproc = read_summary(runs["dir"] / "dds"), read_summary(runs["dir"] / "inproc")
        for s in (dds, inproc):
            del s["source"], s["run"]["wall_time_s"]
        assert dds == inproc
        assert dds["resolved_scenario"]["link"] == {
            "max_age_periods": 5, "drop": 0.3, "burst_length": 4, "delay_periods": 1,
            "edges": [{"from": 1, "to": 3, "drop": 0.6, "burst_length": 8, "delay_periods": 1},
                      {"from": 3, "to": 1, "drop": 0.6, "burst_length": 8, "delay_periods": 1},
                      {"from": 2, "to": 4, "drop": 0.3, "burst_length": 4, "delay_periods": 3}]}

    def test_the_faults_reached_the_agents(self, runs):
        # The perfect link's run differs, and so does the run with the default faults on every
        # link: the links' own faults were not lost on the way to the agents.
        for other in ("perfect", "uniform"):
            assert first_difference(runs["dir"] / other / "agents.csv", runs["dir"] / "inproc" / "agents.csv") is not None

    def test_no_process_killed_no_shared_memory_left(self, runs):
        assert_no_leftovers(runs["leftovers"])


# ------------------------------------------------------------------------------------------

class TestReferenceOutageLockstep:
    """A silent leader process, as a scenario says it (link.reference_outages), over DDS under the
    simulated clock: the leader agents' reference links lose the references of [4 s, 8 s), they
    fly the last one decelerated to hover and then fly on, and the run equals the in-process one
    byte for byte (the same core object, bsw::AgentLoop, decides in both)."""

    SECONDS = 30  # the square's end at 30 s passes its final thresholds (at 20 s it does not yet)

    @pytest.fixture(scope="class")
    def runs(self, launcher, build_dir, domain, workdir):
        d = workdir / "outage"
        d.mkdir(parents=True, exist_ok=True)
        scenario = d / "square_outage.yaml"
        text = Path(SQUARE).read_text()
        assert "\nschedule:" in text
        scenario.write_text(text.replace("\nschedule:", "\nlink: {reference_outages: [{at: 4.0, for: 4.0}]}\nschedule:", 1))
        dds = run_square(launcher, "outage_dds", build_dir, domain, "--clock", "sim", "--duration", self.SECONDS,
                         "--scenario", scenario, "--out", d / "dds", "--no-report")
        rc = dds.wait(timeout=600)
        inproc = launcher.run("outage_inproc", [build_dir / "sim" / "bsw_simulate", scenario, "--duration", self.SECONDS,
                                                "--out", d / "inproc", "-q"], timeout=120)
        return dict(rc=rc, rc_in=inproc.returncode, dds=d / "dds", inproc=d / "inproc",
                    leftovers=stop_and_check_shared_memory(launcher, domain))

    def test_the_run_passes_in_both(self, runs):
        assert (runs["rc"], runs["rc_in"]) == (0, 0)

    def test_agents_and_edges_csv_are_identical_byte_for_byte(self, runs):
        for name in ("agents.csv", "edges.csv"):
            assert first_difference(runs["dds"] / name, runs["inproc"] / name) is None, name

    def test_each_leader_agent_flew_the_outage_on_a_decelerated_reference(self, runs):
        # References of steps 4000-7999 are lost; fresh until 5 periods past step 3999.
        stale = []
        for log in sorted((runs["dds"] / "logs").glob("agent_*.log")):
            m = re.search(r"^steps on a decelerated reference (\d+)$", text_of(log), re.M)
            if m:
                stale.append(int(m.group(1)))
        assert stale == [4000 - 5, 4000 - 5]

    def test_the_leaders_came_to_rest_and_flew_on(self, runs):
        a = read_run(runs["dds"]).agents
        def leaders_speed(t):
            k = a.at(t)
            v = np.sqrt(a.values["vx"][k] ** 2 + a.values["vy"][k] ** 2 + a.values["vz"][k] ** 2)
            return float(np.max(v[a.leader]))
        # The decelerated reference is at rest within 2 tau (5e-8 m/s after 4 s); the leaders,
        # tracking it with the slow gains of Table 1 (a time constant of 3.4 s), are slowing down.
        before, during = leaders_speed(3.99), leaders_speed(7.99)
        print(f"leaders' speed before the outage {before:.3f} m/s, at its end {during:.3f} m/s")
        assert before > 0.35 and during < 0.25 * before
        assert leaders_speed(14.0) > 0.45  # references again: the schedule's 0.5 m/s and the catch-up

    def test_no_process_killed_no_shared_memory_left(self, runs):
        assert_no_leftovers(runs["leftovers"])


# ------------------------------------------------------------------------------------------

class TestCommands:
    """HOLD freezes the translation and keeps the formation, RESUME continues the schedule, LAND
    brings every agent to rest. Simulated clock, commands at fixed steps: deterministic. Losing a
    bsw_command process changes nothing: the HOLD's is killed with SIGKILL once it has sent (it
    lingers), and one more is killed before it has sent anything."""

    @pytest.fixture(scope="class")
    def flown(self, launcher, build_dir, domain, workdir):
        out = workdir / "commands" / "cmd"
        command = [build_dir / "leader" / "bsw_command"]
        p = run_square(launcher, "commands", build_dir, domain, "--clock", "sim", "--duration", 60, "--out", out,
                       "--no-report")
        # The swarm's processes are being started once run_square.sh has made the logs folder;
        # each command waits (at most 30 s) for its 5 readers: 4 agents and the leader process.
        wait_until(lambda: (out / "logs").is_dir(), timeout=300, what="run_square.sh to start the swarm", process=p)
        # One that never sends: it waits for 99 readers (its command, at a step never reached,
        # would change nothing either), killed 2 s into its wait.
        never = launcher.start("command_never_sent", command + ["hold", "--at-step", 999999999, "--domain", domain,
                                                                "--seq", 1, "--readers", 99, "--wait", 60])
        time.sleep(2.0)
        never.signal(signal.SIGKILL)
        # The HOLD, killed once it has sent (its readers acknowledged it) while it lingers.
        hold = launcher.start("command_hold", command + ["hold", "--at-step", 20000, "--domain", domain, "--seq", 2,
                                                         "--readers", 5, "--wait", 30, "--linger", 600])
        wait_until(lambda: "hold sent" in hold.output(), timeout=60, what="the HOLD to be sent", process=hold)
        hold.signal(signal.SIGKILL)
        killed = [never.popen.wait(timeout=10), hold.popen.wait(timeout=10)]
        commands = [launcher.run(f"command_{kind}", command + [kind, "--at-step", step, "--domain", domain, "--seq", seq,
                                                               "--readers", 5, "--wait", 30], timeout=90)
                    for kind, step, seq in (("resume", 30000, 3), ("land", 36000, 4))]
        rc = p.wait(timeout=600)
        print("\n".join(p.output().rstrip("\n").split("\n")[-4:]))
        for c in commands:
            print(c.output().rstrip("\n"))
        # The same commands in one process (the core's reference generator and run policy).
        inproc = launcher.run("commands_inproc", [build_dir / "sim" / "bsw_simulate", SQUARE, "--duration", 60,
                                                  "--command", "hold@20", "--command", "resume@30",
                                                  "--command", "land@36", "--out", out.parent / "inproc", "-q"],
                              timeout=120)
        left_running, shm = stop_and_check_shared_memory(launcher, domain)
        # A participant killed with SIGKILL pins the shared-memory ports it had opened (the
        # swarm's too): they outlive the run, and the next one takes them over
        # (dds.stale_shared_memory). Removed here, as run_square.sh does when one of its own dies.
        print(f"shared-memory files the killed commands pinned: {len(shm)}")
        remove_shared_memory(domain)
        return dict(rc=rc, out=out, commands=commands, inproc=out.parent / "inproc", rc_in=inproc.returncode,
                    killed=killed, hold=hold.output(), never=never.output(), log=p.output(), left_running=left_running)

    @pytest.fixture(scope="class")
    def run(self, flown):
        return read_run(flown["out"])

    @staticmethod
    def speed(run, t):
        """The largest speed of an agent at time t [m/s]."""
        a, k = run.agents, run.agents.at(t)
        return float(np.nanmax(np.sqrt(a.values["vx"][k] ** 2 + a.values["vy"][k] ** 2 + a.values["vz"][k] ** 2)))

    @staticmethod
    def bearing(run, t):
        """The largest bearing error of an edge at time t."""
        return float(np.nanmax(run.edges.values["bearing_error"][run.edges.at(t)]))

    def test_a_landed_run_says_so_in_its_exit_status_outcome_and_table(self, flown, run):
        # The run policy: a LAND that took effect makes the outcome "landed" and the exit status 5,
        # never "every phase passed" (the phases after the landing were not flown).
        assert flown["rc"] == 5
        assert run.summary["outcome"] == "landed" and run.summary["pass"] is False
        assert run.summary["t_end"] == 56  # LAND at 36 s + the 20 s the agents keep controlling
        assert re.search(r"^LANDED: landed, 56000 control steps", flown["log"], re.M)
        assert "run_square.sh: the swarm LANDED" in flown["log"]

    def test_the_in_process_run_with_the_same_commands_is_the_same_bit_for_bit(self, flown):
        assert flown["rc_in"] == 5
        for f in ("agents.csv", "edges.csv"):
            assert first_difference(flown["out"] / f, flown["inproc"] / f) is None, f
        dds, inproc = read_summary(flown["out"]), read_summary(flown["inproc"])
        for s in (dds, inproc):
            del s["source"], s["run"]["wall_time_s"]
        assert dds == inproc

    def test_every_command_reached_its_5_readers(self, flown):
        assert [c.returncode for c in flown["commands"]] == [0, 0]
        assert re.search(r"^hold sent \(seq 2, step 20000\) to 5 readers$", flown["hold"], re.M)

    def test_the_killed_command_processes_died_of_sigkill_and_the_first_sent_nothing(self, flown):
        assert flown["killed"] == [-signal.SIGKILL, -signal.SIGKILL]
        assert "sent" not in flown["never"]

    def test_before_hold_the_swarm_translates(self, run):
        print(f"max speed at 19 s {self.speed(run, 19):.6f}, at 30 s {self.speed(run, 30):.6f}, "
              f"at 35 s {self.speed(run, 35):.6f}, at 56 s {self.speed(run, 56):.6f}; "
              f"max bearing error at 30 s {self.bearing(run, 30):.3e}")
        assert self.speed(run, 19) > 0.4

    def test_hold_stops_the_translation_within_10_s(self, run):
        assert self.speed(run, 30) < 0.05

    def test_hold_keeps_the_formation(self, run):
        # Still converging while held (1.3e-2 at the HOLD, 7.1e-4 10 s later): it goes on.
        assert self.bearing(run, 30) < 1e-3

    def test_resume_continues_the_schedule(self, run):
        assert self.speed(run, 35) > 0.4

    def test_land_brings_every_agent_to_rest(self, run):
        assert len(np.flatnonzero(run.agents.present[run.agents.at(56)])) == 4, "every agent at 56 s"
        assert self.speed(run, 56) < 0.01

    def test_after_land_every_loop_stopped_before_the_60_s_end(self, run):
        last = float(run.agents.times[-1])
        print(f"last sample at {last} s")
        assert last < 58

    def test_no_process_of_the_swarm_had_to_be_killed(self, flown):
        assert flown["left_running"] == []


# ------------------------------------------------------------------------------------------

class TestCycloneSubscriber:
    """A subscriber built with another vendor's DDS (Cyclone, its idlc on our IDL) receives every
    documented topic, with values that check out and equal the run folder's bit for bit."""

    @pytest.fixture(scope="class")
    def seen(self, launcher, build_dir, domain, workdir):
        d = workdir / "cyclone"
        listener = launcher.start("cyclone", [build_dir / "tests" / "cyclone" / "bsw_cyclone_listener", domain, 120,
                                              5000, 3, 4000, "1:leader", "2:leader", 3, 4])
        # Its participant is up once it has bound the domain's discovery port.
        wait_until(lambda: udp_port_bound(listener.pid, discovery_port(domain)), timeout=30,
                   what="the Cyclone participant", process=listener)
        p = run_square(launcher, "run", build_dir, domain, "--clock", "sim", "--duration", 5, "--out", d / "run",
                       "--no-report")
        wait_until(lambda: (d / "run" / "logs").is_dir(), timeout=300, what="run_square.sh to start the swarm",
                   process=p)
        # A command the listener must see on its topic (at a step never reached: it changes nothing).
        # It waits for all 6 of its readers, the Cyclone one included: bsw_command's transient-local
        # sample reaches a reader that matches late only while bsw_command still lives.
        command = launcher.run("command", [build_dir / "leader" / "bsw_command", "hold", "--at-step", 999999999,
                                           "--domain", domain, "--readers", 6, "--wait", 30], timeout=90)
        p.wait(timeout=300)
        rc = listener.wait(timeout=150)
        print(listener.output())
        return dict(rc=rc, log=listener.output(), run=d / "run", command=command,
                    leftovers=stop_and_check_shared_memory(launcher, domain))

    def test_the_command_reached_its_6_readers(self, seen):
        assert seen["command"].returncode == 0, seen["command"].tail()
        assert "to 6 readers" in seen["command"].output()

    def test_the_cyclone_subscriber_saw_every_topic_no_wrong_sample(self, seen):
        assert seen["rc"] == 0

    def test_it_saw_all_20_topics(self, seen):
        assert len(re.findall(r"^topic ", seen["log"], re.M)) == 4 * 4 + 2 + 2 == 20

    def test_agent_3s_truth_at_step_4000_seen_by_cyclone_equals_agents_csv_at_4_s(self, seen):
        probe = re.search(r"^probe 3 4000 (.*)$", seen["log"], re.M)
        assert probe, "no probe line"
        cyclone = [float(v) for v in probe.group(1).split()]
        a = read_run(seen["run"]).agents
        k, i = a.at(4.0), list(a.keys).index(3)
        csv = [float(a.values[c][k, i]) for c in bsw_runfolder.AGENT_COLUMNS[3:16]]
        print(f"  Cyclone: {cyclone}\n  csv:     {csv}")
        assert len(cyclone) == len(csv) == 13
        assert cyclone == csv and all(math.isfinite(v) for v in csv)

    def test_no_process_killed_no_shared_memory_left(self, seen):
        assert_no_leftovers(seen["leftovers"])



# ------------------------------------------------------------------------------------------

def declared_transports(qos_file, out, kinds):
    """A copy of the project's QoS file whose participant profile declares these Fast DDS
    transports (then the project leaves them as they are: idl/dds/transport.hpp)."""
    descriptors = "".join(f"<transport_descriptor><transport_id>{k}</transport_id><type>{k}</type>"
                          f"</transport_descriptor>" for k in kinds)
    ids = "".join(f"<transport_id>{k}</transport_id>" for k in kinds)
    text = Path(qos_file).read_text()
    text, a = re.subn(r"^  <profiles>", f"  <profiles><transport_descriptors>{descriptors}</transport_descriptors>",
                      text, count=1, flags=re.M)
    text, b = re.subn(r"<name>bearingswarm</name>", f"<name>bearingswarm</name><userTransports>{ids}</userTransports>"
                      "<useBuiltinTransports>false</useBuiltinTransports>", text, count=1)
    assert a == b == 1, f"{qos_file}: no <profiles> or participant <name> to extend"
    Path(out).write_text(text)
    return out


class TestTransport:
    """A swarm on one host sends its samples over shared memory only, not over UDP as well: Fast
    DDS 2.9's own transports send each sample to a same-host peer over both (idl/dds/transport.hpp).
    Counted in a network namespace of the test's own, whose only traffic is the swarm's, with a
    LAN interface in it as a host has. (Peers that shared memory does not reach still get UDP: the
    Cyclone DDS subscriber of dds.cyclone_subscriber, on this host, reads the swarm over UDP.)"""

    SECONDS = 8             # of flight, at 200 Hz: 4 agents x 1600 steps

    @pytest.fixture(scope="class")
    def counted(self, launcher, build_dir, domain, workdir):
        d = workdir / "transport"
        d.mkdir()
        scenario = square_200hz(d / "square200.yaml")
        pair = declared_transports(build_dir / "share" / "bearingswarm" / "bearingswarm_qos.xml", d / "pair.xml",
                                   ["UDPv4", "SHM"])
        ns = NetworkNamespace(f"bsw-test-{domain}")
        found = {}
        try:
            for name, qos in (("shipped", []), ("fastdds_pair", ["--qos-file", pair])):
                before = ns.udp_datagrams_sent()
                p = run_square(launcher, f"transport_{name}", build_dir, domain, "--scenario", scenario,
                               "--clock", "real", "--duration", self.SECONDS, *qos, "--out", d / name, "--no-report",
                               prefix=ns.prefix())
                rc = p.wait(timeout=240)
                steps = sum(int(m) for i in (1, 2, 3, 4) for m in re.findall(
                    r"stopped at step (\d+)", text_of(d / name / "logs" / f"agent_{i}.log")))
                found[name] = dict(rc=rc, udp=ns.udp_datagrams_sent() - before, agent_steps=steps,
                                   summary=read_summary(d / name))
                print(f"{name}: exit {rc}, {found[name]['udp']} UDP datagrams over {steps} agent steps")
        finally:
            found["leftovers"] = stop_and_check_shared_memory(launcher, domain)
            ns.remove()
        return found

    @pytest.mark.parametrize("name", ["shipped", "fastdds_pair"])
    def test_every_agent_flew_the_whole_run_and_the_monitor_saw_it_complete(self, counted, name):
        assert counted[name]["agent_steps"] == 4 * self.SECONDS * 200
        assert counted[name]["summary"]["outcome"] == "completed"

    def test_the_shipped_transports_send_under_one_udp_datagram_per_10_agent_steps(self, counted):
        # Discovery and liveliness only: a sample sent over UDP would be 3 or more per agent step
        # (state and measurements to each neighbour, truth to the monitor).
        assert counted["shipped"]["udp"] < 0.1 * counted["shipped"]["agent_steps"]

    def test_fastdds_own_pair_sends_every_sample_over_udp_too(self, counted):
        # The control: what the shipped transports avoid, measured the same way.
        assert counted["fastdds_pair"]["udp"] > 3 * counted["fastdds_pair"]["agent_steps"]

    def test_no_process_killed_no_shared_memory_left(self, counted):
        assert_no_leftovers(counted["leftovers"])


# ------------------------------------------------------------------------------------------

REJECT_CAUSES = ("non_finite", "non_unit_quaternion", "wrong_sender", "step_outside_window", "stamp", "invalid_value")


def rejected(log_text):
    """The counts of a process's 'rejected ...' line (bsw/sample_check.hpp), by cause."""
    line = re.findall(r"^rejected (.*)$", log_text, re.M)
    assert line, "no 'rejected' line"
    return {} if line[-1] == "none" else {c: int(n) for c, n in (item.rsplit(" ", 1) for item in line[-1].split(", "))}


class TestRogueSamples:
    """A stranger publishes malformed samples (tests/rogue: NaN and infinities, quaternions of
    norm 5, wrong ids, steps near 2^64 and far in the past, stamps an hour ahead, undefined enum
    values, a negative scale) on leader agent 1's state, truth and status topics, on its
    reference topic and on the command topic, into running swarms. Every receiver (agent 1's
    neighbours, agent 1 itself, the leader process, the monitor) rejects and counts each cause and
    logs it once; nothing reaches a controller: under the simulated clock the run is the
    in-process run, bit for bit, and in real time the square passes every phase. A second process
    started for agent 2 while it flies refuses to run and says why."""

    SIM_SECONDS = 20
    RT_SECONDS = 45
    RECEIVERS = ("agent_1", "agent_2", "agent_3", "agent_4", "leader", "monitor")  # agent 1's neighbours: 2, 3, 4

    @pytest.fixture(scope="class")
    def runs(self, launcher, build_dir, domain, spare_domain, workdir):
        d = workdir / "rogue"
        d.mkdir()
        rogue = build_dir / "tests" / "rogue" / "bsw_rogue"
        found = {}
        flying = {}
        # The two swarms fly at once, on two domains: the real-time one first (at 200 Hz), then
        # the lockstep one, once the duplicate of the first has been refused.
        cases = (("real", spare_domain, square_200hz(d / "square200.yaml"), self.RT_SECONDS, 10),
                 ("sim", domain, SQUARE, self.SIM_SECONDS, 8))
        for clock, on, scenario, seconds, attack in cases:
            swarm = run_square(launcher, f"rogue_swarm_{clock}", build_dir, on, "--scenario", scenario, "--clock", clock,
                               "--duration", seconds, "--out", d / clock, "--no-report")
            # The rogue waits until it hears agent 1, then attacks; in real time from 10 s into the
            # flight (after the common start), in lockstep at once.
            r = launcher.start(f"rogue_{clock}", [rogue, "--domain", on, "--scenario", scenario, "--clock", clock,
                                                  "--qos-file", build_dir / "share" / "bearingswarm" / "bearingswarm_qos.xml",
                                                  "--target", 1, "--leader", 1, "--seconds", attack,
                                                  *(["--not-before", 10] if clock == "real" else [])])
            # A second process for agent 2, started once the first one flies: it must refuse.
            wait_until(lambda: re.search(r"^\S+ \S+ agent 2 \(leader\)", text_of(d / clock / "logs" / "agent_2.log"), re.M),
                       120, "agent 2 flying", process=swarm)
            dup = launcher.run(f"duplicate_{clock}", [build_dir / "agent" / "bsw_agent", "--id", 2, "--domain", on,
                                                      "--scenario", scenario, "--clock", clock], timeout=60)
            flying[clock] = (swarm, r)
            found[clock] = dict(out=d / clock, dup_rc=dup.returncode, dup=dup.output())
        for clock, (swarm, r) in flying.items():
            rc = swarm.wait(timeout=600)
            r.wait(timeout=60)
            print("\n".join(swarm.output().rstrip("\n").split("\n")[-9:]))
            print(r.output())
            found[clock].update(rc=rc, rogue_rc=r.returncode, rogue=r.output())
        inproc = launcher.run("rogue_inproc", [build_dir / "sim" / "bsw_simulate", SQUARE, "--duration", self.SIM_SECONDS,
                                               "--out", d / "inproc", "-q"], timeout=120)
        found["inproc"] = dict(rc=inproc.returncode, out=d / "inproc")
        killed, shm = stop_and_check_shared_memory(launcher, domain)
        found["leftovers"] = (killed, shm + shared_memory_files(spare_domain))
        return found

    @pytest.mark.parametrize("clock", ["sim", "real"])
    def test_the_rogue_attacked_every_topic(self, runs, clock):
        assert runs[clock]["rogue_rc"] == 0, runs[clock]["rogue"]
        for topic in ("state", "truth", "status", "reference", "command"):
            sent = re.search(rf"^rogue: {topic} sent (\d+)$", runs[clock]["rogue"], re.M)
            assert sent and int(sent.group(1)) >= 50, f"{topic}: {runs[clock]['rogue']}"

    @pytest.mark.parametrize("clock", ["sim", "real"])
    @pytest.mark.parametrize("process", RECEIVERS)
    def test_every_receiver_rejected_every_cause_and_logged_each_once(self, runs, clock, process):
        logs = runs[clock]["out"] / "logs"
        text = "".join(text_of(p) for p in sorted(logs.glob(f"{process}.*")))
        counts = rejected(text)
        print(f"{clock} {process}: {counts}")
        assert sorted(counts) == sorted(REJECT_CAUSES)
        first = re.findall(r"rejected a sample on \S+: (\w+) \(the first of its cause", text)
        assert sorted(first) == sorted(REJECT_CAUSES)

    @pytest.mark.parametrize("clock", ["sim", "real"])
    def test_the_run_folder_keeps_the_monitors_rejections_by_cause(self, runs, clock):
        printed = rejected(text_of(runs[clock]["out"] / "logs" / "monitor.log"))
        kept = read_summary(runs[clock]["out"])["rejected"]
        assert kept == {cause: printed.get(cause, 0) for cause in REJECT_CAUSES}
        assert min(kept.values()) > 0
        assert read_summary(runs["inproc"]["out"])["rejected"] == dict.fromkeys(REJECT_CAUSES, 0)

    # The rogue topics each lockstep receiver reads besides the command: agent 1's neighbours its
    # truth and state, the leader process its state, agent 1 its reference.
    READS = {"agent_1": ("reference",), "agent_2": ("state", "truth"), "agent_3": ("state", "truth"),
             "agent_4": ("state", "truth"), "leader": ("state",)}
    # ... and, best-effort (so not every one arrives), agent 1's status: its neighbours' and the
    # leader process's liveness of it.
    ALSO_BEST_EFFORT = {"agent_2": ("status",), "agent_3": ("status",), "agent_4": ("status",), "leader": ("status",)}

    @pytest.mark.parametrize("process", sorted(READS))
    def test_lockstep_receivers_checked_every_rogue_sample_none_lost(self, runs, process):
        # Reliable readers that keep all: every rogue sample reached the check (a keep-last reader
        # would have dropped some of a burst, and an honest one with them). The command comes on
        # top, at most one a round: its writer keeps only the newest, as an operator's does, so a
        # reader may miss one. (Which cause a sample counts under may depend on when discovery
        # matched the rogue: samples from its history arrive late, outside the step window.)
        sent = {t: int(n) for t, n in re.findall(r"^rogue: (\w+) sent (\d+)$", runs["sim"]["rogue"], re.M)}
        counts = rejected("".join(text_of(p) for p in sorted((runs["sim"]["out"] / "logs").glob(f"{process}.*"))))
        base = sum(sent[t] for t in self.READS[process])
        extra = sent["command"] + sum(sent[t] for t in self.ALSO_BEST_EFFORT.get(process, ()))
        print(f"{process}: {sum(counts.values())} rejected, {base} rogue samples on its reliable topics, at most {extra} more")
        assert base < sum(counts.values()) <= base + extra

    def test_lockstep_agents_csv_is_the_in_process_run_byte_for_byte(self, runs):
        assert runs["inproc"]["rc"] == runs["sim"]["rc"]
        assert first_difference(runs["sim"]["out"] / "agents.csv", runs["inproc"]["out"] / "agents.csv") is None

    def test_lockstep_edges_csv_is_the_in_process_run_byte_for_byte(self, runs):
        assert first_difference(runs["sim"]["out"] / "edges.csv", runs["inproc"]["out"] / "edges.csv") is None

    @pytest.mark.parametrize("clock", ["sim", "real"])
    def test_a_second_process_for_an_alive_agent_refuses_to_run_and_says_why(self, runs, clock):
        assert runs[clock]["dup_rc"] == 2, runs[clock]["dup"]
        assert re.search(r"refusing to run: agent 2 is already alive \(participant [0-9a-f.]+ on domain", runs[clock]["dup"])
        # ... and the first one heard of it and flew on (the runs above are unchanged by it).
        assert "another process claims agent 2" in text_of(runs[clock]["out"] / "logs" / "agent_2.log")

    def test_real_time_square_passes_every_phase(self, runs):
        assert runs["real"]["rc"] == 0
        final = read_summary(runs["real"]["out"])["final"]["max_bearing_error_end"]
        assert final is not None and final < 1e-2

    def test_no_process_killed_no_shared_memory_left(self, runs):
        assert_no_leftovers(runs["leftovers"])


# ------------------------------------------------------------------------------------------

class TestStaleSharedMemory:
    """A run killed whole with SIGKILL (the script too, so nothing cleans up) leaves Fast DDS's
    shared-memory files of its domain in /dev/shm; the next run on the same domain, in either
    clock, flies as if they were not there."""

    @pytest.fixture(scope="class")
    def runs(self, launcher, build_dir, domain, workdir):
        d = workdir / "stale"
        d.mkdir()
        crashed = run_square(launcher, "stale_crash", build_dir, domain, "--clock", "sim", "--duration", 100,
                             "--out", d / "crash", "--no-report")
        wait_until(lambda: "alive 4/4" in text_of(d / "crash" / "logs" / "monitor.err"), timeout=120,
                   what="the square to fly", process=crashed, interval=0.1)
        crashed.signal_group(signal.SIGKILL)
        crashed.popen.wait(timeout=30)
        wait_until(lambda: not processes_on_domain(domain), timeout=30, what="the killed run's processes to be gone")
        stale = shared_memory_files(domain)
        found = dict(stale=stale)
        for clock, scenario, seconds in (("sim", SQUARE, 5), ("real", square_200hz(d / "square200.yaml"), 8)):
            p = run_square(launcher, f"stale_next_{clock}", build_dir, domain, "--scenario", scenario, "--clock", clock,
                           "--duration", seconds, "--out", d / clock, "--no-report")
            p.wait(timeout=240)
            steps = [int(m) for i in (1, 2, 3, 4) for m in
                     re.findall(r"stopped at step (\d+)", text_of(d / clock / "logs" / f"agent_{i}.log"))]
            found[clock] = dict(summary=read_summary(d / clock), steps=steps,
                                expect=seconds * read_summary(d / clock)["resolved_scenario"]["rates"]["control_hz"])
        found["leftovers"] = stop_and_check_shared_memory(launcher, domain)
        return found

    def test_the_killed_run_left_its_shared_memory_behind(self, runs):
        assert len(runs["stale"]) >= 8, runs["stale"]

    @pytest.mark.parametrize("clock", ["sim", "real"])
    def test_the_next_run_on_the_domain_completes_with_every_agent(self, runs, clock):
        r = runs[clock]
        assert r["summary"]["outcome"] == "completed"
        assert r["steps"] == [r["expect"]] * 4

    def test_no_process_killed_no_shared_memory_left(self, runs):
        assert_no_leftovers(runs["leftovers"])


# ------------------------------------------------------------------------------------------

class TestOverload:
    """One host under load (README, "Overload"): beside two CPU hogs, the square at 200 Hz in real
    time (run_square.sh's default scheduling: SCHED_FIFO where allowed) passes every phase without
    an overload warning; the 1 kHz square with normal scheduling, with two real-time hogs above it
    for 3 s, cannot keep its deadlines, and the monitor says so plainly."""

    # The hogs: at normal priority beside the 200 Hz square, for the whole run; beside the 1 kHz
    # square under SCHED_FIFO (as root) for 3 s of its flight, which no loop at normal priority
    # keeps its deadlines through (the kernel leaves normal tasks 5 % of each second). At normal
    # priority, or at nice -19, two hogs cost the 1 kHz square anywhere from 0.9 % to 97 % of its
    # deadlines here: not a reliable overload.
    HOG = ["sh", "-c", "while :; do :; done"]

    @pytest.fixture(scope="class")
    def runs(self, launcher, build_dir, domain, workdir):
        if os.geteuid() != 0:
            pytest.skip("needs root: the overloading hogs run under SCHED_FIFO")
        d = workdir / "overload"
        d.mkdir()
        found = {}
        cases = (("held", square_200hz(d / "square200.yaml"), 45, []), ("overloaded", SQUARE, 15, ["--rt-priority", 0]))
        for name, scenario, seconds, extra in cases:
            hogs = [launcher.start(f"hog_{name}_{i}", self.HOG) for i in range(2)] if name == "held" else []
            p = run_square(launcher, f"overload_{name}", build_dir, domain, "--scenario", scenario, "--clock", "real",
                           "--duration", seconds, "--out", d / name, "--no-report", *extra)
            if name == "overloaded":
                wait_until(lambda: "alive 4/4" in text_of(d / name / "logs" / "monitor.err"), timeout=120,
                           what="the square to fly", process=p, interval=0.1)
                hogs = [launcher.start(f"hog_{name}_{i}", ["timeout", "3", "chrt", "-f", "1", *self.HOG]) for i in range(2)]
            rc = p.wait(timeout=400)
            for h in hogs:
                h.signal_group(signal.SIGKILL)
                h.popen.wait(timeout=30)
            monitor = text_of(d / name / "logs" / "monitor.log")
            print(f"{name}: exit {rc}; " + "; ".join(re.findall(r"^(missed deadlines .*|WARNING: OVERLOADED.{0,60})$", monitor, re.M)))
            found[name] = dict(rc=rc, monitor=monitor, live=text_of(d / name / "logs" / "monitor.err"), log=p.output())
        found["leftovers"] = stop_and_check_shared_memory(launcher, domain)
        return found

    def test_beside_two_hogs_the_200_hz_square_passes_every_phase(self, runs):
        assert runs["held"]["rc"] == 0, runs["held"]["monitor"]

    def test_and_no_overload_is_reported(self, runs):
        missed = re.search(r"^missed deadlines (\d+) of (\d+) agent steps", runs["held"]["monitor"], re.M)
        assert missed and int(missed.group(2)) == 4 * 45 * 200
        assert "OVERLOADED" not in runs["held"]["monitor"]

    def test_the_1_khz_square_beside_two_hogs_is_reported_overloaded_at_the_end_and_live(self, runs):
        assert re.search(r"^WARNING: OVERLOADED: agent \d+ missed [0-9.]+ % of its 1000 Hz deadlines", runs["overloaded"]["monitor"], re.M)
        assert "OVERLOADED: " in runs["overloaded"]["live"]

    def test_no_process_killed_no_shared_memory_left(self, runs):
        assert_no_leftovers(runs["leftovers"])


# ------------------------------------------------------------------------------------------

def log_time(line):
    """Seconds of the day of a log line's spdlog stamp [HH:MM:SS.mmm]."""
    h, m, s = re.match(r"^\[(\d+):(\d+):([\d.]+)\]", line).groups()
    return int(h) * 3600 + int(m) * 60 + float(s)


class TestAgentKilled:
    """An agent of the square is killed with SIGKILL in mid-flight: leader agent 1 under the
    simulated clock, follower 3 in real time (at 200 Hz; the two swarms fly at once, on two
    domains, the lockstep one started once the real-time one has its replacement). Its neighbours find it lost after kLivenessTimeout_s
    (2 s) of silence and fly on without it (each xi_i stays nonsingular over the neighbours left,
    Lemma 1), and the lockstep does not wait for it; the leader process, which paces the lockstep
    on its leader agents, finds leader 1 lost by the same rule (PeerWatch) and publishes on for
    leader 2. Once they have, a replacement process (bsw_agent --rejoin) takes its airframe from
    the record of the dead one and rejoins; the formation converges again, and the monitor reports
    the loss, its time, its edges and the step it was back. (A follower in lockstep: dds.signals.)"""

    SECONDS = 40          # the acquisition phase ends at 40 s: judged after the rejoin
    KILLED = {"sim": 1, "real": 3}
    NEIGHBOURS = {1: (2, 3, 4), 3: (1, 2, 4)}

    @pytest.fixture(params=["sim", "real"])
    def clock(self, request):
        return request.param

    @pytest.fixture(scope="class")
    def runs(self, launcher, build_dir, domain, spare_domain, workdir):
        d = workdir / "killed"
        d.mkdir()
        found = {}
        flying = {}
        domains = {"real": spare_domain, "sim": domain}
        scenarios = {"real": square_200hz(d / "square200.yaml"), "sim": SQUARE}
        for clock in ("real", "sim"):
            killed, on = self.KILLED[clock], domains[clock]
            out = d / clock
            p = run_square(launcher, f"kill_{clock}", build_dir, on, "--clock", clock, "--duration", self.SECONDS,
                           "--scenario", scenarios[clock], "--out", out, "--no-report")
            wait_until(lambda: flown(out, 3.0), timeout=120, what="the square to fly 3 s", process=p, interval=0.05)
            victim = [(pid, cmd) for pid, cmd in processes_on_domain(on)
                      if "bsw_agent" in cmd and f" --id {killed} " in f"{cmd} "]
            assert len(victim) == 1, processes_on_domain(on)
            pid, cmd = victim[0]
            argv = Path(f"/proc/{pid}/cmdline").read_bytes().rstrip(b"\0").split(b"\0")
            # A replacement while the original is alive refuses: it hears the original's status.
            early = launcher.run(f"rejoin_early_{clock}", [a.decode() for a in argv] + ["--rejoin"], timeout=60)
            os.kill(pid, signal.SIGKILL)
            killed_at = time.time()
            logs = {j: out / "logs" / f"agent_{j}.log" for j in self.NEIGHBOURS[killed]}
            wait_until(lambda: all(f"neighbour {killed} lost" in text_of(f) for f in logs.values()), timeout=60,
                       what=f"the neighbours to find agent {killed} lost", process=p)
            # The replacement, with the dead process's options and --rejoin.
            r = launcher.start(f"rejoin_{clock}", [a.decode() for a in argv] + ["--rejoin"])
            flying[clock] = (p, r)
            found[clock] = dict(out=out, killed_at=killed_at, killed=killed, neighbours=self.NEIGHBOURS[killed],
                                early_rc=early.returncode, early=early.output())
        for clock, (p, r) in flying.items():
            found[clock].update(rc=p.wait(timeout=600), rejoin_rc=r.popen.wait(timeout=120), rejoin=r.output(),
                                log=p.output())
        killed, shm = stop_and_check_shared_memory(launcher, domain)
        found["leftovers"] = (killed, shm + shared_memory_files(spare_domain))
        return found

    def neighbour_lines(self, run, j):
        text = text_of(run["out"] / "logs" / f"agent_{j}.log")
        lost = re.findall(rf"^.*neighbour {run['killed']} lost at step (\d+).*$", text, re.M)
        back = re.findall(rf"^.*neighbour {run['killed']} is back at step (\d+).*$", text, re.M)
        return text, lost, back

    def test_every_neighbour_found_it_lost_within_the_liveness_timeout(self, runs, clock):
        run = runs[clock]
        for j in run["neighbours"]:
            text, lost, _ = self.neighbour_lines(run, j)
            line = re.search(rf"^.*neighbour {run['killed']} lost at step .*$", text, re.M).group(0)
            # Both stamps are this host's wall clock (the log's local time, to the millisecond).
            t = time.localtime(run["killed_at"])
            of_day = t.tm_hour * 3600 + t.tm_min * 60 + t.tm_sec + run["killed_at"] % 1.0
            delay = (log_time(line) - of_day) % 86400
            print(f"{clock}: agent {j} found agent {run['killed']} lost {delay:.3f} s after the kill: {line}")
            assert len(lost) == 1
            # The liveness timeout is 2 s. Measured 2.00-2.01 s alone; once 3.68 s in a full-suite
            # run on a slow host, the lockstep swarm sharing 2 cores with this test's real-time one.
            assert 2.0 - 0.05 <= delay <= 2.0 + 2.5

    def test_a_replacement_started_while_the_original_lives_refuses(self, runs, clock):
        run = runs[clock]
        assert run["early_rc"] == 2, run["early"]
        assert f"refusing to run: agent {run['killed']} is already alive" in run["early"]

    def test_the_replacement_rejoined_from_the_dead_ones_airframe_and_every_neighbour_took_it_back(self, runs, clock):
        run = runs[clock]
        assert run["rejoin_rc"] == 0, run["rejoin"]
        assert re.search(r"replacing a lost process: its airframe was last recorded at step \d+", run["rejoin"])
        if clock == "sim":
            assert re.search(r"rejoining the lockstep at step \d+", run["rejoin"])
        for j in run["neighbours"]:
            _, lost, back = self.neighbour_lines(run, j)
            assert len(back) == 1 and int(back[0]) > int(lost[0]), (j, lost, back)

    def test_in_lockstep_the_others_flew_degraded_exactly_while_it_was_gone_and_nobody_held(self, runs):
        # Its last data reached the links at the step they found it lost; they used it for
        # max_age_periods (5) more steps (the stale rule), then ran (22) and (34) over the rest.
        run = runs["sim"]
        for j in run["neighbours"]:
            text, lost, back = self.neighbour_lines(run, j)
            degraded, held = map(int, re.search(r"^steps degraded (\d+) held (\d+)$", text, re.M).groups())
            print(f"agent {j}: lost at step {lost[0]}, back at {back[0]}: {degraded} steps degraded, {held} held")
            assert held == 0
            assert int(back[0]) - int(lost[0]) - 6 <= degraded <= int(back[0]) - int(lost[0])

    def test_the_monitor_reports_the_loss_its_time_its_edges_and_its_return(self, runs, clock):
        run = runs[clock]
        assert run["rc"] == 4, run["log"]
        summary = read_summary(run["out"])
        assert summary["outcome"] == "lost"
        [loss] = summary["losses"]
        edges = [sorted((run["killed"], j)) for j in run["neighbours"]]
        assert (loss["agent"], loss["reason"], loss["edges"]) == (run["killed"], "silent", edges)
        assert loss["step_back"] is not None and loss["step_back"] > loss["step"]
        names = " ".join(f"{a}-{b}" for a, b in edges)
        assert re.search(rf"agent {run['killed']} missing from t = [\d.]+ s \(step \d+, silent\), back at step \d+; its edges {names} "
                         r"were not judged meanwhile", text_of(run["out"] / "logs" / "monitor.log"))
        # The run folder shows the gap: no row of the agent between the loss and its return.
        hz = summary["rates"]["control_hz"]
        csv = (run["out"] / "agents.csv").read_text().splitlines()[1:]
        times = sorted(float(r.split(",")[0]) for r in csv if r.split(",")[1] == str(run["killed"]))
        gap = [t for t in times if loss["step"] / hz <= t < loss["step_back"] / hz]
        assert gap == [] and times[0] == 0.0 and times[-1] == self.SECONDS

    # The bound on the bearing error at 40 s, every edge judged: the acquisition phase's own
    # threshold under the simulated clock; in real time five times the run's final threshold, for
    # a 2-core host that also runs the test (quiet: 2e-4 to 5e-4; with another test beside it,
    # 1e-2 and 4.8e-2).
    BOUND = {"sim": None, "real": 5e-2}

    def test_the_formation_converged_again_after_the_rejoin(self, runs, clock):
        summary = read_summary(runs[clock]["out"])
        final = summary["final"]
        print(f"{clock}: final bearing error {final['max_bearing_error_end']:.3g}, edges unjudged {final['edges_unjudged']}")
        assert final["edges_unjudged"] == 0
        bound = self.BOUND[clock] or summary["phases"][0]["threshold_bearing_error"]
        assert final["max_bearing_error_end"] < bound

    def test_no_process_killed_no_shared_memory_left(self, runs):
        assert_no_leftovers(runs["leftovers"])

    def test_in_lockstep_the_leader_process_found_leader_1_lost_published_on_and_took_it_back(self, runs):
        text = text_of(runs["sim"]["out"] / "logs" / "leader.log")
        lost = re.findall(r"leader agent 1 lost at step (\d+): nothing heard for [\d.]+ s; publishing on for the others", text)
        back = re.findall(r"leader agent 1 is back at step (\d+)", text)
        print(f"leader process: lost at step {lost}, back at step {back}")
        assert len(lost) == 1 and len(back) == 1 and int(back[0]) > int(lost[0])
        assert "leader agent 2 lost" not in text  # it waited for its neighbour, and said so on its status

    def test_in_lockstep_no_leader_agent_flew_a_decelerated_reference(self, runs):
        # The references never stopped for the leader agent left, nor for the replacement.
        for j in (2,):
            text = text_of(runs["sim"]["out"] / "logs" / f"agent_{j}.log")
            assert re.search(r"^steps on a decelerated reference 0$", text, re.M), text[-2000:]
        assert re.search(r"^steps on a decelerated reference 0$", runs["sim"]["rejoin"], re.M)
        # The leader process waits with the stalled lockstep; a stall longer than the 2 s liveness
        # timeout (once on a slow host, above) lets the monitor judge it lost for a moment: then it
        # must have heard references again.
        monitor = text_of(runs["sim"]["out"] / "logs" / "monitor.log")
        if "the leader process is lost" in monitor:
            assert monitor.index("references again") > monitor.index("the leader process is lost"), monitor[-2000:]


# ------------------------------------------------------------------------------------------

class TestHostStalled:
    """Under the simulated clock, follower 3 is killed with SIGKILL and, half a second later,
    every other process of the swarm (agents, leader process, monitor) is stopped with SIGSTOP for
    3 s and continued: the whole host stalled (a loaded CI host starving the lockstep swarm did
    this once, and the swarm went silent for good). Each agent finds that it did not run for the
    liveness timeout, listens for its neighbours, and, hearing nobody ahead, flies on; its status
    keeps saying it is alive while it listens, so nobody takes a stalled neighbour for lost. Only
    agent 3 is lost, found so by every neighbour and by the monitor; the three others (two leaders
    and follower 4, whose bearings to them determine it) fly the run to its end in formation.
    (A leader killed without a replacement would leave one leader: no scale, Section 3.)"""

    SECONDS = 30
    KILLED = 3
    NEIGHBOURS = (1, 2, 4)

    @pytest.fixture(scope="class")
    def run(self, launcher, build_dir, domain, workdir):
        out = workdir / "stalled"
        p = run_square(launcher, "host_stalled", build_dir, domain, "--clock", "sim", "--duration", self.SECONDS,
                       "--out", out, "--no-report")
        wait_until(lambda: flown(out, 3.0), timeout=120, what="the square to fly 3 s", process=p, interval=0.05)
        on_domain = processes_on_domain(domain)
        [victim] = [pid for pid, cmd in on_domain if "bsw_agent" in cmd and f" --id {self.KILLED} " in f"{cmd} "]
        rest = [pid for pid, cmd in on_domain if pid != victim and re.search(r"bsw_(agent|leader|monitor) ", f"{cmd} ")]
        assert len(rest) == 5, on_domain
        os.kill(victim, signal.SIGKILL)
        time.sleep(0.5)
        for pid in rest:
            os.kill(pid, signal.SIGSTOP)
        try:
            time.sleep(3.0)
        finally:
            for pid in rest:
                os.kill(pid, signal.SIGCONT)
        found = dict(rc=p.wait(timeout=600), out=out, log=p.output())
        found["leftovers"] = stop_and_check_shared_memory(launcher, domain)
        return found

    def test_every_neighbour_found_itself_stalled_then_flew_on(self, run):
        for j in self.NEIGHBOURS:
            text = text_of(run["out"] / "logs" / f"agent_{j}.log")
            stalled = re.findall(r"this process did not run for ([\d.]+) s at step \d+; its neighbours are not ahead", text)
            print(f"agent {j}: did not run for {stalled} s")
            assert len(stalled) == 1 and 2.0 <= float(stalled[0]) <= 3.0
            assert "left behind at step" not in text
            assert re.search(r"^left behind 0$", text, re.M)

    def test_only_agent_3_was_lost_by_its_neighbours_and_the_monitor_nobody_else(self, run):
        for j in self.NEIGHBOURS:
            text = text_of(run["out"] / "logs" / f"agent_{j}.log")
            assert re.search(rf"^neighbours lost {self.KILLED} lost at step \d+$", text, re.M), \
                re.findall(r"^neighbours lost .*$", text, re.M)
            assert "the leader process is lost" not in text
        assert "lost at step" not in text_of(run["out"] / "logs" / "leader.log")
        summary = read_summary(run["out"])
        assert run["rc"] == 4, run["log"]
        assert summary["outcome"] == "lost"
        assert [(l["agent"], l["reason"], l["step_back"]) for l in summary["losses"]] == [(self.KILLED, "silent", None)]

    def test_the_three_others_flew_the_run_to_its_end_in_formation(self, run):
        summary = read_summary(run["out"])
        final = summary["final"]
        print(f"final: {final}")
        assert final["t_end"] == self.SECONDS
        assert final["max_bearing_error_end"] is not None and final["max_bearing_error_end"] < 1e-2
        rows = (run["out"] / "agents.csv").read_text().splitlines()[1:]
        at_end = sorted(int(r.split(",")[1]) for r in rows if float(r.split(",")[0]) == self.SECONDS)
        assert at_end == list(self.NEIGHBOURS)

    def test_no_process_killed_no_shared_memory_left(self, run):
        assert_no_leftovers(run["leftovers"])


# ------------------------------------------------------------------------------------------

class TestLeaderProcessKilled:
    """The leader process is killed with SIGKILL in mid-flight, in real time. The leader agents
    find it lost (their references go stale after 5 periods already; lost after 2 s) and fly their
    last reference, decelerated to hover (reference.hpp, decelerated); the followers keep the
    formation on them, and the swarm comes to rest in formation. Under the simulated clock the
    same loss is flown by TestLeaderProcessRestarted, up to its restart."""

    SECONDS = 20

    @pytest.fixture(scope="class")
    def runs(self, launcher, build_dir, domain, workdir):
        d = workdir / "leader_killed"
        d.mkdir()
        found = {}
        for clock in ("real",):
            out = d / clock
            p = run_square(launcher, f"leader_kill_{clock}", build_dir, domain, "--clock", clock, "--duration", self.SECONDS,
                           "--out", out, "--no-report")
            wait_until(lambda: flown(out, 2.0), timeout=120, what="the square to fly 2 s", process=p, interval=0.05)
            leader = [pid for pid, cmd in processes_on_domain(domain) if "bsw_leader" in cmd]
            assert len(leader) == 1, processes_on_domain(domain)
            os.kill(leader[0], signal.SIGKILL)
            rc = p.wait(timeout=600)
            found[clock] = dict(rc=rc, out=out, log=p.output(), pid=leader[0])
        found["leftovers"] = stop_and_check_shared_memory(launcher, domain)
        return found

    @pytest.mark.parametrize("clock", ["real"])
    def test_each_leader_agent_found_it_lost_once_and_flew_its_last_reference_to_hover(self, runs, clock):
        held = []
        for j in (1, 2):
            text = text_of(runs[clock]["out"] / "logs" / f"agent_{j}.log")
            assert len(re.findall(r"the leader process is lost; decelerating to hover on the last reference", text)) == 1
            held.append(int(re.search(r"^steps on a decelerated reference (\d+)$", text, re.M).group(1)))
        print(f"{clock}: steps on a decelerated reference {held}")
        assert min(held) > 0.5 * self.SECONDS * 1000

    @pytest.mark.parametrize("clock", ["real"])
    def test_the_monitor_and_the_script_say_so(self, runs, clock):
        run = runs[clock]
        monitor = text_of(run["out"] / "logs" / "monitor.log") + text_of(run["out"] / "logs" / "monitor.err")
        assert "the leader process is lost; the leader agents decelerate to hover" in monitor
        assert f"leader process (pid {run['pid']}) died of signal 9 (KILL)" in run["log"]

    @pytest.mark.parametrize("clock", ["real"])
    def test_the_swarm_came_to_rest_in_formation_with_every_agent(self, runs, clock):
        summary = read_summary(runs[clock]["out"])
        assert (summary["outcome"], summary["losses"]) == ("completed", [])
        rows = (runs[clock]["out"] / "agents.csv").read_text().splitlines()
        header = rows[0].split(",")
        last = [dict(zip(header, r.split(","))) for r in rows[1:] if float(r.split(",")[0]) == self.SECONDS]
        speeds = [math.hypot(float(r["vx"]), float(r["vy"]), float(r["vz"])) for r in last]
        final = summary["final"]["max_bearing_error_end"]
        print(f"{clock}: speeds at the end {[f'{v:.4f}' for v in speeds]}, final bearing error {final:.3g}")
        assert len(last) == 4 and max(speeds) < 0.02
        assert final < 0.05  # from 0.56 at the start: the formation kept converging on the held leaders

    def test_no_process_killed_no_shared_memory_left(self, runs):
        assert_no_leftovers(runs["leftovers"])


# ------------------------------------------------------------------------------------------

class TestLeaderProcessRestarted:
    """The leader process is killed with SIGKILL in mid-flight and, once the leader agents have
    found it lost and decelerated, restarted from its schedule record (bsw_leader --restart), under
    the simulated clock (1 kHz) and in real time (200 Hz; the two swarms at once, on two domains).
    It holds the swarm where the decelerated references came to rest until the operator resumes
    (bsw_command resume), then the schedule goes on: no jump at the restart, none at the resume,
    and the run completes with every agent. An earlier RESUME, whose bsw_command still lingers and
    so sends it to the restarted process too, was taken by the lost one: the restarted process
    ignores it (its record says so) and holds on."""

    SECONDS = 40
    LEADERS = (1, 2)
    HOLD = 10.0   # seconds of flight between the restart and the resume

    @pytest.fixture(params=["sim", "real"])
    def clock(self, request):
        return request.param

    def fly(self, launcher, build_dir, on, clock, scenario, out):
        """One swarm's flight, its leader process killed, restarted and resumed."""
        command = build_dir / "leader" / "bsw_command"
        p = run_square(launcher, f"leader_restart_{clock}", build_dir, on, "--clock", clock, "--scenario", scenario,
                       "--duration", self.SECONDS, "--out", out, "--no-report")
        wait_until(lambda: flown(out, 3.0), timeout=120, what="the square to fly 3 s", process=p, interval=0.05)
        early = launcher.start(f"resume_early_{clock}", [command, "resume", "--domain", on, "--seq", 1, "--readers", 5,
                                                         "--wait", 30, "--linger", 600])
        wait_until(lambda: "resume sent" in early.output(), timeout=60, what="the early RESUME to be sent", process=early)
        wait_until(lambda: "command resume (sequence 1)" in text_of(out / "logs" / "leader.log"), timeout=30,
                   what="the leader process to take the early RESUME", process=p)
        [pid] = [pid for pid, cmd in processes_on_domain(on) if "bsw_leader" in cmd]
        argv = [a.decode() for a in Path(f"/proc/{pid}/cmdline").read_bytes().rstrip(b"\0").split(b"\0")]
        os.kill(pid, signal.SIGKILL)
        logs = [out / "logs" / f"agent_{j}.log" for j in self.LEADERS]
        wait_until(lambda: all("the leader process is lost" in text_of(f) for f in logs), timeout=60,
                   what="the leader agents to find the leader process lost", process=p)
        hz = float(re.search(r"^rates: \{control_hz: (\d+)", scenario.read_text(), re.M).group(1))
        # Restarted once the swarm has flown on 1.5 s beyond the step it found the loss at (in
        # lockstep, that of the last reference): beyond the 1 s step window of its receivers
        # around the newest reference they had (sample_check.hpp), as after any restart by hand.
        lost = int(re.search(r"at step (\d+): the leader process is lost", text_of(logs[0])).group(1))
        wait_until(lambda: flown(out, lost / hz + 1.5), timeout=60, what="the swarm to fly on 1.5 s", process=p)
        r = launcher.start(f"leader_restarted_{clock}", argv + ["--restart"])
        wait_until(lambda: all("references again" in text_of(f) for f in logs), timeout=60,
                   what="the leader agents to have references again", process=r)
        k0 = int(re.search(r"restarting at step (\d+)", r.output()).group(1))
        # Held for 10 s of flight, then resumed (at once: the step is the one the swarm is at).
        wait_until(lambda: flown(out, k0 / hz + self.HOLD), timeout=120, what="the hold", process=p)
        resume = launcher.run(f"resume_{clock}", [command, "resume", "--domain", on, "--readers", 5, "--wait", 30],
                              timeout=90)
        rc = p.wait(timeout=600)
        rrc = r.popen.wait(timeout=60)
        early.signal(signal.SIGINT)
        early_rc = early.popen.wait(timeout=30)
        print(f"{clock}: " + " / ".join(p.output().rstrip("\n").split("\n")[-3:]))
        return dict(rc=rc, out=out, k0=k0, hz=hz, restarted=r.output(), restart_rc=rrc, resume=resume, log=p.output(),
                    early_rc=early_rc)

    @pytest.fixture(scope="class")
    def runs(self, launcher, build_dir, domain, spare_domain, workdir):
        d = workdir / "leader_restarted"
        d.mkdir()
        cases = {"real": (spare_domain, square_200hz(d / "square200.yaml")), "sim": (domain, SQUARE)}
        with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
            flights = {clock: pool.submit(self.fly, launcher, build_dir, on, clock, scenario, d / clock)
                       for clock, (on, scenario) in cases.items()}
            found = {clock: f.result() for clock, f in flights.items()}
        killed, shm = stop_and_check_shared_memory(launcher, domain)
        found["leftovers"] = (killed, shm + shared_memory_files(spare_domain))
        return found

    @pytest.fixture
    def run(self, runs, clock):
        return runs[clock]

    @pytest.fixture
    def flight(self, run):
        return read_run(run["out"])

    @staticmethod
    def speeds(flight, t0, t1):
        """The largest speed of any agent at each sample in [t0, t1) [m/s]."""
        a = flight.agents
        v = np.sqrt(a.values["vx"] ** 2 + a.values["vy"] ** 2 + a.values["vz"] ** 2)
        rows = (a.times >= t0) & (a.times < t1)
        return np.nanmax(v[rows], axis=1)

    def test_the_restarted_process_held_from_its_record_then_resumed_and_ended_cleanly(self, run):
        assert run["restart_rc"] == 0, run["restarted"]
        assert re.search(r"restarting at step \d+ \(the leader agents' newest step \d+\) from the schedule record of step \d+: "
                         r"schedule step \d+ \+ 1 s of deceleration, holding until an operator resumes", run["restarted"])
        assert run["resume"].returncode == 0, run["resume"].output()
        assert re.search(r"leader process: command resume \(sequence \d+\) for step 0", run["restarted"])

    def test_the_lingering_earlier_resume_reached_the_restarted_process_which_ignored_it(self, run):
        assert re.search(r"leader process: command resume \(sequence 1\) ignored: the lost leader process took it "
                         r"\(its record: sequence 1\)", run["restarted"]), run["restarted"]
        assert "command resume (sequence 1) for step" not in run["restarted"]
        assert run["early_rc"] == 130

    def test_each_leader_agent_found_it_lost_once_and_both_decelerated_from_the_same_step(self, run, clock):
        held = []
        for j in self.LEADERS:
            text = text_of(run["out"] / "logs" / f"agent_{j}.log")
            assert len(re.findall(r"the leader process is lost; decelerating to hover on the last reference", text)) == 1
            held.append(int(re.search(r"^steps on a decelerated reference (\d+)$", text, re.M).group(1)))
        print(f"{clock}: steps on a decelerated reference {held}")
        assert min(held) > 0
        # Lockstep: lost at the same step, back at the same, the formation as one. Real time: each
        # on its own clock, within 0.25 s of each other (75 ms in one run).
        assert abs(held[0] - held[1]) <= (0 if clock == "sim" else 0.25 * run["hz"])

    def test_the_monitor_and_the_script_said_it_was_lost(self, run):
        monitor = text_of(run["out"] / "logs" / "monitor.log") + text_of(run["out"] / "logs" / "monitor.err")
        assert "the leader process is lost; the leader agents decelerate to hover" in monitor
        assert re.search(r"leader process \(pid \d+\) died of signal 9 \(KILL\)", run["log"])

    def test_the_monitor_took_the_restarted_process_references_rejecting_none(self, run):
        # In lockstep they start far beyond the newest reference it had (the swarm flew on).
        monitor = text_of(run["out"] / "logs" / "monitor.log")
        assert re.search(r"monitor: references again \(step \d+\)", monitor)
        assert re.search(r"^rejected none$", monitor, re.M), re.findall(r"^rejected .*$", monitor, re.M)

    def test_each_leader_agent_took_the_references_of_the_restarted_process_again(self, run):
        # Once the leader agents found the leader process lost, their lockstep no longer waits for
        # a reference: they take the restarted process's back from the first one that has arrived
        # by the time they reach its step (a few steps after it starts: it publishes at most
        # --window steps ahead of them).
        for j in self.LEADERS:
            text = text_of(run["out"] / "logs" / f"agent_{j}.log")
            again = [int(k) for k in re.findall(r"references again at step (\d+)", text)]
            print(f"leader agent {j}: references again at step {again} (the restart's first step {run['k0']})")
            assert len(again) == 1 and run["k0"] <= again[0] < run["k0"] + run["hz"]

    def test_the_swarm_held_still_then_flew_the_schedule_on(self, run, flight):
        t0 = run["k0"] / run["hz"]
        held = self.speeds(flight, t0 + self.HOLD - 2.0, t0 + self.HOLD)
        after = self.speeds(flight, self.SECONDS - 5.0, self.SECONDS + 0.01)
        print(f"restart at {t0:.2f} s: speeds while held up to {held.max():.4f} m/s; at the end {after.min():.3f} to "
              f"{after.max():.3f} m/s")
        assert held.max() < 0.05
        assert after.min() > 0.4

    def test_no_jump_at_the_restart_or_at_the_resume(self, run, flight):
        # The schedule's base speed is 0.5 m/s: a reference that jumped would drive the agents
        # well beyond it.
        t0 = run["k0"] / run["hz"]
        speeds = self.speeds(flight, t0, self.SECONDS + 0.01)
        top = speeds.max()
        print(f"the largest speed from the restart on: {top:.3f} m/s, at {t0 + 0.01 * speeds.argmax():.2f} s")
        assert top < 0.6

    def test_the_run_completed_with_every_agent_in_formation(self, run, clock):
        summary = read_summary(run["out"])
        assert (summary["outcome"], summary["losses"]) == ("completed", [])
        print(f"{clock}: final bearing error {summary['final']['max_bearing_error_end']:.3g}")
        assert summary["final"]["max_bearing_error_end"] < 1e-2

    def test_no_process_killed_no_shared_memory_left(self, runs):
        assert_no_leftovers(runs["leftovers"])
