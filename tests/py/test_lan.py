"""The swarm on a LAN of network namespaces (scripts/run_lan.sh; CTest dds.lan_*): one host per
UAV and a ground station, UDP only on each host's LAN interface, in both discovery modes. Each
case builds its LAN under a name of its own (l<domain>), flies, and checks that the script left
no namespace, link or process behind. They need root and network namespaces, and skip saying so
where those are not allowed."""
import os
import re
import shutil
import signal
import subprocess
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from harness import (RUN_LAN, SOURCE_DIR, SQUARE, bswlaunch, assert_no_leftovers, first_difference, read_summary, shared_memory_files,
                     processes_on_domain, remove_shared_memory, square_200hz, stop_and_check_shared_memory, text_of,
                     wait_until)

NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def require_lan(server=False):
    """Skips, with the reason, where this machine cannot build the LAN."""
    if os.geteuid() != 0:
        pytest.skip("needs root: run_lan.sh makes network namespaces, veth links and a bridge")
    if shutil.which("ip") is None:
        pytest.skip("needs iproute2 (scripts/setup.sh installs it)")
    probe = f"bswprobe{os.getpid() % 100000}"
    made = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True, timeout=30)
    if made.returncode != 0:
        pytest.skip(f"network namespaces are not allowed here: {made.stderr.strip()}")
    subprocess.run(["ip", "netns", "del", probe], capture_output=True, timeout=30)
    if server and shutil.which("nft") is None:
        pytest.skip("needs nftables to block multicast (scripts/setup.sh installs it)")


def lan_leftovers(name):
    """Namespaces and links named after the LAN `name` (the launcher's netns.leftovers)."""
    return bswlaunch.netns.leftovers(name)


def lan_traffic(out):
    """OUT/logs/lan.txt as {host: {eth0_tx, eth0_rx, eth1_tx, eth1_rx, multicast_dropped, loss_out,
    loss_in, overflow}} (None where the run had no such rule)."""
    rows = {}
    for line in text_of(Path(out) / "logs" / "lan.txt").splitlines():
        host, _addr, *counts = line.split()
        rows[host] = dict(zip(("eth0_tx", "eth0_rx", "eth1_tx", "eth1_rx"), map(int, counts[:4])),
                          **{k: None if v == "-" else int(v) for k, v in zip(("multicast_dropped", "loss_out", "loss_in", "overflow"), counts[4:])})
    return rows


def run_lan(launcher, name, build_dir, domain, *args, lan=None, script=False):
    """The flight on the namespace LAN named `lan` (default l<domain>), started in the background
    through the launcher's API (bswlaunch.command("lan", ...); `script`: by the user's entry
    point scripts/run_lan.sh itself)."""
    args = ["--name", lan or f"l{domain}", "--domain", domain, "--no-build", *args]
    return launcher.start(name, [RUN_LAN, *args] if script else bswlaunch.command("lan", *args),
                          env={"BUILD_DIR": str(build_dir)})


def square200_in(workdir, name):
    """A fresh folder workdir/name and the 200 Hz square in it (the real-time runs' scenario)."""
    d = workdir / name
    d.mkdir()
    return d, square_200hz(d / "square200.yaml")


def agent_steps(out, ids=(1, 2, 3, 4)):
    return sum(int(m) for i in ids for m in re.findall(r"stopped at step (\d+)", text_of(Path(out) / "logs" / f"agent_{i}.log")))


def assert_udp_only(qos, address):
    """A host's QoS file: one UDPv4 transport bound to its LAN address, the built-in ones off."""
    root = ET.parse(qos).getroot()
    descriptors = root.findall("f:profiles/f:transport_descriptors/f:transport_descriptor", NS)
    assert [(d.findtext("f:type", namespaces=NS), [a.text for a in d.findall("f:interfaceWhiteList/f:address", NS)])
            for d in descriptors] == [("UDPv4", [address])]
    rtps = root.find("f:profiles/f:participant[@profile_name='bsw.participant']/f:rtps", NS)
    assert rtps.findtext("f:useBuiltinTransports", namespaces=NS) == "false"
    assert [t.text for t in rtps.findall("f:userTransports/f:transport_id", NS)] == ["bsw_lan_udp"]


