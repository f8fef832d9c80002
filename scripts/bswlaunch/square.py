"""The swarm's processes on one machine, or each on a host of its own (the namespaces of
run_lan.sh): the options of scripts/run_square.sh, the flight and its summary."""
import argparse
import datetime
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

from . import facts as facts_mod
from . import timing
from .supervise import Refused, Supervisor, guarded

ROOT = Path(__file__).resolve().parents[2]
PROG = "run_square.sh"
EXECUTABLES = ("sim/bsw_simulate", "agent/bsw_agent", "leader/bsw_leader", "monitor/bsw_monitor")


def build_dir():
    return Path(os.environ.get("BUILD_DIR") or ROOT / "build")


def default_domain():
    """Derived from this process's id, so that two runs on one machine do not meet."""
    return 10 + os.getpid() % 200


def add_square_options(p, lan=False):
    """run_square.sh's options (run_lan.sh takes them too, with their defaults there)."""
    p.add_argument("--out", metavar="DIR", help="run folder (default: runs/%s-CLOCK-DATE-TIME, in the source tree)"
                   % ("lan-DISCOVERY" if lan else "SCENARIO"))
    p.add_argument("--clock", choices=("sim", "real"), default="sim",
                   help="sim: lockstep on a simulated clock, deterministic, agents.csv equals the in-process "
                        "simulator's bit for bit; real: every process on the wall clock at the scenario's control "
                        "rate (default: sim)")
    p.add_argument("--duration", metavar="S", type=float, help="simulated seconds (default: the scenario's)")
    p.add_argument("--domain", metavar="ID", type=int,
                   help="DDS domain (default: 10 + this launcher's PID mod 200, so that runs do not meet)")
    p.add_argument("--scenario", metavar="FILE", default=str(ROOT / "scenarios" / "square.yaml"),
                   help="the scenario to fly (default: scenarios/square.yaml)")
    p.add_argument("--qos-file", metavar="FILE",
                   help="QoS profile file for every process%s (default: the build's copy of idl/bearingswarm_qos.xml, "
                        "BUILD/share/bearingswarm)" % (" (here: the file each host's is made from)" if lan else ""))
    p.add_argument("--rt-priority", metavar="N", default="auto",
                   help="real time: the agents' and the leader's loops under SCHED_FIFO priority N, the monitor at "
                        "N + 1 (needs root or CAP_SYS_NICE); 0: normal scheduling (default: 50 where SCHED_FIFO is "
                        "allowed, else 0, and the launcher says so)")
    p.add_argument("--start-delay", metavar="S", type=float,
                   help="real time: every process starts its loop S seconds after the launch, at one common "
                        "instant (default: 4 + N*N/40 s for N agents, the time to discover each other; secured, "
                        "0.7 s x (N + 2) + the silent-pair mend's 20 s more%s)"
                        % ("; under --loss P, P/2 s more" if lan else ""))
    for opt, meta, what in (("--link-drop", "P", "a fraction P of the neighbours' samples lost"),
                            ("--link-burst", "L", "losses in bursts of mean length L (0: independently)"),
                            ("--link-delay", "D", "each sample usable D control periods late")):
        p.add_argument(opt, metavar=meta, help=f"link faults for every agent and the monitor's record: {what} "
                                               "(default: the scenario's link)")
    p.add_argument("--secure", metavar="DIR",
                   help="DDS-Security on: every process holds its identity in the credentials directory DIR "
                        "(scripts/make_credentials.sh); the processes are launched 0.7 s apart (default: off)")
    p.add_argument("--no-report", dest="report", action="store_false", help="skip the figures and the report")
    p.add_argument("--no-build", dest="build", action="store_false",
                   help="run the executables in the build folder (BUILD_DIR, default build/) as they are, "
                        "without building first")
    if not lan:
        p.add_argument("--netns-prefix", metavar="P",
                       help="each process on a host of its own (run_lan.sh makes them): agent ID in network "
                            "namespace P-uID, the leader process and the monitor in P-g (default: all on this host)")
        p.add_argument("--qos-dir", metavar="DIR",
                       help="with --netns-prefix: each process loads DIR/HOST.xml (HOST: uID or g), its host's "
                            "QoS file, instead of --qos-file (default: none)")


