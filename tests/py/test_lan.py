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
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from harness import (SOURCE_DIR, SQUARE, assert_no_leftovers, first_difference, read_summary, shared_memory_files,
                     square_200hz, stop_and_check_shared_memory, text_of, wait_until)

RUN_LAN = SOURCE_DIR / "scripts" / "run_lan.sh"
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
    """Namespaces and links named after the LAN `name`, and processes still in them."""
    spaces = [line.split()[0] for line in subprocess.run(["ip", "netns", "list"], capture_output=True, text=True,
                                                         timeout=30).stdout.splitlines() if line.startswith(f"{name}-")]
    links = [line.split(":")[1].strip().split("@")[0] for line in
             subprocess.run(["ip", "-o", "link"], capture_output=True, text=True, timeout=30).stdout.splitlines()
             if line.split(":")[1].strip().startswith(f"{name}-")]
    return spaces, links


def lan_traffic(out):
    """OUT/logs/lan.txt as {host: {eth0_tx, eth0_rx, eth1_tx, eth1_rx, multicast_dropped}}."""
    rows = {}
    for line in text_of(Path(out) / "logs" / "lan.txt").splitlines():
        host, _addr, *counts = line.split()
        rows[host] = dict(zip(("eth0_tx", "eth0_rx", "eth1_tx", "eth1_rx"), map(int, counts[:4])),
                          multicast_dropped=None if counts[4] == "-" else int(counts[4]))
    return rows


def run_lan(launcher, name, build_dir, domain, *args):
    return launcher.start(name, [RUN_LAN, "--name", f"l{domain}", "--domain", domain, "--no-build", *args],
                          env={"BUILD_DIR": str(build_dir)})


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
                    "--out", d / "lan", "--no-report")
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
        d = workdir / "lan_server"
        d.mkdir()
        scenario = square_200hz(d / "square200.yaml")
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
