"""bswlaunch: the one launcher of the swarm's processes (Debian's /usr/bin/python3, standard
library only). scripts/run_square.sh and scripts/run_lan.sh are its entry points; the tests use
its API (add scripts/ to sys.path, then `import bswlaunch`).

  facts      the executables' shared facts (bsw_agent --describe): ports, timeouts, exit statuses
  timing     the launch stagger and the common start of a real-time flight
  qos        per-host QoS files (UDP on one address, a Discovery Server's clients)
  netns      the LAN of network namespaces (Lan)
  supervise  starting and stopping a run's processes
  square     run_square.sh: the options, the flight and its summary
  lan        run_lan.sh: the flight on the namespace LAN

Commands (python3 -B scripts/bswlaunch COMMAND --help):
  square ARGS        what scripts/run_square.sh does
  lan ARGS           what scripts/run_lan.sh does
  start-at           prints a common start T for a real-time flight (computed once, on one host)
  ports --domain D   prints the domain's UDP ports, by the executables' rule
  qos                writes a host's QoS file (UDP on its LAN address only)
  shm DOMAIN         lists (--remove: removes) a domain's Fast DDS shared-memory files
  facts              prints the executables' facts (JSON)
"""
import sys
from pathlib import Path

from .facts import Facts, FactsError, domain_shm_files, read_facts, remove_domain_shm  # noqa: F401
from .netns import Lan, LanError  # noqa: F401
from .timing import common_start, default_start_delay, format_start, stagger_s  # noqa: F401

PACKAGE = Path(__file__).resolve().parent
PYTHON = "/usr/bin/python3"
COMMANDS = ("square", "lan", "start-at", "ports", "qos", "shm", "facts")


from . import cli  # noqa: E402


def command(name, *args):
    """The argv that runs launcher command `name` with `args` (a subprocess of its own, for a
    run that must be signalled or run beside others). The options are checked here first:
    ValueError, with argparse's message, for one the command would refuse."""
    args = [str(a) for a in args]
    cli.check(name, args)
    return [PYTHON, "-B", str(PACKAGE), name, *args]


def main(argv=None):
    return cli.main(sys.argv[1:] if argv is None else argv)