SQUARE_DESCRIPTION = """\
Flies a scenario (default: the paper's square) with the distributed system on this machine: one
process per agent, the leader process and the monitor, over Fast DDS on loopback. Builds if
needed, shows the monitor's live status, prints a summary per phase, stops every process
cleanly at the end or on Ctrl-C/SIGTERM, then draws the figures and a report from the run
folder (scripts/report.py).

  scripts/run_square.sh [options]
"""

EXIT_EPILOG = """\
Exit status: the monitor's, the run's outcome: 0 every phase reached passed, 1 a phase failed,
4 an agent was lost, 5 the swarm landed early, 130 interrupted; 2 bad input (an option, a file,
a machine that cannot run it). The statuses are the executables' (bsw_agent --describe).
Environment: BUILD_DIR, the build folder (default: build/ in the source tree).
"""


def square_parser():
    p = argparse.ArgumentParser(prog=PROG, description=SQUARE_DESCRIPTION, epilog=EXIT_EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter, allow_abbrev=False)
    add_square_options(p)
    return p


def link_args(o):
    out = []
    for opt in ("link_drop", "link_burst", "link_delay"):
        v = getattr(o, opt)
        if v is not None:
            out += ["--" + opt.replace("_", "-"), v]
    return out


def check_executables(build, names=EXECUTABLES):
    for exe in names:
        if not os.access(build / exe, os.X_OK):
            raise Refused(f"--no-build: {build / exe}: no such executable")


def build_first(build):
    env = dict(os.environ, BUILD_DIR=str(build))
    if subprocess.run([str(ROOT / "scripts" / "build.sh")], env=env).returncode != 0:
        raise Refused("the build failed (see above)")


class Scenario:
    """The scenario as the core reads it: its name, its agents' ids (any YAML style)."""

    def __init__(self, build, path, link=(), show_checks=True):
        self.path = Path(path)
        if not self.path.is_file():
            raise Refused(f"{path}: no such file")
        sim = str(build / "sim" / "bsw_simulate")
        check = subprocess.run([sim, str(path), "--check", "--log-level", "error", *map(str, link)],
                               capture_output=True, text=True, timeout=120)
        if show_checks:
            sys.stdout.write(check.stdout)
            sys.stdout.flush()
        sys.stderr.write(check.stderr)
        if check.returncode != 0:
            raise Refused(f"{path}: refused by bsw_simulate --check (see above)")
        self.name = check.stdout.split(":", 1)[0] if check.stdout else self.path.stem
        listed = subprocess.run([sim, str(path), "--describe", "--log-level", "error"], capture_output=True, text=True,
                                timeout=120)
        if listed.returncode != 0:
            raise Refused(f"{path}: bsw_simulate --describe: {listed.stderr.strip()}")
        self.ids = [int(line.split()[0]) for line in listed.stdout.splitlines() if line.strip()]

    def label(self):
        """How a banner names it: its name and its file."""
        try:
            shown = self.path.resolve().relative_to(ROOT)
        except ValueError:
            shown = self.path
        return f"scenario {self.name} ({shown})"


def rt_priority(o, prog):
    if not re.fullmatch(r"auto|[0-9]+", str(o.rt_priority)):
        raise Refused("--rt-priority must be a number (0: normal scheduling)")
    if o.rt_priority != "auto":
        return int(o.rt_priority)
    # Real time on one host: the loops under SCHED_FIFO where that is allowed (README, "Clocks",
    # "Overload"); the simulated clock does not need it.
    if o.clock != "real":
        return 0
    if fifo_allowed(51):
        return 50
    print(f"{prog}: SCHED_FIFO is not allowed here (root or CAP_SYS_NICE): the loops run with normal scheduling",
          file=sys.stderr)
    return 0


