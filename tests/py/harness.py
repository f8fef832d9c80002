"""Helpers of the Python test harness: processes with their own process group, a log file and a
deadline; polling for conditions; the main job through the launcher's API (scripts/bswlaunch, the
one behind scripts/run_square.sh) and Fast DDS's leftovers by the executables' port rule; the
run-folder reader (scripts/bsw_runfolder.py, the one shared with report.py)."""
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

SOURCE_DIR = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(SOURCE_DIR / "scripts"))      # bsw_runfolder, report and bswlaunch

import bsw_runfolder  # noqa: E402  (the shared reader of the run-folder format)
import bswlaunch  # noqa: E402  (the launcher: the runs, their facts, the namespace LAN)

PYTHON = "/usr/bin/python3"                          # Debian's: matplotlib, numpy
SQUARE = SOURCE_DIR / "scenarios" / "square.yaml"
QUADROTOR = SOURCE_DIR / "scenarios" / "square_quadrotor.yaml"
SENSORS = SOURCE_DIR / "scenarios" / "square_sensors.yaml"
RUN_SQUARE = SOURCE_DIR / "scripts" / "run_square.sh"
RUN_LAN = SOURCE_DIR / "scripts" / "run_lan.sh"
_build_dir = [SOURCE_DIR / "build"]


def use_build_dir(path):
    """The build folder whose executables the tests run (conftest's build_dir fixture sets it)."""
    _build_dir[0] = Path(path)


def facts():
    """The executables' facts (bsw_agent --describe), as the launcher reads them."""
    return bswlaunch.read_facts(_build_dir[0])


# ---------------------------------------------------------------------------------- processes

def _child_setup():
    # Default dispositions for the signals the tests send: a process started from a shell's
    # background job may have inherited SIGINT ignored, and would not see a Ctrl-C.
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGPIPE):
        signal.signal(sig, signal.SIG_DFL)


class Process:
    """One started process: its own process group (and session), its output in a log file."""

    def __init__(self, name, argv, log, err, popen):
        self.name, self.argv, self.log_path, self.err_path, self.popen = name, argv, log, err, popen
        self.pid = popen.pid

    @property
    def returncode(self):
        """The exit status, or -N if signal N killed it; None while it runs."""
        return self.popen.poll()

    def running(self):
        return self.popen.poll() is None

    def group_alive(self):
        """Any process of its group left (its children included, after it exited)."""
        self.popen.poll()
        try:
            os.killpg(self.pid, 0)
            return True
        except ProcessLookupError:
            return False
        except PermissionError:
            return True

    def wait(self, timeout):
        """Its exit status; fails the test (with its log's tail) if it is not done in time."""
        try:
            return self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{self.name} still running after {timeout} s\n{self.tail()}")

    def signal(self, sig):
        if self.running():
            os.kill(self.pid, sig)

    def signal_group(self, sig):
        """sig to its whole process group, as a terminal's Ctrl-C does."""
        try:
            os.killpg(self.pid, sig)
        except ProcessLookupError:
            pass

    def output(self):
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def errors(self):
        return self.err_path.read_text(errors="replace") if self.err_path and self.err_path.exists() else ""

    def tail(self, lines=30):
        text = (self.output() + self.errors()).rstrip("\n").split("\n")
        return f"--- last lines of {self.log_path}:\n" + "\n".join(text[-lines:])


class Launcher:
    """Starts processes and stops every one it started: SIGTERM to each process group still
    alive, then SIGKILL to what is left after the grace period."""

    def __init__(self, logs):
        self.logs = logs
        self.logs.mkdir(parents=True, exist_ok=True)
        self.started = []

    def start(self, name, argv, env=None, separate_stderr=False, cwd=None):
        """Starts argv in the background; stdout and stderr go to LOGS/NAME.log (stderr to
        LOGS/NAME.err with separate_stderr)."""
        argv = [str(a) for a in argv]
        log = self.logs / f"{name}.log"
        err = self.logs / f"{name}.err" if separate_stderr else None
        with open(log, "wb") as out, open(err or os.devnull, "wb") as errf:
            popen = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=out,
                                     stderr=errf if separate_stderr else subprocess.STDOUT,
                                     env=None if env is None else {**os.environ, **env}, cwd=cwd,
                                     start_new_session=True, preexec_fn=_child_setup)
        process = Process(name, argv, log, err, popen)
        self.started.append(process)
        return process

    def run(self, name, argv, timeout, **kwargs):
        """Runs argv to its end (at most timeout seconds): the finished Process."""
        process = self.start(name, argv, **kwargs)
        process.wait(timeout)
        return process

    def stop_all(self, grace=25.0):
        """Every started process group gets SIGTERM; groups still alive after `grace` seconds get
        SIGKILL. Returns the names of the processes that had to be killed."""
        alive = [p for p in self.started if p.group_alive()]
        for p in alive:
            p.signal_group(signal.SIGTERM)
        deadline = time.monotonic() + grace
        while alive and time.monotonic() < deadline:
            time.sleep(0.05)
            alive = [p for p in alive if p.group_alive()]
        for p in alive:
            p.signal_group(signal.SIGKILL)
        for p in self.started:
            try:
                p.popen.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        return [p.name for p in alive]


