"""scripts/run_lan.sh: a scenario flown on a LAN of network namespaces built on this machine
(netns.Lan), one host per UAV and one for the ground station, every process over UDP on its
host's LAN address only (qos.host_qos)."""
import argparse
import datetime
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from . import facts as facts_mod
from . import netns, qos, timing
from .square import ROOT, Scenario, add_square_options, build_dir, build_first, check_executables, fly
from .supervise import Refused, guarded

PROG = "run_lan.sh"

LAN_DESCRIPTION = """\
Flies a scenario on a small LAN built on this machine, one host per UAV: a network namespace for
each agent and one for the ground station (the leader process and the monitor), each with a veth
link to a Linux bridge, addresses in 10.213.0.0/16 inside the namespaces only (nothing is routed
off them), every process over UDP only: each host's QoS file is the project's with a UDPv4
transport bound to its own LAN address and Fast DDS's built-in transports, shared memory
included, off. Each host has a second interface on a second bridge (10.214.0.0/16) that DDS must
not use. Runs as root. Everything it made (namespaces, links, processes, the discovery server)
is removed when it ends, also on Ctrl-C or a failure.

  scripts/run_lan.sh [--discovery multicast|server] [--name NAME] [--loss P] [--cut HOST:AT:FOR]
                     [run_square.sh options]
"""

LAN_EPILOG = """\
Besides the run folder, OUT/logs/lan.txt says what crossed the wire, one line per host:
  HOST ADDRESS eth0_tx_packets eth0_rx_packets eth1_tx_packets eth1_rx_packets multicast_dropped loss_out loss_in overflow
(eth1 is the second, unused interface; multicast_dropped the UDP datagrams to a multicast address
that the nftables rule dropped, - when multicast is allowed; loss_out and loss_in the datagrams
--loss dropped on their way out and in, - without it; overflow the UDP datagrams that arrived to
a full socket receive buffer), OUT/logs/lan_qos/HOST.xml keeps each host's QoS file
(discovery_server.xml the server's), OUT/logs/lan_events.txt when each cut went down and up.
Exit status: run_square.sh's (0 every phase passed, 1 a phase failed, 4 lost, 5 landed,
130 interrupted), 2 when the LAN cannot be made here.
"""

CUT = re.compile(r"(g|u[0-9]+):([0-9]+(?:\.[0-9]+)?):([0-9]+(?:\.[0-9]+)?)")


def lan_parser():
    p = argparse.ArgumentParser(prog=PROG, description=LAN_DESCRIPTION, epilog=LAN_EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter, allow_abbrev=False)
    p.add_argument("--discovery", choices=("multicast", "server"), default="multicast",
                   help="multicast: simple discovery by multicast on the bridge; server: a Fast DDS Discovery Server "
                        "(fast-discovery-server) in the ground namespace at 10.213.0.1:11811, on that address only, "
                        "over UDP; every participant's QoS file points at it, and an nftables rule in every namespace "
                        "drops all multicast, which proves that discovery does not use it (default: multicast)")
    p.add_argument("--name", default=f"b{os.getpid()}",
                   help="prefix of the namespaces and links: NAME-g is the ground station, NAME-u<id> agent <id>'s "
                        "host, NAME-br the bridge (default: b<PID>)")
    p.add_argument("--loss", metavar="P", default="0",
                   help="every UAV host drops P %% of the UDP datagrams it sends and of those it receives, at random "
                        "(nftables numgen; P an integer 0-100); in real time the default common start is then P/2 s "
                        "later (default: 0)")
    p.add_argument("--cut", metavar="HOST:AT:FOR", action="append", default=[],
                   help="takes HOST's LAN interface down AT seconds into the flight (after the common start in real "
                        "time, after the launch under the simulated clock) and up again FOR seconds later; HOST is g "
                        "(the ground station) or u<id>; repeatable; the other hosts forget its hardware address when "
                        "it goes (default: none)")
    add_square_options(p, lan=True)
    p.add_argument("--netns-prefix", help=argparse.SUPPRESS)
    p.add_argument("--qos-dir", help=argparse.SUPPRESS)
    return p


def cuts_of(o, ids):
    cuts = []
    for c in o.cut:
        m = CUT.fullmatch(c)
        if not m:
            raise Refused(f"--cut {c}: expected HOST:AT:FOR, HOST g or u<id>, AT and FOR in seconds")
        host = m.group(1)
        if host != "g" and int(host[1:]) not in ids:
            raise Refused(f"--cut {c}: the scenario has no agent {host[1:]}")
        cuts.append((host, float(m.group(2)), float(m.group(3))))
    return cuts