def fifo_allowed(priority):
    return subprocess.run(["chrt", "-f", str(priority), "true"], capture_output=True).returncode == 0


def check_secure(o, prog):
    if not o.secure:
        return None
    d = Path(o.secure)
    if not (d / "governance.p7s").is_file():
        raise Refused(f"--secure {o.secure}: not a credentials directory (no governance.p7s; "
                      "scripts/make_credentials.sh makes one)")
    if o.clock == "sim":
        print(f"{prog}: warning: under the simulated clock a secured swarm sometimes stalls or loses a process's "
              "samples for good (Fast DDS 2.9; README, \"Credentials\"): prefer --clock real with --secure",
              file=sys.stderr)
    return d.resolve()


def phases_reached(out):
    """(phases reached, phases) of the run folder's summary.json, None without one."""
    try:
        summary = json.loads((Path(out) / "summary.json").read_text())
        phases = summary["phases"]
    except (OSError, ValueError, KeyError):
        return None
    return sum(1 for ph in phases if ph.get("pass") is not None), len(phases)


def outcome_message(facts, rc, out, label):
    """The run's last line: its outcome, the scenario it flew, and what was judged (a phase not
    reached is not a pass)."""
    name = facts.outcome_name(rc)
    reached = phases_reached(out)
    short = reached is not None and reached[0] < reached[1]
    judged = f"; {reached[1] - reached[0]} of its {reached[1]} phases NOT reached, not judged" if short else ""
    if name == "passed":
        what = "every phase passed"
        if short:
            what = f"the {reached[0]} phase(s) reached passed" if reached[0] else "no phase was reached: only the run's end was judged, and passed"
        return f"{what} ({label}{judged})"
    return {
        "failed": f"the formation FAILED a threshold (see above; {label}{judged})",
        "lost": f"an agent was LOST (see the losses above and {out}/logs; {label})",
        "landed": f"the swarm LANDED before the end of the run (a LAND command; {label})",
        "interrupted": f"interrupted ({label}{judged})",
    }.get(name, f"the monitor failed (exit {rc}); see {out}/logs")