def wait_until(condition, timeout, what, interval=0.05, process=None):
    """Polls condition() until it is true; fails the test after timeout seconds, or as soon as
    `process` has exited without the condition having become true."""
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if process is not None and not process.running():
            pytest.fail(f"{process.name} exited ({process.returncode}) before {what}\n{process.tail()}")
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}"
                        + (f"\n{process.tail()}" if process else ""))
        time.sleep(interval)


def text_of(path):
    """The file's text, or '' while it does not exist."""
    try:
        return Path(path).read_text(errors="replace")
    except FileNotFoundError:
        return ""


# ------------------------------------------------------------------ the monitor's live status

def status_lines(monitor_err):
    """The monitor's live status lines (t=... alive A/N ...), oldest first."""
    return re.findall(r"^t=.*alive \d+/\d+.*$", text_of(monitor_err), re.M)


def flying(monitor_err, t_min=0.0):
    """The monitor's live status says every agent of the square is alive, at t >= t_min s."""
    return any(re.search(r"alive 4/4", line) and float(re.match(r"t=\s*([0-9.]+)", line).group(1)) >= t_min
               for line in status_lines(monitor_err))


def flown(run_folder, seconds):
    """The monitor's live status in RUN_FOLDER/logs has reached t >= SECONDS of the flight."""
    times = re.findall(r"t=\s*([0-9.]+) s  alive", text_of(Path(run_folder) / "logs" / "monitor.err"))
    return bool(times) and max(float(t) for t in times) >= seconds


# --------------------------------------------------------------------------------- DDS facts

def shared_memory_files(domain):
    """Fast DDS's shared-memory files of a domain in /dev/shm (names), by the executables' port
    rule, as the launcher finds them."""
    return sorted(Path(path).name for path in bswlaunch.domain_shm_files(facts(), domain))


def discovery_port(domain):
    """The domain's multicast discovery port, where every participant listens for discovery."""
    return facts().discovery_port(domain)


def remove_shared_memory(domain):
    """Removes the domain's Fast DDS shared-memory files (a crashed or killed participant cannot
    remove its own), then lets Fast DDS clean the zombie segments it recognises. Call it after
    shared_memory_files() has recorded what was left. Returns the names removed."""
    return sorted(Path(path).name for path in bswlaunch.remove_domain_shm(facts(), domain))


def processes_on_domain(domain):
    """The processes whose command line has `--domain DOMAIN` (pid, command line), but for this
    test process (its own options may say --domain DOMAIN)."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            args = Path(f"/proc/{entry}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if any(a == b"--domain" and b == str(domain).encode() for a, b in zip(args, args[1:])):
            found.append((int(entry), b" ".join(args).decode(errors="replace")))
    return found


def udp_port_bound(pid, port):
    """Whether process pid has a UDP socket bound to `port` (a DDS participant's: discovery_port)."""
    try:
        inodes = {os.readlink(f"/proc/{pid}/fd/{fd}")[8:-1] for fd in os.listdir(f"/proc/{pid}/fd")
                  if os.readlink(f"/proc/{pid}/fd/{fd}").startswith("socket:[")}
    except OSError:
        return False
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        for line in text_of(table).split("\n")[1:]:
            fields = line.split()
            if len(fields) > 9 and int(fields[1].rsplit(":", 1)[1], 16) == port and fields[9] in inodes:
                return True
    return False


# ------------------------------------------------------------------------ network namespaces

class NetworkNamespace:
    """A network namespace this test creates and removes (as root): loopback up and a veth pair
    inside it, both ends addressed in 192.0.2.0/24 (TEST-NET-1), so that a participant in it sees
    a LAN interface as on a real host; no link leaves it. Processes run in it through prefix()."""

    def __init__(self, name):
        self.name = name
        if os.geteuid() != 0 or shutil.which("ip") is None:
            pytest.skip("needs root and iproute2 to create a network namespace")
        if name in subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, timeout=30).stdout.split():
            subprocess.run(["ip", "netns", "del", name], timeout=30, check=False)  # a killed run's leftover
        made = subprocess.run(["ip", "netns", "add", name], capture_output=True, text=True, timeout=30)
        if made.returncode != 0:
            pytest.skip(f"cannot create a network namespace here: {made.stderr.strip()}")
        try:
            for cmd in (["link", "set", "lo", "up"], ["link", "add", "bsw0", "type", "veth", "peer", "name", "bsw1"],
                        ["addr", "add", "192.0.2.1/24", "dev", "bsw0"], ["addr", "add", "192.0.2.2/24", "dev", "bsw1"],
                        ["link", "set", "bsw0", "up"], ["link", "set", "bsw1", "up"]):
                subprocess.run(["ip", "-n", name, *cmd], capture_output=True, text=True, timeout=30, check=True)
        except subprocess.CalledProcessError as e:
            self.remove()
            pytest.fail(f"network namespace {name}: ip {' '.join(e.cmd[3:])}: {e.stderr.strip()}")

    def prefix(self):
        """The argv prefix that runs a command inside the namespace."""
        return ["ip", "netns", "exec", self.name]

    def udp_datagrams_sent(self):
        """The namespace's count of UDP datagrams sent (/proc/net/snmp, Udp OutDatagrams)."""
        snmp = subprocess.run([*self.prefix(), "cat", "/proc/net/snmp"], capture_output=True, text=True,
                              timeout=30, check=True).stdout.split("\n")
        header, values = [line.split() for line in snmp if line.startswith("Udp:")][:2]
        return int(values[header.index("OutDatagrams")])

    def remove(self):
        """Deletes the namespace and the links in it (call once nothing runs in it)."""
        subprocess.run(["ip", "netns", "del", self.name], capture_output=True, timeout=30, check=False)


