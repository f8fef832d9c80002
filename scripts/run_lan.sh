#!/usr/bin/env bash
# Flies a scenario on a LAN of network namespaces built on this machine, one host per UAV and a
# ground station (as root); the launcher is scripts/bswlaunch (lan.py, netns.py). Every option,
# with its default, and the exit statuses: scripts/run_lan.sh --help.
root=$(cd "$(dirname "$0")/.." && pwd)
exec /usr/bin/python3 -B "$root/scripts/bswlaunch" lan "$@"
