"""Third-party Fast DDS participants beside a running swarm, on loopback (CTest
dds.third_party_participant and dds.discovery_server, one class per case, each on its own DDS
domain given by --domain).

Fast DDS 2.9 crashes a participant that receives the TypeObject of a struct holding a sequence of
structs (eProsima/Fast-DDS#3296); the swarm must announce no such TypeObject (idl/dds/participant.cpp,
announces_type_object). The third party is tests/probe (bsw_probe_participant): a plain Fast DDS
participant with default QoS that prints what discovery told it,
    probe: participants P writers W readers R typeobjects T types_discovered D
then a line `typeobject on TOPIC` per writer topic that came with a complete TypeObject.

Every case runs its processes in its class fixture, under deadlines, stops every process it
started (the Discovery Server too, with the SIGINT it needs; also on failure), checks that none
left Fast DDS shared memory behind on its domain, and then removes what a crashed participant
left there."""
import os
import re
import signal
import subprocess

import pytest

from harness import (assert_no_leftovers, flying, read_summary, remove_shared_memory, run_square, square_200hz,
                     status_lines, stop_and_check_shared_memory, text_of, udp_port_bound, wait_until)

# The square's writers: the state, measurements, truth and status of each of its 4 agents, the
# reference of each of its 2 leaders, the monitor's summary.
WRITERS = 4 * 4 + 2 + 1
# The writers whose discovery data carries a TypeObject: all but the 4 agents' measurements.
TYPED_WRITERS = WRITERS - 4
# The types a listener is told of: every type but Measurements (the command topic has no writer).
TYPES_DISCOVERED = 6


class Join:
    """One join of the probe: its exit status (-N: killed by signal N) and what it printed."""

    def __init__(self, rc, output):
        self.rc, self.output = rc, output
        m = re.search(r"^probe: (.*)$", output, re.M)
        words = m.group(1).split() if m else []
        self.counts = {k: int(v) for k, v in zip(words[::2], words[1::2])}
        self.typed_topics = re.findall(r"^typeobject on (\S+)$", output, re.M)

    def field(self, name):
        return self.counts.get(name)

    def crashed(self):
        return self.rc < 0

    def found_every_writer(self):
        return self.rc == 0 and self.field("writers") == WRITERS

    def typed_as_announced(self):
        """Given the TypeObjects of the 15 writers but Measurements', and told of 6 types."""
        return (self.field("typeobjects") == TYPED_WRITERS and self.field("types_discovered") == TYPES_DISCOVERED
                and not any(t.endswith("/measurements") for t in self.typed_topics))

    def __repr__(self):
        first = self.output.split("\n", 1)[0]
        return f"exit {self.rc}: {first}"


def join(launcher, name, build_dir, domain, *options, env=None):
    """Runs the probe once on the domain until it has seen the square's writers (at most 30 s of
    listening, SIGKILL after 60 s: a hung participant counts as a crash)."""
    p = launcher.start(name, [build_dir / "tests" / "probe" / "bsw_probe_participant", "--domain", domain,
                              "--seconds", 30, "--expect-writers", WRITERS, *options], env=env)
    try:
        rc = p.popen.wait(timeout=60)
    except subprocess.TimeoutExpired:
        p.signal_group(signal.SIGKILL)
        rc = p.popen.wait(timeout=10)
    return Join(rc, p.output())


def stop_server(server, timeout=30):
    """Stops the Discovery Server the one way it stops cleanly, SIGINT: its exit status, None if
    it still runs after timeout seconds (the launcher then kills it)."""
    server.signal(signal.SIGINT)
    try:
        return server.popen.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        return None


def first_line(pattern, path):
    """The first line of the file that matches pattern, '' if none does."""
    m = re.search(pattern, text_of(path), re.M)
    return m.group(0) if m else ""


# ------------------------------------------------------------------------------------------