class TestLanLockstep:
    """The square under the simulated clock on the LAN, simple discovery by multicast: it equals
    the in-process run byte for byte, every sample crossed the bridge over UDP (no shared memory
    between hosts: none was even created), and the second interface carried nothing."""

    SECONDS = 20

    @pytest.fixture(scope="class")
    def runs(self, launcher, build_dir, domain, workdir):
        require_lan()
        d = workdir / "lan_lockstep"
        p = run_lan(launcher, "lan_lockstep", build_dir, domain, "--clock", "sim", "--duration", self.SECONDS,
                    "--out", d / "lan", "--no-report", script=True)
        # While it flies, no participant has a shared-memory port on the domain.
        wait_until(lambda: (d / "lan" / "agents.csv").exists() and (d / "lan" / "agents.csv").stat().st_size > 2000,
                   120, "the LAN run's first samples", process=p)
        shm_in_flight = shared_memory_files(domain)
        rc = p.wait(timeout=300)
        print("\n".join(p.output().rstrip("\n").split("\n")[-12:]))
        inproc = launcher.run("lan_inproc", [build_dir / "sim" / "bsw_simulate", SQUARE, "--duration", self.SECONDS,
                                             "--out", d / "inproc", "-q"], timeout=120)
        return dict(rc=rc, rc_in=inproc.returncode, dir=d, shm=shm_in_flight, leftovers=stop_and_check_shared_memory(launcher, domain),
                    lan=lan_leftovers(f"l{domain}"))

    def test_both_runs_end_alike(self, runs):
        assert runs["rc"] == runs["rc_in"] == 1  # 20 s is short of the square's final threshold, both ways

    def test_agents_and_edges_csv_are_identical_byte_for_byte(self, runs):
        for f in ("agents.csv", "edges.csv"):
            assert first_difference(runs["dir"] / "lan" / f, runs["dir"] / "inproc" / f) is None, f

    def test_each_host_loads_a_udp_only_qos_file_on_its_lan_address(self, runs):
        qos = runs["dir"] / "lan" / "logs" / "lan_qos"
        for host, address in (("g", "10.213.0.1"), ("u1", "10.213.0.2"), ("u4", "10.213.0.5")):
            assert_udp_only(qos / f"{host}.xml", address)

    def test_no_shared_memory_between_hosts_and_every_sample_on_the_bridge(self, runs):
        assert runs["shm"] == []
        traffic = lan_traffic(runs["dir"] / "lan")
        assert sorted(traffic) == ["g", "u1", "u2", "u3", "u4"]
        steps = self.SECONDS * 1000
        assert agent_steps(runs["dir"] / "lan") == 4 * steps
        for host in ("u1", "u2", "u3", "u4"):
            # Each step: its state and truth to 3 neighbours and the monitor, its measurements to
            # the monitor; reliable delivery packs some into one datagram, but never all.
            assert traffic[host]["eth0_tx"] > 3 * steps, (host, traffic[host])
        # The ground station receives every agent's truth, state and measurements (the monitor).
        assert traffic["g"]["eth0_rx"] > 4 * steps

    def test_the_second_interface_carried_nothing(self, runs):
        for host, t in lan_traffic(runs["dir"] / "lan").items():
            assert (t["eth1_tx"], t["eth1_rx"]) == (0, 0), host

    def test_nothing_left(self, runs):
        assert runs["lan"] == ([], [])
        assert_no_leftovers(runs["leftovers"])


class TestLanDiscoveryServer:
    """The square with a Discovery Server in the ground namespace and every multicast datagram
    dropped by nftables on every host: in real time it passes its phases (the final threshold at
    30 s), and under the simulated clock it still equals the in-process run byte for byte. No UDP
    datagram went to a multicast address, and the server outlived the swarm."""

    SECONDS = 30

    @pytest.fixture(scope="class")
    def runs(self, launcher, build_dir, domain, workdir):
        require_lan(server=True)
        d, scenario = square200_in(workdir, "lan_server")
        found = {}
        p = run_lan(launcher, "lan_server_real", build_dir, domain, "--discovery", "server", "--scenario", scenario,
                    "--clock", "real", "--duration", self.SECONDS, "--out", d / "real", "--no-report")
        found["rc_real"] = p.wait(timeout=300)
        print("\n".join(p.output().rstrip("\n").split("\n")[-14:]))
        p = run_lan(launcher, "lan_server_sim", build_dir, domain, "--discovery", "server", "--clock", "sim",
                    "--duration", 10, "--out", d / "sim", "--no-report")
        found["rc_sim"] = p.wait(timeout=300)
        inproc = launcher.run("lan_server_inproc", [build_dir / "sim" / "bsw_simulate", SQUARE, "--duration", 10,
                                                    "--out", d / "inproc", "-q"], timeout=120)
        found.update(rc_in=inproc.returncode, dir=d, leftovers=stop_and_check_shared_memory(launcher, domain),
                     lan=lan_leftovers(f"l{domain}"))
        return found

    def test_real_time_passes_every_phase_reached(self, runs):
        assert runs["rc_real"] == 0
        s = read_summary(runs["dir"] / "real")
        assert s["outcome"] == "completed"
        assert s["final"]["max_bearing_error_end"] < 1e-2

    def test_lockstep_equals_the_in_process_run(self, runs):
        assert runs["rc_sim"] == runs["rc_in"]
        for f in ("agents.csv", "edges.csv"):
            assert first_difference(runs["dir"] / "sim" / f, runs["dir"] / "inproc" / f) is None, f

    def test_every_participant_is_a_client_of_the_server_and_no_multicast_went_out(self, runs):
        for run in ("real", "sim"):
            qos = runs["dir"] / run / "logs" / "lan_qos" / "u2.xml"
            assert_udp_only(qos, "10.213.0.3")
            discovery = ET.parse(qos).getroot().find(
                "f:profiles/f:participant[@profile_name='bsw.participant']/f:rtps/f:builtin/f:discovery_config", NS)
            assert discovery.findtext("f:discoveryProtocol", namespaces=NS) == "CLIENT"
            assert [a.text for a in discovery.iter(f"{{{NS['f']}}}address")] == ["10.213.0.1"]
            traffic = lan_traffic(runs["dir"] / run)
            for host, t in traffic.items():
                assert t["multicast_dropped"] == 0, (run, host)
                assert (t["eth1_tx"], t["eth1_rx"]) == (0, 0), (run, host)
            assert "Server is running" in text_of(runs["dir"] / run / "logs" / "discovery_server.log")

    def test_nothing_left(self, runs):
        assert runs["lan"] == ([], [])
        assert_no_leftovers(runs["leftovers"])