def fly(o, prog=PROG, lan=None, extra_delay_s=0.0, on_start=None):
    """Flies the run of options `o` (square_parser's); returns its exit status. `lan`: the
    namespace LAN (netns.Lan) whose hosts the processes run on, with o.qos_dir its hosts' QoS
    files; `extra_delay_s`: added to the default start delay (run_lan.sh --loss); `on_start(t)`:
    called with the flight's start (the common start in real time, the launch under the
    simulated clock; s since the epoch) just before the processes are launched."""
    build = build_dir()
    if o.qos_dir and not (o.netns_prefix or lan):
        raise Refused("--qos-dir goes with --netns-prefix")
    secure = check_secure(o, prog)
    priority = rt_priority(o, prog)
    if o.build:
        build_first(build)
    else:
        check_executables(build)
    try:
        facts = facts_mod.read_facts(build)
        domain = facts.check_domain(default_domain() if o.domain is None else o.domain)
    except facts_mod.FactsError as e:
        raise Refused(str(e)) from None
    scenario = Scenario(build, o.scenario, link_args(o))
    out = Path(o.out or ROOT / "runs" / f"{Path(o.scenario).stem}-{o.clock}-{datetime.datetime.now():%Y%m%d-%H%M%S}")
    (out / "logs").mkdir(parents=True, exist_ok=True)

    common = ["--scenario", o.scenario, "--clock", o.clock, "--domain", domain]
    if o.duration is not None:
        common += ["--duration", o.duration]
    common += link_args(o)
    stagger = timing.stagger_s(secure)
    start_at = time.time()
    if o.clock == "real":
        delay = o.start_delay if o.start_delay is not None else \
            timing.default_start_delay(len(scenario.ids), facts, secure=bool(secure)) + extra_delay_s
        start_at = timing.common_start(delay)
        common += ["--start-at", timing.format_start(start_at)]
    if on_start:
        on_start(start_at)

    def on_host(host):
        """The argv prefix that runs a process on HOST (g, or u<id>), and its QoS options."""
        prefix = lan.prefix(host) if lan else (["ip", "netns", "exec", f"{o.netns_prefix}-{host}"] if o.netns_prefix else [])
        opts = ["--qos-file", Path(o.qos_dir) / f"{host}.xml"] if o.qos_dir else (["--qos-file", o.qos_file] if o.qos_file else [])
        if secure:
            opts += ["--secure", secure]
        return prefix, opts

    sup = Supervisor(prog)
    sup.handle_signals()
    rc = None
    monitor = None
    try:
        ids = " ".join(map(str, scenario.ids))
        print(f"{scenario.label()} over DDS: agents {ids}, leader, monitor; {o.clock} clock, domain {domain}", flush=True)
        print(f"run folder: {out} (process logs in {out}/logs)", flush=True)
        for stale in ("summary.json", "report.md"):        # a reused folder must not report an old run
            (out / stale).unlink(missing_ok=True)
        # With real-time loops, the monitor runs all its threads (its DDS receivers included) one
        # priority above them: on one host the loops it judges must not starve it of the samples
        # they send. It only reads and sleeps between polls.
        judge = []
        if priority > 0:
            if fifo_allowed(priority + 1):
                judge = ["chrt", "-f", str(priority + 1)]
            else:
                print(f"{prog}: SCHED_FIFO not allowed here (root or CAP_SYS_NICE): the monitor runs with normal "
                      "scheduling", file=sys.stderr)
        logs = out / "logs"
        prefix, opts = on_host("g")
        monitor = sup.start("monitor", [*judge, *prefix, build / "monitor" / "bsw_monitor", *common, *opts, "--out", out],
                            logs / "monitor.log", logs / "monitor.err", tee_err=True)
        time.sleep(stagger)
        # Where the schedule and each airframe are kept, so that a process killed in flight can be
        # replaced (bsw_leader --restart --schedule-file, bsw_agent --rejoin --airframe-file).
        sup.start("leader process", [*prefix, build / "leader" / "bsw_leader", *common, *opts, "--rt-priority", priority,
                                     "--schedule-file", logs / "leader.schedule"], logs / "leader.log")
        time.sleep(stagger)
        for i in scenario.ids:
            prefix, opts = on_host(f"u{i}")
            sup.start(f"agent {i}", [*prefix, build / "agent" / "bsw_agent", "--id", i, *common, *opts,
                                     "--rt-priority", priority, "--airframe-file", logs / f"agent_{i}.airframe"],
                      logs / f"agent_{i}.log")
            time.sleep(stagger)
        rc = sup.wait(monitor)
    finally:
        if rc is None:                                    # an exception: stop what was started
            sup.stop_all()
    if sup.interrupted:
        rc = facts.exit["interrupted"]
    elif rc > 128 and rc != facts.exit["interrupted"]:
        print(f"{prog}: the monitor (pid {monitor.pid}) died of signal {rc - 128}", file=sys.stderr)
        sup.killed = True
    print(flush=True)
    try:
        sys.stdout.write((out / "logs" / "monitor.log").read_text(errors="replace"))
    except OSError:
        pass
    sys.stdout.flush()
    if sup.stop_all(waited=[monitor] if monitor else []):
        # A killed process cannot remove its shared memory: this domain's goes (no other run uses it).
        facts_mod.remove_domain_shm(facts, domain)
    if o.report and (out / "summary.json").is_file() and (out / "summary.json").stat().st_size > 0:
        if subprocess.run(["/usr/bin/python3", "-B", str(ROOT / "scripts" / "report.py"), str(out), "-q"]).returncode != 0:
            print(f"{prog}: the report could not be made (see above)", file=sys.stderr)
    print(f"{prog}: {outcome_message(facts, rc, out, scenario.label())}", flush=True)
    return rc


def main(argv, prog=PROG):
    return guarded(fly, square_parser().parse_args(argv), prog)
