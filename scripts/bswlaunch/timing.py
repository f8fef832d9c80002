"""When the processes of a run start: the launch stagger and the common start of a real-time
flight. The one place of these rules (run_square.sh, run_lan.sh and the deployment example all
take them from here)."""
import time

# Secured processes are launched this far apart: started together, some pairs of Fast DDS 2.9
# participants never completed DDS-Security's handshake and exchanged nothing for the whole run
# (README, "Credentials").
SECURE_STAGGER_S = 0.7


def stagger_s(secure):
    """The time between two processes' launches [s]."""
    return SECURE_STAGGER_S if secure else 0.0


def discovery_s(n_agents):
    """Time for the processes of a swarm of n_agents to discover each other before the start
    [s]: simple discovery's work grows with the square of the processes (README, "Clocks")."""
    return 4 + (n_agents * n_agents) // 40


def loss_delay_s(loss_percent):
    """Under a UDP loss of P % (run_lan.sh --loss), P/2 s more before the start: discovery's lost
    datagrams are resent only once a second (README, "Discovery under loss")."""
    return loss_percent / 2.0


def default_start_delay(n_agents, facts, secure=False, loss_percent=0):
    """The delay from the launch to the common start of a real-time flight [s]: discovery; with
    DDS-Security the staggered launch of the N agents, the leader process and the monitor, and
    the silent-pair mend (facts: the executables' own times, bswlaunch.facts); and loss_delay_s."""
    delay = float(discovery_s(n_agents))
    if secure:
        delay += stagger_s(True) * (n_agents + 2) + facts.silent_pair_mend_s()
    return delay + loss_delay_s(loss_percent)


def common_start(delay_s, now=None):
    """The common start T, in seconds since the Unix epoch on the system clock: `delay_s` from
    now. Computed once, on one host, and given to every process (--start-at T)."""
    return (time.time() if now is None else now) + delay_s


def format_start(t):
    """T as the executables' --start-at takes it (microseconds: far below a clock's tolerance)."""
    return f"{t:.6f}"