class TestLanInterrupted:
    """SIGINT to run_lan.sh in mid-flight: the run stops cleanly (exit 130, a run folder that says
    interrupted) and the LAN is gone: no namespace, no link, no process."""

    @pytest.fixture(scope="class")
    def run(self, launcher, build_dir, domain, workdir):
        require_lan(server=True)
        d = workdir / "lan_int"
        p = run_lan(launcher, "lan_int", build_dir, domain, "--discovery", "server", "--clock", "sim", "--duration", 200,
                    "--out", d, "--no-report")
        wait_until(lambda: (d / "agents.csv").exists() and (d / "agents.csv").stat().st_size > 2000, 120,
                   "the LAN run's first samples", process=p)
        spaces_in_flight = lan_leftovers(f"l{domain}")
        p.signal(signal.SIGINT)
        rc = p.wait(timeout=120)
        return dict(rc=rc, dir=d, in_flight=spaces_in_flight, lan=lan_leftovers(f"l{domain}"),
                    leftovers=stop_and_check_shared_memory(launcher, domain))

    def test_it_stopped_with_130_and_a_run_folder_that_says_interrupted(self, run):
        assert run["rc"] == 130
        assert read_summary(run["dir"])["outcome"] == "interrupted"

    def test_the_lan_was_there_and_is_gone(self, run):
        spaces, links = run["in_flight"]
        assert len(spaces) == 5 and len(links) == 2 + 2 * 5   # two bridges, two veths per host
        assert run["lan"] == ([], [])
        assert_no_leftovers(run["leftovers"])


class TestLanLoss:
    """Random UDP loss on every UAV host, in real time: 5 % and 20 % of the datagrams each host
    sends and of those it receives are dropped (nftables), two LANs flown at once, the whole
    square at 200 Hz. It still passes every phase: the bound on its errors is the square's own
    thresholds, 1e-3 at the end of each phase and 1e-2 at the end of the rotation and of the run
    (measured at 20 %: 5.3e-5 at 40 s, 1.8e-3 at 210 s). Discovery's lost datagrams are resent
    once a second, so run_lan.sh starts the flight P/2 s later under --loss P (at 20 %, with the
    4 s start of a lossless LAN, the monitor once missed an agent for the flight's first 1.1 s)."""

    @pytest.fixture(scope="class")
    def runs(self, launcher, build_dir, domain, workdir):
        require_lan()
        d, scenario = square200_in(workdir, "lan_loss")
        procs = {loss: run_lan(launcher, f"lan_loss_{loss}", build_dir, domain, "--scenario", scenario, "--clock", "real",
                               "--loss", loss, "--out", d / f"loss{loss}", "--no-report", lan=f"l{domain}x{loss}")
                 for loss in (5, 20)}
        found = {loss: p.wait(timeout=600) for loss, p in procs.items()}
        for loss, p in procs.items():
            print(f"loss {loss} %:\n" + "\n".join(p.output().rstrip("\n").split("\n")[-14:]))
        # (The two LANs share nothing, so they can share the domain.)
        found.update(dir=d, leftovers=stop_and_check_shared_memory(launcher, domain),
                     lan=[lan_leftovers(f"l{domain}x{loss}") for loss in (5, 20)])
        return found

    @pytest.mark.parametrize("loss", [5, 20])
    def test_the_square_passes_every_phase(self, runs, loss):
        assert runs[loss] == 0
        s = read_summary(runs["dir"] / f"loss{loss}")
        assert s["outcome"] == "completed"
        assert all(p["pass"] for p in s["phases"]), s["phases"]
        assert s["final"]["max_bearing_error_end"] < 1e-2

    @pytest.mark.parametrize("loss", [5, 20])
    def test_the_monitor_matched_every_agent_before_the_start(self, runs, loss):
        log = text_of(runs["dir"] / f"loss{loss}" / "logs" / "monitor.log")
        took = re.findall(r"every agent's truth writer matched: discovery took ([0-9.]+) s", log)
        assert len(took) == 1 and "at the common start" not in log, log[-2000:]

    @pytest.mark.parametrize("loss", [5, 20])
    def test_the_hosts_really_lost_that_share(self, runs, loss):
        for host, t in lan_traffic(runs["dir"] / f"loss{loss}").items():
            if host == "g":
                assert t["loss_out"] is None
                continue
            out = t["loss_out"] / (t["loss_out"] + t["eth0_tx"])   # of the datagrams it sent
            inn = t["loss_in"] / t["eth0_rx"]                       # of those that reached it
            assert abs(out - loss / 100) < 0.01 and abs(inn - loss / 100) < 0.01, (host, out, inn)

    def test_nothing_left(self, runs):
        assert runs["lan"] == [([], []), ([], [])]
        assert_no_leftovers(runs["leftovers"])


