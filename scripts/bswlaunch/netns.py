"""A LAN of network namespaces on this machine, one per host: a Linux bridge, a veth link from
each host to it, addresses in 10.213.0.0/16 inside the namespaces only (nothing is routed off
them), and a second interface on a second bridge (10.214.0.0/16) that DDS must not use. Optional
nftables rules: all multicast dropped (a Discovery Server's LAN), and a random loss of P % of
the UDP datagrams each UAV host sends and receives. Needs root. Everything made is recorded and
removed by remove(), which a `with Lan(...)` block calls also on an exception."""
import os
import shutil
import subprocess
import threading
import time

LAN_NET, SPARE_NET = "10.213", "10.214"
GROUND = "g"


class LanError(Exception):
    pass


def address(net, k):
    """Host k's address (0: the ground station, then the agents in order): NET.A.B with
    A = k / 250 and B = k % 250 + 1, so the ground station is NET.0.1."""
    return f"{net}.{k // 250}.{k % 250 + 1}"


def check_name(name):
    """A LAN's name prefixes its namespaces and links, at most 15 characters each."""
    if not (1 <= len(name) <= 8 and name[0].isascii() and name[0].islower() and name.isascii()
            and all(c.islower() or c.isdigit() for c in name)):
        raise LanError(f"--name {name}: 1-8 lower-case letters and digits, from a letter "
                       "(link names are at most 15 characters)")
    return name


def require_root():
    if os.geteuid() != 0:
        raise LanError("needs root (network namespaces, veth links, a bridge)")
    if shutil.which("ip") is None:
        raise LanError("needs iproute2 (ip); scripts/setup.sh installs it")


def _run(argv, stdin=None):
    done = subprocess.run(argv, input=stdin, capture_output=True, text=True, timeout=60)
    if done.returncode != 0:
        raise LanError(f"{' '.join(argv)}: {done.stderr.strip() or f'exit {done.returncode}'}")
    return done.stdout


def _write(path, value):
    with open(path, "w") as f:
        f.write(value)


