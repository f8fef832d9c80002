"""The facts that the executables and the launcher share (ports, timeouts, exit statuses), read
from the executables themselves: `bsw_agent --describe` prints them as one JSON object, taken
from the C++ constants (common/process: facts_json, idl/dds/node.cpp: dds_facts). Nothing here
restates a number of them."""
import glob
import json
import os
import shutil
import signal
import subprocess
from pathlib import Path

FORMAT = 1
# The executable read: every DDS executable prints the same facts (tests/py/test_cli.py checks it).
DESCRIBING = "agent/bsw_agent"


class FactsError(Exception):
    pass


class Facts:
    """The executables' --describe, with the rules the launcher derives from it."""

    def __init__(self, data):
        if data.get("format") != FORMAT:
            raise FactsError(f"--describe format {data.get('format')!r}: this launcher reads format {FORMAT}")
        self.data = data
        self.exit = {name: int(v) for name, v in data["exit"].items()}
        self.run_policy = data["run_policy"]
        self.dds = {name: int(v) for name, v in data["dds"].items()}
        self.silent_pair = data["silent_pair"]
        self.sample_check = data["sample_check"]

    # ----------------------------------------------------------------------- the port rule
    def domain_base(self, domain):
        """The domain's first RTPS port: port base + domain id gain x domain."""
        return self.dds["port_base"] + self.dds["domain_id_gain"] * int(domain)

    def domain_ports(self, domain):
        """Every port of the domain: [base, base + domain id gain)."""
        lo = self.domain_base(domain)
        return range(lo, lo + self.dds["domain_id_gain"])

    def discovery_port(self, domain):
        """The multicast discovery port (d0), where every participant of the domain listens."""
        return self.domain_base(domain) + self.dds["offset_d0"]

    def participant_ports(self, domain, participant_id):
        """A participant's ports: discovery unicast (d1) and user-data unicast (d3)."""
        gain = self.dds["participant_id_gain"] * participant_id
        return {"discovery_unicast": self.domain_base(domain) + self.dds["offset_d1"] + gain,
                "user_unicast": self.domain_base(domain) + self.dds["offset_d3"] + gain}

    def user_multicast_port(self, domain):
        return self.domain_base(domain) + self.dds["offset_d2"]

    def check_domain(self, domain):
        """The domain id as an int, or FactsError when the port rule does not allow it."""
        try:
            d = int(domain)
        except (TypeError, ValueError):
            raise FactsError(f"--domain {domain!r}: not an integer") from None
        if not 0 <= d <= self.dds["max_domain"]:
            raise FactsError(f"--domain {d}: DDS domains here are 0-{self.dds['max_domain']} (the port rule)")
        return d

    # -------------------------------------------------------------------- exit statuses
    def outcome_name(self, status):
        """The name of a run's exit status ('passed', 'lost', ...), None for any other."""
        for name in ("passed", "failed", "lost", "landed", "interrupted", "refused", "runtime_error"):
            if self.exit[name] == status:
                return name
        return None

    # --------------------------------------------------------------- the secured launch
    def silent_pair_mend_s(self):
        """How long the silent-pair mend may take before a real-time start: a pair is found
        silent from `after_s` to `after_s + spread_s` after discovery, and mended at least
        `reopen_lead_s` before the start."""
        p = self.silent_pair
        return p["after_s"] + p["spread_s"] + p["reopen_lead_s"]


_cache = {}


def read_facts(build_dir):
    """The facts of the build folder's executables (read once per build folder and process)."""
    exe = Path(build_dir) / DESCRIBING
    key = str(exe.resolve()) if exe.exists() else str(exe)
    if key not in _cache:
        if not os.access(exe, os.X_OK):
            raise FactsError(f"{exe}: no such executable (build first: scripts/build.sh)")
        done = subprocess.run([str(exe), "--describe"], capture_output=True, text=True, timeout=60)
        if done.returncode != 0:
            raise FactsError(f"{exe} --describe: exit {done.returncode}: {done.stderr.strip()}")
        try:
            _cache[key] = Facts(json.loads(done.stdout))
        except (ValueError, KeyError) as e:
            raise FactsError(f"{exe} --describe: not the facts this launcher reads: {e}") from None
    return _cache[key]


# ------------------------------------------------------------------ a domain's shared memory

def domain_shm_files(facts, domain):
    """Fast DDS's shared-memory files of one domain in /dev/shm: its segments and their
    semaphores are named after the port they stand for, fastrtps_port<N>* and
    sem.fastrtps_port<N>*. A participant killed with SIGKILL leaves them behind."""
    ports = facts.domain_ports(domain)
    found = []
    for path in sorted(glob.glob("/dev/shm/fastrtps_port*") + glob.glob("/dev/shm/sem.fastrtps_port*")):
        digits = path.split("port", 1)[1]
        n = ""
        for c in digits:
            if not c.isdigit():
                break
            n += c
        if n and int(n) in ports:
            found.append(path)
    return found


def remove_domain_shm(facts, domain):
    """Removes the domain's shared-memory files (no other run uses the domain), then lets Fast
    DDS clean any other zombie segment it recognises as such. Returns the paths removed."""
    left = domain_shm_files(facts, domain)
    for path in left:
        try:
            os.unlink(path)
        except FileNotFoundError:
            pass
    if left and shutil.which("fastdds"):
        subprocess.run(["fastdds", "shm", "clean"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       timeout=60, check=False, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    return left