def events(out):
    """OUT/logs/lan_events.txt as {(host, "down"|"up"): seconds into the flight}."""
    found = {}
    for line in text_of(Path(out) / "logs" / "lan_events.txt").splitlines():
        host, what, t = line.split()
        found[(host, what)] = float(t)
    return found


class TestLanCuts:
    """Links cut and restored, in real time (the square at 200 Hz, 70 s): UAV 3's LAN interface
    down at 15 s for 5 s, then the ground station's at 40 s for 5 s. UAV 3's neighbours and the
    monitor find it lost about the liveness timeout (2 s) after the cut, it finds them lost, and
    it rejoins and reconverges once its link is back. Cut off the ground station, the leader agents
    fly their last reference down to hover (the safe behaviour of a lost leader process) and take
    the schedule up again when it is back; the monitor, which hears nobody meanwhile, waits for
    the swarm instead of ending the run, and logs it again."""

    SECONDS = 70

    @pytest.fixture(scope="class")
    def run(self, launcher, build_dir, domain, workdir):
        require_lan()
        d, scenario = square200_in(workdir, "lan_cuts")
        p = run_lan(launcher, "lan_cuts", build_dir, domain, "--scenario", scenario, "--clock", "real", "--duration", self.SECONDS,
                    "--cut", "u3:15:5", "--cut", "g:40:5", "--out", d / "run", "--no-report")
        rc = p.wait(timeout=300)
        print("\n".join(p.output().rstrip("\n").split("\n")[-16:]))
        return dict(rc=rc, out=d / "run", leftovers=stop_and_check_shared_memory(launcher, domain), lan=lan_leftovers(f"l{domain}"))

    def test_both_cuts_happened_on_time(self, run):
        e = events(run["out"])
        assert abs(e[("u3", "down")] - 15.0) < 0.2 and abs(e[("u3", "up")] - 20.0) < 0.3
        assert abs(e[("g", "down")] - 40.0) < 0.2 and abs(e[("g", "up")] - 45.0) < 0.3

    def test_uav3s_neighbours_found_it_lost_and_back(self, run):
        hz = 200
        for j in (1, 2, 4):
            log = text_of(run["out"] / "logs" / f"agent_{j}.log")
            lost = int(re.search(r"neighbour 3 lost at step (\d+)", log).group(1)) / hz
            back = int(re.search(r"neighbour 3 is back at step (\d+)", log).group(1)) / hz
            assert 16.5 < lost < 18.0, (j, lost)   # the cut at 15 s, plus the liveness timeout
            assert 19.5 < back < 24.0, (j, back)   # measured 16.98 s and 20.0 s
        own = text_of(run["out"] / "logs" / "agent_3.log")
        assert all(f"neighbour {j} lost at step" in own and f"neighbour {j} is back at step" in own for j in (1, 2, 4))

    def test_the_leader_agents_held_on_their_last_reference_and_resumed(self, run):
        for j in (1, 2):
            held = int(re.search(r"steps on a decelerated reference (\d+)", text_of(run["out"] / "logs" / f"agent_{j}.log")).group(1))
            assert 150 < held < 1100, (j, held)   # measured 997: the 5 s of the cut at 200 Hz

    def test_the_monitor_saw_both_outages_and_the_end(self, run):
        assert run["rc"] == 4   # agents missing from samples: lost, said plainly
        s = read_summary(run["out"])
        assert s["outcome"] == "lost"
        by_agent = {}
        for loss in s["losses"]:
            by_agent.setdefault(loss["agent"], []).append((loss["t"], loss["step_back"]))
        assert sorted(by_agent) == [1, 2, 3, 4]
        # UAV 3 twice (its own cut, and the ground's), the others once (the ground's); each came
        # back, and the last sample is the run's end.
        assert [round(t) for t, _ in by_agent[3]] == [15, 40]
        assert all([round(t) for t, _ in by_agent[a]] == [40] for a in (1, 2, 4))
        for agent, gaps in by_agent.items():
            for t, back in gaps:
                assert back is not None and t < back / 200 < t + 10, (agent, gaps)
        rows = (run["out"] / "agents.csv").read_text().splitlines()
        assert float(rows[-1].split(",")[0]) == self.SECONDS

    def test_the_ground_took_in_the_burst_of_its_return(self, run):
        # run_lan.sh makes the other hosts forget a cut host's hardware address, so they queue
        # what they send it and deliver the queue when it is back: the monitor gets agents' truths
        # of before the link came up (a CI run, before the flush made it certain: 168 steps' worth
        # from one agent). With the default 208 KiB socket buffer the burst overflowed the ground
        # station's socket (313 datagrams dropped, a second gap of 0.3 s for one agent, measured);
        # its 4 MiB buffer takes it all.
        up = events(run["out"])[("g", "up")]
        backs = [loss["step_back"] / 200 for loss in read_summary(run["out"])["losses"] if round(loss["t"]) == 40]
        assert len(backs) == 4 and min(backs) < up - 0.2, (backs, up)
        assert {h: t["overflow"] for h, t in lan_traffic(run["out"]).items()} == {h: 0 for h in ("g", "u1", "u2", "u3", "u4")}

    def test_the_formation_reconverged(self, run):
        s = read_summary(run["out"])
        assert s["final"]["max_bearing_error_end"] < 1e-2

    def test_nothing_left(self, run):
        assert run["lan"] == ([], [])
        assert_no_leftovers(run["leftovers"])


