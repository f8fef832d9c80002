"""The launcher's commands (bswlaunch/__init__.py lists them)."""
import argparse
import contextlib
import io
import json
import signal
import sys

from . import facts as facts_mod
from . import lan, qos, square, timing
from .supervise import INTERRUPTED, REFUSED, Interrupted


def _interrupt(signum, frame):
    raise Interrupted()


def _extra_parser(name):
    if name == "start-at":
        p = argparse.ArgumentParser(prog="bswlaunch start-at", description=(
            "Prints the common start T of a real-time flight, in seconds since the Unix epoch: now plus the "
            "launcher's default start delay for N agents (bswlaunch.timing). Compute it ONCE, on one host (the "
            "ground station), and give the same T to every process (--start-at T)."))
        p.add_argument("--agents", type=int, metavar="N", help="agents in the swarm (default: the scenario's)")
        p.add_argument("--scenario", metavar="FILE", help="the scenario, to count its agents")
        p.add_argument("--delay", type=float, metavar="S", help="this delay instead of the default one")
        p.add_argument("--secure", action="store_true", help="a secured swarm's default delay (default: not secured)")
        return p
    if name == "ports":
        p = argparse.ArgumentParser(prog="bswlaunch ports", description=(
            "Prints a domain's UDP ports by the executables' rule (bsw_agent --describe)."))
        p.add_argument("--domain", type=int, required=True, help="the DDS domain")
        p.add_argument("--participants", type=int, default=3, metavar="N",
                       help="list the unicast ports of participant ids 0..N-1 (default: 3)")
        return p
    if name == "shm":
        p = argparse.ArgumentParser(prog="bswlaunch shm", description=(
            "Lists (or removes) Fast DDS's shared-memory files of one DDS domain in /dev/shm, one path a line."))
        p.add_argument("domain", type=int)
        p.add_argument("--remove", action="store_true", help="remove them (default: only list)")
        p.add_argument("--port-base", action="store_true", help="print the domain's first port instead")
        return p
    if name == "qos":
        p = argparse.ArgumentParser(prog="bswlaunch qos", description=(
            "Writes a host's QoS file: the project's, with one UDPv4 transport bound to the host's LAN address "
            "and Fast DDS's built-in transports (shared memory included) off, as run_lan.sh gives each of its hosts."))
        p.add_argument("--from", dest="source", metavar="FILE", required=True,
                       help="the project's QoS file (installed: PREFIX/share/bearingswarm/bearingswarm_qos.xml)")
        p.add_argument("--address", required=True, help="the host's address on the swarm's LAN")
        p.add_argument("--server", metavar="ADDRESS",
                       help="a Fast DDS Discovery Server's address (port 11811): the host is its client "
                            "(default: simple discovery by multicast)")
        p.add_argument("--out", metavar="FILE", required=True, help="the host's QoS file to write")
        return p
    if name == "facts":
        return argparse.ArgumentParser(prog="bswlaunch facts", description="Prints the executables' facts (JSON).")
    raise KeyError(name)


def parser(name):
    if name == "square":
        return square.square_parser()
    if name == "lan":
        return lan.lan_parser()
    return _extra_parser(name)


def check(name, args):
    """Raises ValueError when command `name` would refuse `args`."""
    try:
        p = parser(name)
    except KeyError:
        raise ValueError(f"bswlaunch: no command {name!r}") from None
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            p.parse_args(args)
    except SystemExit as e:
        if e.code:
            raise ValueError(err.getvalue().strip()) from None


def _facts():
    return facts_mod.read_facts(square.build_dir())


def run_extra(name, o):
    if name == "qos":
        try:
            qos.write_host_qos(o.source, o.out, o.address, server=o.server)
        except (OSError, qos.QosError) as e:
            raise square.Refused(str(e)) from None
        return 0
    if name == "start-at":
        n = o.agents
        if o.delay is None and n is None:
            if not o.scenario:
                raise square.Refused("start-at: give --agents N, --scenario FILE or --delay S")
            n = len(square.Scenario(square.build_dir(), o.scenario, show_checks=False).ids)
        delay = o.delay if o.delay is not None else timing.default_start_delay(n, _facts(), secure=o.secure)
        print(timing.format_start(timing.common_start(delay)))
        return 0
    f = _facts()
    if name == "facts":
        print(json.dumps(f.data, indent=2))
    elif name == "ports":
        d = f.check_domain(o.domain)
        print(f"domain {d}: ports {f.domain_ports(d).start}-{f.domain_ports(d).stop - 1} (UDP)")
        print(f"  discovery multicast  {f.discovery_port(d)}  (239.255.0.1)")
        print(f"  user multicast       {f.user_multicast_port(d)}")
        for pid in range(o.participants):
            ports = f.participant_ports(d, pid)
            print(f"  participant {pid}: discovery unicast {ports['discovery_unicast']}, "
                  f"user unicast {ports['user_unicast']}")
    elif name == "shm":
        d = f.check_domain(o.domain)
        if o.port_base:
            print(f.domain_base(d))
        else:
            paths = facts_mod.domain_shm_files(f, d)
            if o.remove:
                facts_mod.remove_domain_shm(f, d)
            for path in paths:
                print(path)
    return 0


def main(argv):
    # A signal before the run's processes start ends the launcher at once (130), through every
    # cleanup on the way (a LAN half made is removed); the flight installs its own handlers.
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    if not argv or argv[0] in ("-h", "--help"):
        print(sys.modules["bswlaunch"].__doc__)
        return 0 if argv else REFUSED
    name, args = argv[0], argv[1:]
    try:
        if name == "square":
            return square.main(args)
        if name == "lan":
            return lan.main(args)
        try:
            p = _extra_parser(name)
        except KeyError:
            print(f"bswlaunch: no command {name!r} (see --help)", file=sys.stderr)
            return REFUSED
        return run_extra(name, p.parse_args(args))
    except (square.Refused, facts_mod.FactsError) as e:
        print(f"bswlaunch {name}: {e}", file=sys.stderr)
        return REFUSED
    except Interrupted:
        return INTERRUPTED
