#!/usr/bin/env bash
# Lists (or, with --remove, removes) Fast DDS's shared-memory files of one DDS domain in /dev/shm,
# one path per line. Fast DDS names its shared-memory segments and their semaphores after the
# port they stand for, fastrtps_port<N>* and sem.fastrtps_port<N>*, and a domain's ports are the
# RTPS ones, 7400 + 250 * domain + [0, 250) (port base 7400, domain gain 250: Fast DDS's
# defaults, which the project's QoS file keeps). A participant killed with SIGKILL leaves them
# behind; nothing else on the machine uses another run's domain, so they can go.
# The one place of this rule: run_square.sh and the test harness (tests/py/harness.py) call it.
#   scripts/domain_shm.sh DOMAIN [--remove]
#   scripts/domain_shm.sh --port-base DOMAIN     prints 7400 + 250 * DOMAIN (the discovery port)
set -euo pipefail
if [ "${1:-}" = "--port-base" ]; then
  [[ "${2:-}" =~ ^[0-9]+$ ]] || { echo "usage: $0 --port-base DOMAIN" >&2; exit 2; }
  echo $((7400 + 250 * $2))
  exit 0
fi
[[ "${1:-}" =~ ^[0-9]+$ ]] || { echo "usage: $0 DOMAIN [--remove] | --port-base DOMAIN" >&2; exit 2; }
lo=$((7400 + 250 * $1))
for f in /dev/shm/fastrtps_port* /dev/shm/sem.fastrtps_port*; do
  [ -e "$f" ] || continue
  n=${f##*port}; n=${n%%[!0-9]*}
  [ -n "$n" ] && [ "$n" -ge "$lo" ] && [ "$n" -lt $((lo + 250)) ] || continue
  echo "$f"
  [ "${2:-}" = "--remove" ] && rm -f "$f"
done
exit 0