def third_party_profile(host_qos, identity_profile=None):
    """A Fast DDS profile file whose default participant profile has the host's LAN transport
    (from its QoS file) and, given an identity's fastdds_profile.xml, that identity's properties."""
    text = Path(host_qos).read_text()
    transports = re.search(r"<transport_descriptors>.*?</transport_descriptors>", text, re.S).group(0)
    properties = "\n".join(re.findall(r"<property>.*?</property>", Path(identity_profile).read_text())) if identity_profile else ""
    if properties:
        properties = f"<propertiesPolicy><properties>{properties}</properties></propertiesPolicy>"
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    {transports}
    <participant profile_name="third_party" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>bsw_lan_udp</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        {properties}
      </rtps>
    </participant>
  </profiles>
</dds>
"""


class TestLanSecurity:
    """DDS-Security on the LAN, in real time: two LANs fly the 200 Hz square one after the other,
    one secured (scripts/make_credentials.sh, --secure) and one open, and the same stranger tries
    both from the ground station. On the open LAN a participant with no identity discovers the
    swarm's writers, reads its samples and lands it with one LAND command (the attempt can
    succeed: the test can fail). On the secured LAN the same participant discovers no endpoint and
    reads nothing, its LAND reaches no reader and the square flies on and passes; a participant
    holding agent 3's identity, on agent 3's host, is refused a writer of the command, of leader
    1's reference and of agent 4's state, while its own status writer is created and matched; and
    a third-party subscriber (a plain Fast DDS participant given the monitor's identity by an XML
    profile) reads every topic of the swarm. Every agent must hear each neighbour: Fast DDS 2.9's
    silent pairs (README, "Credentials") are mended before the start, or this fails naming the
    pair."""

    SECONDS = 30
    TOPICS = 19   # 4 agents x (state, measurements, truth, status), 2 references, the summary

    @pytest.fixture(scope="class")
    def runs(self, launcher, build_dir, domain, workdir):
        from test_security import make_credentials
        require_lan()
        d, scenario = square200_in(workdir, "lan_security")
        creds = d / "creds"
        made = make_credentials(build_dir, scenario, creds)
        assert made.returncode == 0, made.stderr
        lans = {"secured": f"l{domain}s", "open": f"l{domain}o"}
        probe = build_dir / "tests" / "probe" / "bsw_probe_participant"
        command = build_dir / "leader" / "bsw_command"

        flights = {}

        def fly(kind, seconds):
            p = flights[kind] = run_lan(launcher, f"lan_{kind}", build_dir, domain, "--scenario", scenario, "--clock", "real", "--duration", seconds,
                        "--out", d / kind, "--no-report", *(["--secure", creds] if kind == "secured" else []), lan=lans[kind])
            wait_until(lambda: len(text_of(d / kind / "agents.csv").splitlines()) > 200, 180, f"the {kind} square flying", process=p)
            return p

        def on(kind, host, name, argv, identity=None):
            # As a third party on that host would: its default profile (FASTRTPS_DEFAULT_PROFILES_FILE)
            # on the host's LAN address only, like the swarm's processes there (Fast DDS would
            # otherwise reach a participant of its own host at 127.0.0.1, where they do not
            # listen), with the identity's properties when it holds one.
            profile = d / f"{kind}_{name}_profile.xml"
            profile.write_text(third_party_profile(d / kind / "logs" / "lan_qos" / f"{host}.xml",
                                                   creds / identity / "fastdds_profile.xml" if identity else None))
            return launcher.start(f"{kind}_{name}", ["ip", "netns", "exec", f"{lans[kind]}-{host}", *argv],
                                  env={"FASTRTPS_DEFAULT_PROFILES_FILE": str(profile)})

        def land(kind):
            # The operator's tool on the ground station, with the ground station's QoS file.
            return launcher.run(f"{kind}_land", ["ip", "netns", "exec", f"{lans[kind]}-g", command, "land", "--domain", domain,
                                                 "--wait", 6, "--readers", 5, "--qos-file", d / kind / "logs" / "lan_qos" / "g.xml"],
                                timeout=30)

        # One LAN after the other: a LAN torn down beside a real-time flight stalls its loops (100 ms).
        found = {"dir": d}
        p = fly("secured", self.SECONDS)
        started = {"stranger": on("secured", "g", "stranger", [probe, "--domain", domain, "--seconds", 8, "--read-all"]),
                   "agent3": on("secured", "u3", "agent3", [probe, "--domain", domain, "--seconds", 8,
                                                            "--try-write", "bsw/v1/swarm/command",
                                                            "--try-write", "bsw/v1/leader/1/reference",
                                                            "--try-write", "bsw/v1/agent/4/state",
                                                            "--try-write", "bsw/v1/agent/3/status"], identity="agent3"),
                   "monitor": on("secured", "g", "monitor", [probe, "--domain", domain, "--seconds", 8, "--read-all"],
                                 identity="monitor")}
        for name, q in started.items():
            q.wait(timeout=60)
            found["secured", name] = q
        # A third party meets Fast DDS 2.9's silent pairs as the swarm's processes do (README,
        # "Credentials"): in one run of the suite the monitor-identity probe never matched agent 1 (15 topics of
        # 19 in 8 s). It then does what they do, a participant made anew: once.
        if self.probe(found["secured", "monitor"])["topics_read"] < self.TOPICS:
            found["secured", "monitor_first"] = found["secured", "monitor"]
            q = on("secured", "g", "monitor_again", [probe, "--domain", domain, "--seconds", 8, "--read-all"], identity="monitor")
            q.wait(timeout=60)
            found["secured", "monitor"] = q
        found["secured", "land"] = land("secured")
        found["secured"] = p.wait(timeout=300)
        p = fly("open", 30)
        found["open", "stranger"] = on("open", "g", "stranger", [probe, "--domain", domain, "--seconds", 8, "--read-all"])
        found["open", "stranger"].wait(timeout=60)
        found["open", "land"] = land("open")
        found["open"] = p.wait(timeout=300)
        for kind, q in flights.items():
            print(f"{kind}:\n" + "\n".join(q.output().rstrip("\n").split("\n")[-12:]))
        found.update(leftovers=stop_and_check_shared_memory(launcher, domain), lan=[lan_leftovers(lan) for lan in lans.values()])
        return found

    @staticmethod
    def probe(p):
        m = re.search(r"^probe: (.*)$", p.output(), re.M)
        assert m, p.output()
        fields = m.group(1).split()
        return {k: int(v) for k, v in zip(fields[::2], fields[1::2])}

    def test_on_the_open_lan_a_stranger_reads_and_lands_the_swarm(self, runs):
        seen = self.probe(runs["open", "stranger"])
        assert seen["writers"] >= self.TOPICS and seen["topics_read"] >= self.TOPICS - 2 and seen["samples"] > 100, seen
        assert runs["open", "land"].returncode == 0 and "to 5 readers\n" in runs["open", "land"].output()   # all acknowledged
        assert runs["open"] == 5 and read_summary(runs["dir"] / "open")["outcome"] == "landed"

    def test_on_the_secured_lan_a_stranger_discovers_and_reads_nothing(self, runs):
        seen = self.probe(runs["secured", "stranger"])
        # It sees the participants' announcements, which DDS-Security sends in the clear so that
        # peers can authenticate each other; no endpoint, no sample.
        assert (seen["writers"], seen["readers"], seen["topics_read"], seen["samples"]) == (0, 0, 0, 0), seen

    @staticmethod
    def silent_pairs(runs):
        """The pairs of neighbours that never heard each other in the secured run, and each
        agent's received counts."""
        counts = {}
        for i in (1, 2, 3, 4):
            line = re.search(r"^received \{(.*)\}", text_of(runs["dir"] / "secured" / "logs" / f"agent_{i}.log"), re.M)
            counts[i] = {int(j): int(n) for j, n in (item.split(": ") for item in line.group(1).split(", "))}
        return sorted({tuple(sorted((i, j))) for i, c in counts.items() for j, n in c.items() if n == 0}), counts

    def test_on_the_secured_lan_a_strangers_land_reaches_nobody(self, runs):
        land = runs["secured", "land"]
        # It matched no reader and exits 1; once in five runs here it did not exit within its
        # minute (killed; cause not found) and printed nothing: either way no agent saw a LAND.
        assert (land.returncode == 1 and "to 0 readers" in land.output()) or (land.returncode == -9 and "sent" not in land.output()), \
            (land.returncode, land.output())
        assert read_summary(runs["dir"] / "secured")["outcome"] != "landed"
        assert runs["secured"] == 0
        s = read_summary(runs["dir"] / "secured")
        # 30 s: inside the acquisition phase (0-40 s), judged by the run's final threshold
        assert s["outcome"] == "completed" and s["final"]["pass"] is True, s["final"]
        assert s["final"]["max_bearing_error_end"] < 1e-2

    def test_on_the_secured_lan_every_agent_heard_every_neighbour(self, runs):
        silent, counts = self.silent_pairs(runs)
        # A silent pair that the processes did not mend before the start (README, "Credentials").
        assert not silent, f"the pairs {silent} never completed the security handshake"

        for i, c in counts.items():
            # state and truth each step from each of its 3 neighbours: 2 x 6000, most of them
            assert sorted(c) == sorted({1, 2, 3, 4} - {i}) and all(n > 9000 for n in c.values()), (i, c)

    def test_agent_3s_identity_writes_only_agent_3s_topics(self, runs):
        out = runs["secured", "agent3"].output()
        for t in ("bsw/v1/swarm/command", "bsw/v1/leader/1/reference", "bsw/v1/agent/4/state"):
            assert f"write {t} refused" in out, t
            assert "topic not found in allow rule" in out   # Fast DDS's access control said why
        # Its own status: created, and matched by its three neighbours and the monitor (and the
        # monitor-identity probe, when it has matched it by then).
        matched = re.search(r"^write bsw/v1/agent/3/status matched (\d+)$", out, re.M)
        assert matched and int(matched.group(1)) >= 4, out[-500:]

    def test_the_monitors_identity_reads_every_topic(self, runs):
        # (the second participant's, when the first had a silent pair: the fixture says why)
        if ("secured", "monitor_first") in runs:
            print("the first monitor-identity probe: " + re.search(r"^probe: .*$", runs["secured", "monitor_first"].output(), re.M).group(0))
        out = runs["secured", "monitor"].output()
        seen = self.probe(runs["secured", "monitor"])
        assert seen["topics_read"] == self.TOPICS, out
        read = dict(re.findall(r"^read (\S+) (\d+)$", out, re.M))
        assert sorted(read) == sorted([f"bsw/v1/agent/{i}/{k}" for i in range(1, 5) for k in ("state", "measurements", "status")] +
                                      [f"bsw/v1/sim/agent/{i}/truth" for i in range(1, 5)] +
                                      ["bsw/v1/leader/1/reference", "bsw/v1/leader/2/reference", "bsw/v1/monitor/summary"])

    def test_nothing_left(self, runs):
        assert runs["lan"] == [([], []), ([], [])]
        assert_no_leftovers(runs["leftovers"])