class TestThirdPartyParticipant:
    """A plain Fast DDS participant joins a real-time square BSW_JOINS times (default 10) with a
    listener only, and as many times with the project's types registered (as an application built
    on idl/bearingswarm.idl would): it never crashes, it discovers every writer each time, the
    TypeObjects it is given are those of every type but Measurements, and the swarm keeps flying."""

    MODES = {"listener": [], "types_registered": ["--register-types"]}

    @pytest.fixture(scope="class")
    def joined(self, launcher, build_dir, domain, workdir):
        d = workdir / "third_party"
        d.mkdir()
        joins = int(os.environ.get("BSW_JOINS", "10"))
        try:
            # The real-time square at 200 Hz for an hour: the joins end it, not its duration.
            square = run_square(launcher, "square", build_dir, domain, "--scenario", square_200hz(d / "square200.yaml"),
                                "--clock", "real", "--duration", 3600, "--out", d / "run", "--no-report")
            monitor_err = d / "run" / "logs" / "monitor.err"
            wait_until(lambda: flying(monitor_err), timeout=120, what="the monitor to see 4/4 agents alive",
                       process=square, interval=0.2)
            results = {}
            for mode, flags in self.MODES.items():
                results[mode] = [join(launcher, f"probe_{mode}_{i}", build_dir, domain, *flags)
                                 for i in range(1, joins + 1)]
                crashed = sum(j.crashed() for j in results[mode])
                short = sum(not j.found_every_writer() for j in results[mode])
                print(f"  {mode}: {crashed} of {joins} joins crashed, {short} did not discover all {WRITERS} writers")
                for i, j in enumerate(results[mode], 1):
                    if j.rc != 0:
                        print(f"  join {mode} {i}: {j}")
            print("  last listener join:\n    " + results["listener"][-1].output.rstrip("\n").replace("\n", "\n    "))
            still_running = square.running()
            last_status = (status_lines(monitor_err) or [""])[-1]
            print(f"  {last_status}")
            # run_square.sh stops its processes on SIGTERM, as on Ctrl-C (exit 130).
            square.signal(signal.SIGTERM)
            try:
                rc = square.popen.wait(timeout=30)
            except subprocess.TimeoutExpired:
                rc = None                       # still running: killed below, and the last test fails
            print(f"  run_square.sh stopped with exit {rc}")
            return dict(joins=joins, results=results, still_running=still_running, last_status=last_status,
                        leftovers=stop_and_check_shared_memory(launcher, domain))
        finally:
            launcher.stop_all()
            remove_shared_memory(domain)

    @pytest.mark.parametrize("mode", list(MODES))
    def test_a_plain_participant_never_crashed(self, joined, mode):
        crashed = [(i, j) for i, j in enumerate(joined["results"][mode], 1) if j.crashed()]
        assert len(joined["results"][mode]) == joined["joins"]
        assert crashed == [], f"{len(crashed)}/{joined['joins']} joins crashed"

    @pytest.mark.parametrize("mode", list(MODES))
    def test_it_discovered_all_19_writers_every_time(self, joined, mode):
        short = [(i, j) for i, j in enumerate(joined["results"][mode], 1) if not j.found_every_writer()]
        assert WRITERS == 19
        assert short == [], f"{joined['joins'] - len(short)}/{joined['joins']} joins discovered all {WRITERS} writers"

    def test_every_join_was_given_the_typeobjects_of_15_writers_measurements_excepted_and_told_of_6_types(self, joined):
        # A listener only: the TypeObjects announced are those of the 15 writers' topics other than
        # the 4 agents' measurements, and the types it is told of are the 6 types but Measurements.
        assert (TYPED_WRITERS, TYPES_DISCOVERED) == (15, 6)
        wrong = [(i, j.counts, [t for t in j.typed_topics if t.endswith("/measurements")])
                 for i, j in enumerate(joined["results"]["listener"], 1) if not j.typed_as_announced()]
        assert wrong == [], f"{joined['joins'] - len(wrong)}/{joined['joins']} joins as announced"

    def test_the_swarm_kept_flying_still_running_the_monitor_sees_4_of_4_alive(self, joined):
        assert joined["still_running"], "run_square.sh had ended before the last join"
        assert "alive 4/4" in joined["last_status"], joined["last_status"]

    def test_no_process_killed_no_shared_memory_left(self, joined):
        assert_no_leftovers(joined["leftovers"])


# ------------------------------------------------------------------------------------------

