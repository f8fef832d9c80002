"""The processes of a run: started in the background with their logs, stopped together (SIGTERM,
a grace period in which each flushes and removes its DDS resources, then SIGKILL), and which of
them died of a signal said plainly."""
import os
import signal
import subprocess
import sys
import threading
import time

GRACE_S = 20.0
# The statuses the launcher gives before it has read the executables' facts (facts.py): a refused
# option (argparse's status too) and a signal before any process started. tests/py/test_cli.py
# checks them against the facts.
REFUSED = 2
INTERRUPTED = 130


class Interrupted(Exception):
    """SIGINT or SIGTERM arrived before any process was started."""


class Refused(Exception):
    """Bad input, or a machine that cannot fly the run: exit status 2, the message on stderr."""


def guarded(fly, options, prog):
    """fly(options, prog)'s exit status, with a refusal and an early signal mapped to theirs."""
    try:
        return fly(options, prog)
    except Refused as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return REFUSED
    except Interrupted:
        return INTERRUPTED


def _child_setup():
    # Default dispositions: a launcher started as a shell's background job may have inherited
    # SIGINT ignored, and its processes would not see a Ctrl-C.
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGPIPE):
        signal.signal(sig, signal.SIG_DFL)


def signal_name(n):
    try:
        return signal.Signals(n).name[3:]
    except ValueError:
        return "?"


class Child:
    def __init__(self, name, popen, tee=None):
        self.name, self.popen, self.tee = name, popen, tee

    @property
    def pid(self):
        return self.popen.pid

    def running(self):
        return self.popen.poll() is None


class Supervisor:
    """Starts the run's processes and stops every one of them. On SIGINT or SIGTERM (installed by
    handle_signals) every process is asked to stop, and the caller goes on to its summary; before
    any was started, Interrupted is raised instead."""

    def __init__(self, prog):
        self.prog = prog
        self.children = []
        self.interrupted = False
        self.killed = False

    def handle_signals(self):
        def on_signal(signum, frame):
            if not self.children:
                raise Interrupted()
            if not self.interrupted:
                self.interrupted = True
                print(file=sys.stdout, flush=True)
                print(f"{self.prog}: interrupted, stopping every process", file=sys.stderr, flush=True)
            self.terminate()
        signal.signal(signal.SIGINT, on_signal)
        signal.signal(signal.SIGTERM, on_signal)

    def start(self, name, argv, log, err=None, tee_err=False):
        """Starts argv with stdout (and stderr, unless `err`) to the file `log`. tee_err: stderr
        to `err` and to this launcher's stderr both, until the process and its children close it
        (the monitor's live status; it still writes after a signal)."""
        argv = [str(a) for a in argv]
        with open(log, "wb") as out:
            if tee_err:
                popen = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.PIPE,
                                         preexec_fn=_child_setup)
            else:
                with open(err or os.devnull, "wb") as errf:
                    popen = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=out,
                                             stderr=errf if err else subprocess.STDOUT, preexec_fn=_child_setup)
        tee = None
        if tee_err:
            tee = threading.Thread(target=self._tee, args=(popen.stderr, err), name=f"tee {name}", daemon=True)
            tee.start()
        child = Child(name, popen, tee)
        self.children.append(child)
        return child

    @staticmethod
    def _tee(pipe, path):
        with open(path, "wb") as f:
            for chunk in iter(lambda: pipe.read1(65536), b""):
                f.write(chunk)
                f.flush()
                try:
                    sys.stderr.buffer.write(chunk)
                    sys.stderr.flush()
                except (OSError, ValueError):
                    pass

    def wait(self, child):
        """The child's exit status, as a shell gives it: 128 + N when signal N ended it."""
        rc = child.popen.wait()
        if child.tee:
            child.tee.join()
        return 128 - rc if rc < 0 else rc

    def terminate(self):
        for c in self.children:
            if c.running():
                try:
                    c.popen.send_signal(signal.SIGTERM)
                except ProcessLookupError:
                    pass

    def stop_all(self, grace=GRACE_S, waited=()):
        """Terminates every process, gives them `grace` seconds to stop cleanly, kills what is
        left, and says which died of a signal (SIGKILL from outside, an abort: the run's outcome
        says what the swarm saw, this says why; a process that handles SIGTERM exits 130).
        `waited`: children whose status the caller has already reported. Returns whether any
        process was killed or died of a signal (its shared memory is left behind then)."""
        self.terminate()
        deadline = time.monotonic() + grace
        while any(c.running() for c in self.children) and time.monotonic() < deadline:
            time.sleep(0.1)
        for c in self.children:
            if c.running():
                print(f"{self.prog}: process {c.pid} did not stop; killing it", file=sys.stderr, flush=True)
                try:
                    c.popen.kill()
                except ProcessLookupError:
                    pass
                self.killed = True
        for c in self.children:
            rc = c.popen.wait()
            if c.tee:
                c.tee.join(timeout=10)
            if rc < 0 and c not in waited:
                print(f"{self.prog}: {c.name} (pid {c.pid}) died of signal {-rc} ({signal_name(-rc)})",
                      file=sys.stderr, flush=True)
                self.killed = True
        return self.killed