def fly_lan(o, prog=PROG):
    for own in ("netns_prefix", "qos_dir"):
        if getattr(o, own):
            raise Refused(f"--{own.replace('_', '-')} is this script's to set")
    server_mode = o.discovery == "server"
    if o.secure and server_mode:
        # A server holding an identity of the swarm matched no client (Fast DDS 2.9.1).
        raise Refused("--secure works with simple discovery only: Fast DDS 2.9's Discovery Server does not serve a "
                      "secured swarm (README, \"Credentials\")")
    try:
        netns.require_root()
        netns.check_name(o.name)
    except netns.LanError as e:
        raise Refused(str(e)) from None
    if server_mode:
        if shutil.which("nft") is None:
            raise Refused("--discovery server blocks multicast with nftables: install it (scripts/setup.sh)")
        if shutil.which("fast-discovery-server") is None:
            raise Refused("needs fast-discovery-server (package fastdds-tools)")
    if not re.fullmatch(r"[0-9]+", o.loss) or int(o.loss) > 100:
        raise Refused("--loss: an integer percentage, 0-100")
    loss = int(o.loss)
    build = build_dir()
    if o.build:
        build_first(build)
        o.build = False
    check_executables(build)
    source_qos = Path(o.qos_file or build / "share" / "bearingswarm" / "bearingswarm_qos.xml")
    if not source_qos.is_file():
        raise Refused(f"{source_qos}: no such QoS file")
    try:
        facts = facts_mod.read_facts(build)
    except facts_mod.FactsError as e:
        raise Refused(str(e)) from None
    scenario = Scenario(build, o.scenario, show_checks=False)
    cuts = cuts_of(o, scenario.ids)
    out = Path(o.out or ROOT / "runs" / f"lan-{o.discovery}-{datetime.datetime.now():%Y%m%d-%H%M%S}")
    o.out = str(out)
    (out / "logs" / "lan_qos").mkdir(parents=True, exist_ok=True)
    rmem_max = int(Path("/proc/sys/net/core/rmem_max").read_text())
    if rmem_max < qos.RECEIVE_BUFFER:
        print(f"{prog}: warning: net.core.rmem_max is {rmem_max} bytes, so each socket gets that much, not "
              f"{qos.RECEIVE_BUFFER}: a host back from a cut may lose part of the burst its peers send it "
              f"(sysctl -w net.core.rmem_max={qos.RECEIVE_BUFFER})", file=sys.stderr)

    hosts = [netns.GROUND] + [f"u{i}" for i in scenario.ids]
    lan = netns.Lan(o.name, hosts, multicast=not server_mode, loss=loss)
    server = None
    try:
        try:
            lan.up()
        except netns.LanError as e:
            raise Refused(f"the LAN cannot be made here: {e}") from None
        server_address = lan.address(netns.GROUND)
        for h in hosts:
            qos.write_host_qos(source_qos, out / "logs" / "lan_qos" / f"{h}.xml", lan.address(h),
                               server=server_address if server_mode else None)
        o.qos_dir = str(out / "logs" / "lan_qos")
        if server_mode:
            server_qos = out / "logs" / "lan_qos" / "discovery_server.xml"
            server_qos.write_text(qos.discovery_server_qos(server_address))
            with open(out / "logs" / "discovery_server.log", "wb") as log:
                server = subprocess.Popen([*lan.prefix(netns.GROUND), "fast-discovery-server", "-i", "0", "-l",
                                           server_address, "-p", str(qos.SERVER_PORT), "-x", str(server_qos)],
                                          stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT)
        print(f"{prog}: {len(hosts)} hosts on bridge {o.name}-br (10.213.0.0/16): ground {o.name}-g at {server_address}, "
              f"agents {' '.join(map(str, scenario.ids))} in {o.name}-u<id>; discovery: {o.discovery}", flush=True)
        # Under --loss P the common start is later (timing.default_start_delay); the cuts count
        # from the flight's start.
        events = out / "logs" / "lan_events.txt"
        events.write_text("")

        def schedule_cuts(t_flight):
            for host, at, length in cuts:
                lan.schedule_cut(host, at, length, t_flight, events)
        rc = fly(o, prog, lan=lan, extra_delay_s=timing.loss_delay_s(loss), on_start=schedule_cuts)
        if server is not None and server.poll() is not None:
            print(f"{prog}: the discovery server is no longer running (see {out}/logs/discovery_server.log)",
                  file=sys.stderr)
            if rc == facts.exit["passed"]:
                rc = facts.exit["failed"]
        with open(out / "logs" / "lan.txt", "w") as f:
            for row in lan.traffic():
                f.write(" ".join("-" if v is None else str(v) for v in row) + "\n")
        print(f"{prog}: packets per host (eth0 tx rx, the unused eth1 tx rx, multicast dropped, lost to --loss out "
              f"and in, socket overflows): {out}/logs/lan.txt", flush=True)
        return rc
    finally:
        if server is not None:
            server.terminate()
            try:
                server.wait(timeout=20)
            except subprocess.TimeoutExpired:
                server.kill()
                server.wait()
        lan.remove()


def main(argv, prog=PROG):
    return guarded(fly_lan, lan_parser().parse_args(argv), prog)
