#!/usr/bin/env bash
# Flies a scenario with the distributed system on this machine (one process per agent, the leader
# process and the monitor, over Fast DDS); the launcher is scripts/bswlaunch (square.py). Every
# option, with its default, and the exit statuses: scripts/run_square.sh --help.
root=$(cd "$(dirname "$0")/.." && pwd)
exec /usr/bin/python3 -B "$root/scripts/bswlaunch" square "$@"