class Lan:
    """hosts: the host names, GROUND ("g") first, then "u<id>" per agent. multicast=False drops
    every multicast datagram (nftables); loss: P % of the UDP datagrams of each UAV host, in and
    out, dropped at random."""

    def __init__(self, name, hosts, multicast=True, loss=0):
        self.name = check_name(name)
        self.hosts = list(hosts)
        self.multicast, self.loss = multicast, int(loss)
        if not 0 <= self.loss <= 100:
            raise LanError("--loss: an integer percentage, 0-100")
        self.made_ns, self.made_links = [], []
        self._cutters, self._stop = [], threading.Event()
        self._events_lock = threading.Lock()

    # ------------------------------------------------------------------------- names
    def namespace(self, host):
        return f"{self.name}-{host}"

    def index(self, host):
        return self.hosts.index(host)

    def address(self, host, side=0):
        """The host's address on the LAN (side 0) or on the unused second network (side 1)."""
        return address(SPARE_NET if side else LAN_NET, self.index(host))

    def prefix(self, host):
        """The argv prefix that runs a command on the host (in its namespace)."""
        return ["ip", "netns", "exec", self.namespace(host)]

    # ------------------------------------------------------------------------ making it
    def __enter__(self):
        try:
            self.up()
        except BaseException:
            self.remove()
            raise
        return self

    def __exit__(self, *exc):
        self.remove()
        return False

    def _bridge(self, link):
        _run(["ip", "link", "add", link, "type", "bridge"])
        self.made_links.append(link)
        # The bridge only forwards: no address, no multicast snooping (every port gets every
        # group), no IPv6 chatter on the LAN.
        _write(f"/sys/class/net/{link}/bridge/multicast_snooping", "0")
        _write(f"/proc/sys/net/ipv6/conf/{link}/disable_ipv6", "1")
        _run(["ip", "link", "set", link, "up"])

    def up(self):
        require_root()
        if (not self.multicast or self.loss) and shutil.which("nft") is None:
            raise LanError("needs nftables (nft) for its multicast or loss rules: scripts/setup.sh installs it")
        bridges = (f"{self.name}-br", f"{self.name}-b2")
        for b in bridges:
            self._bridge(b)
        for k, host in enumerate(self.hosts):
            ns = self.namespace(host)
            _run(["ip", "netns", "add", ns])
            self.made_ns.append(ns)
            _run(["ip", "-n", ns, "link", "set", "lo", "up"])
            _run([*self.prefix(host), "sysctl", "-q", "-w", "net.ipv6.conf.all.disable_ipv6=1",
                  "net.ipv6.conf.default.disable_ipv6=1"])
            for side in (0, 1):
                link = f"{self.name}-{k}-{side}"
                _run(["ip", "link", "add", link, "type", "veth", "peer", "name", f"eth{side}", "netns", ns])
                self.made_links.append(link)
                _run(["ip", "link", "set", link, "master", bridges[side]])
                _write(f"/proc/sys/net/ipv6/conf/{link}/disable_ipv6", "1")
                _run(["ip", "link", "set", link, "up"])
                _run(["ip", "-n", ns, "addr", "add", f"{self.address(host, side)}/16", "dev", f"eth{side}"])
                _run(["ip", "-n", ns, "link", "set", f"eth{side}", "up"])
            _run(["ip", "-n", ns, "route", "add", "224.0.0.0/4", "dev", "eth0"])  # multicast leaves by the LAN
            if not self.multicast:
                _run([*self.prefix(host), "nft", "-f", "-"], stdin="""table inet bsw_lan {
  counter multicast {}
  chain out {
    type filter hook output priority 0;
    ip daddr 224.0.0.0/4 meta l4proto udp counter name multicast drop
    ip daddr 224.0.0.0/4 drop
  }
}
""")
            if self.loss and host != GROUND:
                p = self.loss
                _run([*self.prefix(host), "nft", "-f", "-"], stdin=f"""table inet bsw_loss {{
  counter dropped_in {{}}
  counter dropped_out {{}}
  chain in {{ type filter hook input priority 0; meta l4proto udp numgen random mod 100 < {p} counter name dropped_in drop; }}
  chain out {{ type filter hook output priority 0; meta l4proto udp numgen random mod 100 < {p} counter name dropped_out drop; }}
}}
""")
        return self

    # ---------------------------------------------------------------------------- cuts
    def link_down(self, host):
        """Takes the host's LAN interface down; the other hosts forget its hardware address, as
        they do over a longer outage (or a short one, depending on where their ARP entry was in
        its cycle): they queue what they send it while they look it up again, and send the queue
        in one burst when it is back. Every cut ends with that burst, a real LAN's worst case."""
        _run(["ip", "-n", self.namespace(host), "link", "set", "eth0", "down"])
        for other in self.hosts:
            if other != host:
                subprocess.run(["ip", "-n", self.namespace(other), "neigh", "flush", "to", self.address(host)],
                               capture_output=True, timeout=60, check=False)

    def link_up(self, host):
        _run(["ip", "-n", self.namespace(host), "link", "set", "eth0", "up"])

    def schedule_cut(self, host, at_s, for_s, t0, events_path):
        """A thread that takes the host's link down at t0 + at_s (wall clock, s since the epoch)
        and up at t0 + at_s + for_s, whatever the ARP flush took, logging each as
        'HOST down|up SECONDS-AFTER-t0' in events_path. remove() stops it."""
        def cut():
            if self._stop.wait(max(0.0, t0 + at_s - time.time())):
                return
            self.link_down(host)
            self._event(events_path, f"{host} down {time.time() - t0:.6f}")
            if self._stop.wait(max(0.0, t0 + at_s + for_s - time.time())):
                return
            self.link_up(host)
            self._event(events_path, f"{host} up {time.time() - t0:.6f}")
        t = threading.Thread(target=cut, name=f"cut {host}", daemon=True)
        t.start()
        self._cutters.append(t)

    def _event(self, path, line):
        with self._events_lock, open(path, "a") as f:
            f.write(line + "\n")

    # ----------------------------------------------------------------- what crossed it
    def traffic(self):
        """One row per host: host, address, eth0 tx rx, eth1 tx rx packets, multicast datagrams
        dropped (None when multicast is allowed), datagrams lost to the loss rule out and in
        (None without one), UDP datagrams dropped on a full socket receive buffer."""
        rows = []
        for host in self.hosts:
            stats = [int(_run([*self.prefix(host), "cat", f"/sys/class/net/eth{side}/statistics/{d}_packets"]))
                     for side in (0, 1) for d in ("tx", "rx")]
            dropped = None if self.multicast else self._counter(host, "bsw_lan", "multicast")
            lost = (self._counter(host, "bsw_loss", "dropped_out"), self._counter(host, "bsw_loss", "dropped_in")) \
                if self.loss and host != GROUND else (None, None)
            rows.append([host, self.address(host), *stats, dropped, *lost, self.udp_counter(host, "RcvbufErrors")])
        return rows

    def _counter(self, host, table, counter):
        text = _run([*self.prefix(host), "nft", "list", "counter", "inet", table, counter])
        words = text.split()
        return int(words[words.index("packets") + 1])

    def udp_counter(self, host, field):
        """A field of the host's Udp line in /proc/net/snmp (OutDatagrams, RcvbufErrors, ...)."""
        lines = [line.split() for line in _run([*self.prefix(host), "cat", "/proc/net/snmp"]).splitlines()
                 if line.startswith("Udp:")]
        return int(lines[1][lines[0].index(field)])

    # -------------------------------------------------------------------- removing it
    def remove(self):
        """Stops the cuts, kills whatever still runs in a namespace, deletes the namespaces and
        the links. Safe to call more than once, and after a partial up()."""
        self._stop.set()
        for t in self._cutters:
            t.join(timeout=10)
        for ns in self.made_ns:
            pids = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True, timeout=60).stdout.split()
            for pid in pids:
                try:
                    os.kill(int(pid), 9)
                except (ProcessLookupError, ValueError):
                    pass
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=60, check=False)
        for link in self.made_links:
            subprocess.run(["ip", "link", "del", link], capture_output=True, timeout=60, check=False)
        self.made_ns, self.made_links = [], []


def leftovers(name):
    """Namespaces and links named after the LAN `name` (none once it is removed)."""
    spaces = [line.split()[0] for line in subprocess.run(["ip", "netns", "list"], capture_output=True, text=True,
                                                         timeout=30).stdout.splitlines() if line.startswith(f"{name}-")]
    links = [line.split(":")[1].strip().split("@")[0] for line in
             subprocess.run(["ip", "-o", "link"], capture_output=True, text=True, timeout=30).stdout.splitlines()
             if line.split(":")[1].strip().startswith(f"{name}-")]
    return spaces, links