# ---------------------------------------------------------------------------- the main job

def square_200hz(path):
    """Writes the square at 200 Hz to path: the real-time runs' scenario (six processes at 1 kHz
    need most of both cores, and a loop that cannot keep its rate falls behind the leader
    process's wall-clock references for good; BENCHMARKS.md). Returns path."""
    text, n = re.subn(r"^rates: .*", "rates: {control_hz: 200, integration_hz: 200, log_hz: 100}",
                      SQUARE.read_text(), flags=re.M)
    assert n == 1, f"{SQUARE}: no 'rates:' line"
    Path(path).write_text(text)
    return path


def run_square(launcher, name, build_dir, domain, *options, env=None, build=False, script=False, prefix=()):
    """Starts the main job through the launcher's API (bswlaunch.command("square", ...), what
    scripts/run_square.sh runs; `script`: the user's entry point itself) in a process group of its
    own, after `prefix` (a network namespace's). With --no-build unless `build`: the executables
    are the build folder's as they are (CTest's run builds first), and two swarms started at once
    never run two builds in one folder (one relinking what the other's processes are starting)."""
    args = ["--domain", domain, *options, *([] if build else ["--no-build"])]
    argv = [RUN_SQUARE, *args] if script else bswlaunch.command("square", *args)
    return launcher.start(name, [*prefix, *argv], env={"BUILD_DIR": str(build_dir), **(env or {})})


def stop_and_check_shared_memory(launcher, domain):
    """Stops whatever is left; the shared-memory files left on the domain (none is the pass)."""
    killed = launcher.stop_all()
    return killed, shared_memory_files(domain)


def assert_no_leftovers(result):
    killed, shm = result
    assert killed == [], f"had to be killed after the grace period: {killed}"
    assert shm == [], f"shared-memory files left on the domain: {shm}"


# ------------------------------------------------------------------------------- run folders

def read_run(folder):
    """The validated run folder (bsw_runfolder.Run): fails the test with the reader's message."""
    try:
        return bsw_runfolder.Run(str(folder))
    except bsw_runfolder.RunError as e:
        pytest.fail(f"malformed run folder: {e}")


def read_summary(folder):
    """summary.json, validated (its layout and format version) by the shared reader."""
    try:
        return bsw_runfolder.read_summary(str(Path(folder) / "summary.json"))
    except bsw_runfolder.RunError as e:
        pytest.fail(f"malformed summary: {e}")


def first_difference(a, b):
    """None when files a and b are byte for byte the same; otherwise where they first differ, as
    'line N: <a's line> != <b's line>' (a plain == on megabytes makes pytest diff them for minutes)."""
    x, y = Path(a).read_bytes(), Path(b).read_bytes()
    if x == y:
        return None
    lx, ly = x.split(b"\n"), y.split(b"\n")
    for n, (p, q) in enumerate(zip(lx, ly), 1):
        if p != q:
            return f"line {n}: {p[:200]!r} != {q[:200]!r}"
    return f"{len(lx)} lines != {len(ly)} lines"
