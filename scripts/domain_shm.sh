#!/usr/bin/env bash
# Lists (or, with --remove, removes) Fast DDS's shared-memory files of one DDS domain in /dev/shm,
# one path per line; --port-base prints the domain's first port. The port rule is the
# executables' (bsw_agent --describe), applied by the launcher (scripts/bswlaunch/facts.py).
#   scripts/domain_shm.sh DOMAIN [--remove]
#   scripts/domain_shm.sh --port-base DOMAIN
root=$(cd "$(dirname "$0")/.." && pwd)
if [ "${1:-}" = "--port-base" ]; then
  exec /usr/bin/python3 -B "$root/scripts/bswlaunch" shm --port-base "${@:2}"
fi
exec /usr/bin/python3 -B "$root/scripts/bswlaunch" shm "$@"