class TestDiscoveryServer:
    """The square flies through a Discovery Server started as docs/deployment.md says: the server
    survives, the agents hear each other through it, a plain participant that discovers through
    the same server only (a SUPER_CLIENT) is told of every writer, and the server stops cleanly
    on SIGINT (it handles no other signal)."""

    DURATION = 30           # at 20 s the bearing error of the acquisition is still 9.9e-3 (bound 1e-2)
    CONTROL_HZ = 200

    @pytest.fixture(scope="class")
    def served(self, launcher, build_dir, domain, workdir):
        d = workdir / "discovery_server"
        d.mkdir()
        port = 11811 + domain           # a port of this test's own
        server = None
        try:
            # The server exactly as docs/deployment.md starts it.
            server = launcher.start("server", ["fast-discovery-server", "-i", 0, "-l", "127.0.0.1", "-p", port])
            wait_until(lambda: udp_port_bound(server.pid, port), timeout=30,
                       what=f"the Discovery Server to listen on 127.0.0.1:{port}", process=server)
            server_listening = server.running() and udp_port_bound(server.pid, port)
            env = {"ROS_DISCOVERY_SERVER": f"127.0.0.1:{port}"}
            out = d / "ds"
            square = run_square(launcher, "square", build_dir, domain, "--scenario", square_200hz(d / "square200.yaml"),
                                "--clock", "real", "--duration", self.DURATION, "--out", out, "--no-report", env=env)
            # A tool joins mid-flight through the same server only (no multicast discovery), as a
            # SUPER_CLIENT: a CLIENT (ROS_DISCOVERY_SERVER) is told only of the participants it
            # shares a topic with, none for a tool without endpoints.
            # (A square that ends before, as a failing one does, is judged by the tests below.)
            wait_until(lambda: flying(out / "logs" / "monitor.err", t_min=2.0) or not square.running(), timeout=120,
                       what="the square to fly 2 s with 4/4 agents alive", interval=0.2)
            probe = join(launcher, "probe", build_dir, domain, "--super-client", f"127.0.0.1:{port}", env=env) \
                if square.running() else None
            rc = square.wait(timeout=300)
            print("\n".join(square.output().rstrip("\n").split("\n")[-9:]))
            print(probe.output if probe else "the square ended before the probe could join")
            server_survived = server.running()
            server_rc = stop_server(server)
            received = {i: first_line(r"^received .*$", out / "logs" / f"agent_{i}.log") for i in (1, 2, 3, 4)}
            return dict(port=port, server_listening=server_listening, server_survived=server_survived, rc=rc,
                        out=out, probe=probe, received=received, server_rc=server_rc, server_log=server.output(),
                        leftovers=stop_and_check_shared_memory(launcher, domain))
        finally:
            if server is not None and server.running():
                stop_server(server)                 # before stop_all's SIGTERM, which kills it
            launcher.stop_all()
            remove_shared_memory(domain)

    def test_the_discovery_server_runs_on_127_0_0_1_and_its_port(self, served):
        assert served["server_listening"], f"nothing listens on 127.0.0.1:{served['port']}"

    def test_the_discovery_server_is_still_running_after_the_flight(self, served):
        assert served["server_survived"]

    def test_the_square_through_the_discovery_server_passes_its_phases(self, served):
        assert served["rc"] == 0

    def test_its_summary_says_every_phase_passed_and_the_run_completed(self, served):
        summary = read_summary(served["out"])
        assert summary["pass"] is True and summary["outcome"] == "completed"

    def test_the_monitor_logged_every_control_step(self, served):
        steps = read_summary(served["out"])["run"]["control_steps"]
        print(f"control steps {steps}")
        assert steps > 0
        assert steps == self.DURATION * self.CONTROL_HZ

    @pytest.mark.parametrize("agent", [1, 2, 3, 4])
    def test_the_agent_heard_its_3_neighbours_through_the_server(self, served, agent):
        # Each agent of the square has the 3 others as neighbours, and heard every one of them.
        line = served["received"][agent]
        heard = sorted(int(k) for k, n in re.findall(r"(\d+): (\d+)", line) if int(n) > 0)
        assert heard == sorted({1, 2, 3, 4} - {agent}), line

    def test_a_super_client_of_the_server_discovered_all_19_writers_and_survived(self, served):
        probe = served["probe"]
        assert probe is not None, "the square had ended before it was flying: no probe joined"
        assert probe.rc == 0 and probe.field("writers") == WRITERS == 19, probe

    def test_the_server_shut_down_cleanly_on_sigint(self, served):
        assert served["server_rc"] == 0 and "Server shut down" in served["server_log"], served["server_log"][-500:]

    def test_no_process_killed_no_shared_memory_left(self, served):
        assert_no_leftovers(served["leftovers"])