# ------------------------------------------------------------------------------------------

DEPLOYMENT = SOURCE_DIR / "docs" / "deployment-example.md"
# What the namespace LAN cannot run of the example: the build (CTest built first; two builds in
# one folder would relink what other cases run) and the copy to the UAVs (the namespaces share
# this machine's file system, so every host has the install tree already).
NOT_RUN = {("g", "build"), ("g", "copy")}


def deployment_blocks():
    """The example's blocks, {(host, step): text}, each marked `<!-- deploy: HOST STEP -->`."""
    found = re.findall(r"^<!-- deploy: (\S+) ?(\S*) -->\n```\w*\n(.*?)^```$", DEPLOYMENT.read_text(), re.M | re.S)
    blocks = {(host, step): text for host, step, text in found}
    assert len(blocks) == len(found), "a deploy marker is repeated"
    return blocks


class TestDeploymentExample:
    """docs/deployment-example.md as written, on the namespace LAN: the ground station g at
    10.213.0.1 and UAVs u1, u2 at .2 and .3 (bswlaunch.Lan, multicast discovery), each block run
    by bash in its host's namespace with the folders of this test for SRC, BUILD_DIR, BSW, RUN and
    LOGS: the install, the hosts' QoS files, the common start T computed once on g and given to
    both UAVs, the agents on u1 and u2, the leader process and the monitor on g. pair.yaml passes
    every phase, over UDP on the LAN only, and the port example is the executables' rule."""

    @pytest.fixture(scope="class")
    def flown(self, launcher, build_dir, domain, workdir):
        require_lan()
        blocks = deployment_blocks()
        assert {k for k in blocks if k[0] != "ports-output"} - NOT_RUN == \
            {("g", "install"), ("g", "qos"), ("g", "start"), ("g", "fly"), ("u1", "fly"), ("u2", "fly")}
        d = workdir / "deployment"
        env = {"SRC": str(SOURCE_DIR), "BUILD_DIR": str(build_dir), "BSW": str(d / "opt"), "RUN": str(d / "run"),
               "LOGS": str(d / "logs")}
        name = f"d{domain}"
        found = {"blocks": blocks}
        # The doc's domain is 7, not this case's: shared-memory files that an earlier run on it
        # left behind (a process killed) are not this run's, and would read as its leftovers.
        assert not processes_on_domain(7), f"processes already on the doc's domain 7: {processes_on_domain(7)}"
        remove_shared_memory(7)
        with bswlaunch.Lan(name, ["g", "u1", "u2"]) as lan:
            def on(host, step, **extra):
                return launcher.start(f"deploy_{host}_{step}", [*lan.prefix(host), "bash", "-c", blocks[host, step]],
                                      env={**env, **extra})
            for step in ("install", "qos"):
                p = on("g", step)
                assert p.wait(timeout=300) == 0, p.tail()
            p = on("g", "start")
            assert p.wait(timeout=60) == 0, p.tail()
            t = re.search(r"^common start: T=(\S+)$", p.output(), re.M).group(1)
            found["T"], found["launched"] = float(t), time.time()
            flights = {host: on(host, "fly", T=t) for host in ("u1", "u2", "g")}
            for host, f in flights.items():
                f.wait(timeout=300)
            found["flights"] = {host: f.output() for host, f in flights.items()}
            found["udp_sent"] = {host: lan.udp_counter(host, "OutDatagrams") for host in lan.hosts}
            found["ports"] = subprocess.run(bswlaunch.command("ports", "--domain", 7), capture_output=True, text=True,
                                            timeout=60, env={**os.environ, "BUILD_DIR": str(build_dir)}).stdout
        found.update(dir=d, lan=lan_leftovers(name), leftovers=stop_and_check_shared_memory(launcher, 7))
        return found

    def test_t_was_computed_once_on_the_ground_station_with_time_to_start(self, flown):
        # The UAVs were given the ground station's T: their blocks require it (T=${T:?...}).
        assert flown["T"] - flown["launched"] > 20
        for host in ("u1", "u2"):
            assert "${T:?" in flown["blocks"][host, "fly"]

    def test_every_process_ended_well_and_every_phase_passed(self, flown):
        g = flown["flights"]["g"]
        assert "run outcome: exit 0 " in g, g[-3000:]
        assert "agent 1: exit 0" in flown["flights"]["u1"] and "agent 2: exit 0" in flown["flights"]["u2"]
        summary = read_summary(flown["dir"] / "run")
        assert summary["outcome"] == "completed" and summary["pass"] is True
        assert [p["pass"] for p in summary["phases"]] == [True, True]

    def test_the_hosts_spoke_over_the_lan_with_their_own_qos_files(self, flown):
        assert all(n > 1000 for n in flown["udp_sent"].values()), flown["udp_sent"]
        for host, address in (("g", "10.213.0.1"), ("u1", "10.213.0.2"), ("u2", "10.213.0.3")):
            assert_udp_only(flown["dir"] / "opt" / "share" / "bearingswarm" / f"qos-{host}.xml", address)

    def test_the_port_example_is_the_executables_rule(self, flown):
        assert flown["blocks"]["ports-output", ""] == flown["ports"]

    def test_nothing_left(self, flown):
        assert flown["lan"] == ([], [])
        assert_no_leftovers(flown["leftovers"])

    def test_the_namespace_api_removes_a_lan_that_failed_half_made(self, monkeypatch, domain):
        # The LAN API behind run_lan.sh and this example: a step that fails midway (here the
        # twelfth command, once the bridges and the ground station's namespace are made) leaves
        # nothing behind.
        require_lan()
        real, calls = bswlaunch.netns._run, []

        def failing(argv, stdin=None):
            calls.append(argv)
            if len(calls) == 12:
                raise bswlaunch.LanError("injected failure")
            return real(argv, stdin)
        monkeypatch.setattr(bswlaunch.netns, "_run", failing)
        name = f"f{domain}"
        with pytest.raises(bswlaunch.LanError, match="injected"):
            with bswlaunch.Lan(name, ["g", "u1", "u2"]):
                pass
        assert any(a[:3] == ["ip", "netns", "add"] for a in calls)
        assert lan_leftovers(name) == ([], [])
