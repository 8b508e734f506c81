#!/usr/bin/env python3
"""The gaitstab graph split over two hosts, simulated with two Linux network namespaces (issue 18, item 3).

Usage (root: it creates network namespaces and a veth pair):
  .venv/bin/python scripts/two_hosts.py [--bag BAG] [--seconds S] [--out DIR] [--json FILE] [--timeout 240]
                                        [--trace-com] [--load N] [--nice N] [--pin] [--no-rps]
  .venv/bin/python scripts/two_hosts.py --compare-dds        # the DDS settings side by side (docs/two_hosts.md)

What it does:

1. Two network namespaces, "camera box" and "main PC", joined by one veth pair and nothing else: addresses
   only on that pair (10.213.0.1/30 camera box, 10.213.0.2/30 main PC), ``lo`` up in each, no route out, no
   bridge, IPv6 off on the pair (no neighbour-discovery chatter). Names carry this process's pid
   (``gs2h-cam-PID``, ``gs2h-main-PID``, veth ``gs2hPIDc``/``gs2hPIDm``), so two runs do not collide. Each end
   of the pair queues what it receives on one CPU (``rps_cpus``; ``--no-rps``), as a one-queue NIC does;
   ``--pin`` also gives each host CPUs of its own (camera box the last CPU, main PC the others).
2. Camera box: ``com_estimator`` (and ``pose_detector`` only when the replay contract publishes RGB images and
   the bag has them; the default sample walk carries ``body_keypoints``, so com_estimator alone). Main PC:
   ``leg_tracker`` and ``stability_predictor``. Each host runs ``gaitstab launch`` on a graph file written to
   the run's temporary folder (the nodes of ``config/graph.yaml``, ``use_sim_time: true`` for the replay).
3. DDS across the veth: ``ROS_DOMAIN_ID`` chosen for the run (``--domain``; default from the pid: the
   namespaces are a network of their own, any id works), ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (Jazzy's
   rmw_fastrtps then leaves the participant QoS of the XML profile as it is), no ``ROS_STATIC_PEERS``, and a
   Fast DDS XML profile per host (``FASTRTPS_DEFAULT_PROFILES_FILE``, the variable Fast DDS 2.x reads) that
   replaces the built-in transports (UDPv4 on every interface + shared memory) by one UDPv4 transport whose
   interface whitelist is the host's veth address, listens for discovery on that unicast address only (no
   multicast listener: a metatraffic unicast locator of its own means none is made) and announces itself to
   the initial peers 10.213.0.1 and 10.213.0.2 (participant ids 0..7 on each). It keeps the project's
   discovery timing (config/fastdds_discovery.xml). Fast DDS 2.14 still sends each announcement to the
   domain's multicast group as well; nobody listens to it here (measured and reported; docs/two_hosts.md).
   ``--compare-dds`` runs a 100 kB talker/listener between the namespaces under each ROS-level setting.
4. Replays the bag in lockstep from the main PC in attach mode (``gaitstab replay BAG --out OUT --mode
   lockstep``, no ``--graph``), with a small rclpy probe in each namespace that records, per message of
   scan / gait_state / com_state / fall_risk, the DDS source timestamp (when its publisher wrote it) and
   reception timestamp (when this host's DDS got it), both on the system clock; both namespaces read the same
   kernel clock, so a time taken on one host compares with one taken on the other. ``--trace-com`` runs the
   camera box's com_estimator through a small wrapper that logs the same for its own inputs and the order it
   serves them in. Then the same bag on one host (``gaitstab replay BAG --out OUT1 --graph config/graph.yaml
   --mode lockstep``, kept on this host by ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) and
   ``scripts/compare_bags.py A B --rtol 0``.
5. Checks that the traffic kept to the veth: each namespace holds only ``lo`` and its end of the pair and one
   route (the /30); every UDP socket in it is bound to the host's veth address; no process in it maps a Fast
   DDS shared-memory segment (``/dev/shm/fastrtps_*``); no multicast group but the all-hosts one is joined on
   the pair and no multicast packet was taken in; the bytes that crossed the pair cover the camera payloads
   the replay sent; the nodes each probe saw are exactly the run's.
6. Removes everything at the end, also on failure, ``--timeout``, Ctrl-C or SIGTERM: every process started in
   the namespaces (the launchers stop their nodes; then whatever ``ip netns pids`` still lists is killed), the
   namespaces (and with them the veth pair), the temporary folder (``--keep-tmp`` keeps it).

Outputs under ``--out`` (default out/two_hosts): ``two_hosts_outputs/`` and ``one_host_outputs/`` (the
recorded bags), ``setup/`` (the generated XML profiles and graph files), ``logs/``; ``--json FILE`` writes the
summary. Exit status: 0 success (outputs equal, latencies measured, traffic on the veth, everything removed),
1 a check failed, 2 usage or set-up error, 77 skipped (not root, or no ``ip netns`` here), 124 ``--timeout``
reached, 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

EXIT_SKIPPED = 77
EXIT_TIMEOUT = 124
EXIT_INTERRUPTED = 130
CAMERA, MAIN = "camera_box", "main_pc"
ADDRESS = {CAMERA: "10.213.0.1", MAIN: "10.213.0.2"}
PREFIX_LEN = 30
PEERS_PER_HOST = 8  # participant ids 0..7 per host get the initial announcements (maxInitialPeersRange)
NODES = {CAMERA: ["com_estimator"], MAIN: ["leg_tracker", "stability_predictor"]}
# variables that would route DDS elsewhere or replace the profile; the run sets its own
DDS_VARS = ("ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS", "ROS_DISCOVERY_SERVER", "ROS_SUPER_CLIENT",
            "ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE",
            "FASTDDS_BUILTIN_TRANSPORTS", "RMW_FASTRTPS_USE_QOS_FROM_XML", "GAITSTAB_DDS_PROFILE", "ROS_DOMAIN_ID")
PROBE_TOPICS = {MAIN: ("/scan", "/gait_state", "/com_state", "/fall_risk"), CAMERA: ("/gait_state", "/com_state")}
SENSOR_TOPICS = ("/scan",)
CAMERA_TOPICS = ("/camera/depth/image_raw", "/camera/depth/camera_info", "/body_keypoints",
                 "/camera/color/image_raw", "/camera/color/camera_info")


class RunTimeout(Exception):
    """--timeout reached."""


class Interrupted(Exception):
    """SIGINT / SIGTERM / SIGHUP."""


class SetupError(Exception):
    """Something this script needs is missing or failed (one line)."""


def python() -> str:
    venv = ROOT / ".venv" / "bin" / "python"
    return str(venv) if venv.is_file() else sys.executable


def gaitstab() -> list[str]:
    return [python(), "-m", "gaitstab_ros.cli"]


def log(msg: str) -> None:
    print(f"[two_hosts] {msg}", flush=True)


def sh(*cmd: str, check: bool = True, timeout: float = 20.0) -> subprocess.CompletedProcess:
    res = subprocess.run(list(cmd), capture_output=True, text=True, timeout=timeout)
    if check and res.returncode != 0:
        raise SetupError(f"{' '.join(cmd)}: {(res.stderr or res.stdout).strip() or f'exit {res.returncode}'}")
    return res


# -- Fast DDS profile --------------------------------------------------------------------------------------
def fastdds_profile(me: str, peers: list[str], peers_per_host: int = PEERS_PER_HOST) -> str:
    """The XML profile of the host whose veth address is ``me`` (see the module docstring)."""
    locators = "\n".join(f"          <locator><udpv4><address>{p}</address></udpv4></locator>" for p in peers)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!--
  gaitstab on two hosts (scripts/two_hosts.py, docs/two_hosts.md): the Fast DDS 2.x profile of the host at {me}.
  Set with FASTRTPS_DEFAULT_PROFILES_FILE=this file, ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (Jazzy's rmw_fastrtps
  then leaves this participant QoS as it is) and no ROS_STATIC_PEERS.
  - transports: only the UDPv4 transport below (useBuiltinTransports false: no shared-memory transport, which
    two namespaces of one machine would share, and no UDP on other interfaces); it sends and listens on {me} only
  - discovery: listened for on {me} only; a metatraffic unicast locator of our own means no multicast listener
    is made. Announcements go to the initial peers, participant ids 0..{peers_per_host - 1} on each
    (maxInitialPeersRange); Fast DDS 2.14 also sends each one to the domain's multicast group 239.255.0.1
    (TTL 1: this link only), which no participant with this profile listens to
  - timing as config/fastdds_discovery.xml: announcements every 0.25 s, peers dropped after 10 s of silence
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>gaitstab_peer_udp</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>{peers_per_host}</maxInitialPeersRange>
      <interfaceWhiteList>
        <address>{me}</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="gaitstab_two_hosts" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>gaitstab_peer_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>10</sec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
          <initialAnnouncements>
            <count>10</count>
            <period><sec>0</sec><nanosec>50000000</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>{me}</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
{locators}
        </initialPeersList>
      </builtin>
    </rtps>
  </participant>
</profiles>
"""


def rtps_ports(domain: int, participants: int = PEERS_PER_HOST) -> tuple[int, int]:
    """The UDP port range (first, last) the unicast discovery and user traffic of ``participants`` participants
    per host use in ``domain`` (DDSI-RTPS 9.6.1.1: 7400 + 250 d + 10 + 2 p and + 11 + 2 p)."""
    base = 7400 + 250 * domain
    return base + 10, base + 11 + 2 * (participants - 1)


def dds_env(domain: int, profile: Path, log_dir: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in DDS_VARS}
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET",
               FASTRTPS_DEFAULT_PROFILES_FILE=str(profile), RMW_IMPLEMENTATION="rmw_fastrtps_cpp",
               PYTHONUNBUFFERED="1", ROS_LOG_DIR=str(log_dir))
    return env


# -- graph files --------------------------------------------------------------------------------------------
def graph_file(host: str, node_names: list[str], folder: Path, trace_com: bool = False) -> Path:
    """A graph file for ``host`` with these nodes of config/graph.yaml (graph_with_detector.yaml for the
    detector), params as absolute paths, ``use_sim_time: true`` (the replay publishes /clock)."""
    import yaml

    from gaitstab_ros.launch import load_graph

    config = ROOT / "config"
    specs = {}
    for name in ("graph.yaml", "graph_with_detector.yaml"):
        for node in yaml.safe_load((config / name).read_text())["nodes"]:
            specs.setdefault(node["name"], node)
    nodes = []
    for n in node_names:
        node = dict(specs[n])
        if n == "com_estimator" and trace_com:
            wrapper = folder / "com_estimator_traced.py"
            wrapper.write_text(COM_TRACE_WRAPPER)
            del node["module"]
            node["executable"] = str(wrapper)
            node["env"] = {"GAITSTAB_COM_TRACE": str(folder.parent / "com_trace.txt")}
        if "params" in node:
            node["params"] = str((config / node["params"]).resolve())
        nodes.append(node)
    data = {"graph": {"name": f"gaitstab_{host}", "namespace": "", "use_sim_time": True}, "nodes": nodes}
    path = folder / f"graph_{host}.yaml"
    path.write_text(f"# {host} of scripts/two_hosts.py: nodes of config/graph.yaml, use_sim_time for the replay\n"
                    + yaml.safe_dump(data, sort_keys=False))
    load_graph(path)  # checked as gaitstab launch will (GraphError)
    return path


# -- the bag ----------------------------------------------------------------------------------------------
def input_bag(args, contract, tmp: Path) -> Path:
    """The bag to replay: --bag, or the sample walk; cut to its first --seconds (the contract's inputs)."""
    from gaitstab_ros.bag import BagReader, BagWriter

    if args.bag is None:
        from gaitstab_ros.cli.demo_cmd import sample_bag

        bag = sample_bag(ROOT / "out")
    else:
        bag = args.bag
        if not bag.exists():
            raise SetupError(f"{bag}: no such bag")
    if args.seconds is None:
        return bag
    cut = tmp / "input_bag"
    inputs = [i.topic for i in contract.inputs]
    with BagReader(bag) as r:
        topics = {t: info.msgtype for t, info in r.topics().items() if t in inputs}
        t_end = r.start_time + int(args.seconds * 1e9)
        with BagWriter(cut) as w:
            for t, msgtype in topics.items():
                w.add_topic(t, msgtype)
            for raw in r.messages(list(topics)):
                if raw.timestamp > t_end:
                    break
                w.write(raw.topic, raw.msgtype, raw.timestamp, raw.data)
    return cut


def camera_payload_bytes(bag: Path, inputs: list[str]) -> dict[str, int]:
    """CDR bytes per camera topic the replay publishes from the bag: what it must send across the veth."""
    from gaitstab_ros.bag import BagReader

    with BagReader(bag) as r:
        topics = [t for t in r.topics() if t in CAMERA_TOPICS and t in inputs]
        out = {t: 0 for t in topics}
        for raw in r.messages(topics):
            out[raw.topic] += len(raw.data)
    return out


# -- processes and namespaces -------------------------------------------------------------------------------
class Procs:
    """Every process this script starts, each in a session of its own; stopped in reverse order."""

    def __init__(self):
        self.items: list[tuple[str, subprocess.Popen, object]] = []

    def start(self, name: str, cmd: list[str], env: dict, log_path: Path,
              cpus: set[int] | None = None) -> subprocess.Popen:
        """Start ``cmd`` (on ``cpus`` only, if given: inherited by everything it starts)."""
        f = open(log_path, "w")
        pin = (lambda: os.sched_setaffinity(0, cpus)) if cpus else None
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=f, stderr=subprocess.STDOUT, env=env,
                                cwd=str(ROOT), start_new_session=True, preexec_fn=pin)
        self.items.append((name, proc, f))
        return proc

    def stop(self, name: str, grace: float = 8.0) -> int | None:
        for n, proc, _ in self.items:
            if n == name:
                return stop_process(proc, grace)
        return None

    def stop_all(self, grace: float = 8.0) -> None:
        for _, proc, _ in reversed(self.items):
            stop_process(proc, grace)
        for _, _, f in self.items:
            f.close()


def descendants(pid: int) -> list[int]:
    """Pids of every process below ``pid`` (from /proc)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:
            continue
        ppid = int(text.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(stat.parent.name))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def kill_quietly(pid: int, sig: int) -> None:
    try:
        os.kill(pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def stop_process(proc: subprocess.Popen, grace: float = 8.0) -> int | None:
    """SIGINT (the launcher and the replay stop their nodes on it), SIGTERM at half of ``grace``, then SIGKILL
    to it and everything below it (a node is in a process group of its own)."""
    if proc.poll() is not None:
        return proc.returncode
    below = descendants(proc.pid)
    for sig, wait in ((signal.SIGINT, grace / 2), (signal.SIGTERM, grace / 2), (signal.SIGKILL, 2.0)):
        try:
            os.killpg(proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass
        try:
            proc.wait(timeout=wait)
            break
        except subprocess.TimeoutExpired:
            below = sorted(set(below) | set(descendants(proc.pid)))
    for pid in below:  # the supervisor's nodes get SIGTERM when it dies (PDEATHSIG); make sure
        kill_quietly(pid, signal.SIGKILL)
    return proc.returncode


class NetPair:
    """Two network namespaces joined by one veth pair (addresses only on the pair)."""

    def __init__(self, tag: str, rps: bool = True):
        self.rps = rps
        self.ns = {CAMERA: f"gs2h-cam-{tag}", MAIN: f"gs2h-main-{tag}"}
        self.veth = {CAMERA: f"gs2h{tag}c", MAIN: f"gs2h{tag}m"}
        self.created: list[str] = []

    def up(self) -> None:
        for host in (CAMERA, MAIN):
            sh("ip", "netns", "add", self.ns[host])
            self.created.append(self.ns[host])
        # made inside the namespaces: the pair never exists in this host's namespace
        sh("ip", "link", "add", self.veth[CAMERA], "netns", self.ns[CAMERA], "type", "veth",
           "peer", "name", self.veth[MAIN], "netns", self.ns[MAIN])
        for host in (CAMERA, MAIN):
            ns, dev = self.ns[host], self.veth[host]
            sh("ip", "-n", ns, "link", "set", "lo", "up")
            self.exec_quiet(host, "sysctl", "-qw", f"net.ipv6.conf.{dev}.disable_ipv6=1")  # no ND/MLD packets
            if self.rps:  # every packet this end receives goes through one CPU's backlog, in arrival order
                self.exec_quiet(host, "sh", "-c", f"echo 1 > /sys/class/net/{dev}/queues/rx-0/rps_cpus")
            sh("ip", "-n", ns, "addr", "add", f"{ADDRESS[host]}/{PREFIX_LEN}", "dev", dev)
            sh("ip", "-n", ns, "link", "set", dev, "up")

    def exec_quiet(self, host: str, *cmd: str) -> subprocess.CompletedProcess:
        return sh("ip", "netns", "exec", self.ns[host], *cmd, check=False)

    def wrap(self, host: str, cmd: list[str], nice: int = 0) -> list[str]:
        return ["ip", "netns", "exec", self.ns[host], *niced(cmd, nice)]

    def topology(self) -> dict:
        out = {}
        for host in (CAMERA, MAIN):
            ns = self.ns[host]
            links = json.loads(sh("ip", "-j", "-n", ns, "link", "show").stdout or "[]")
            addrs = json.loads(sh("ip", "-j", "-n", ns, "addr", "show").stdout or "[]")
            routes = json.loads(sh("ip", "-j", "-n", ns, "route", "show", "table", "all").stdout or "[]")
            out[host] = {
                "namespace": ns,
                "links": sorted(link["ifname"] for link in links),
                "addresses": sorted(f"{a['local']}/{a['prefixlen']}" for link in addrs
                                    for a in link.get("addr_info", [])),
                "routes": sorted(r.get("dst", "?") + (f" via {r['gateway']}" if "gateway" in r else "")
                                 for r in routes if r.get("type", "unicast") == "unicast"
                                 and r.get("table", "main") == "main"),
            }
        return out

    def link_stats(self) -> dict:
        out = {}
        for host in (CAMERA, MAIN):
            info = json.loads(sh("ip", "-j", "-s", "-n", self.ns[host], "link", "show", "dev",
                                 self.veth[host]).stdout)[0]
            s = info["stats64"]
            out[host] = {"rx_bytes": s["rx"]["bytes"], "rx_packets": s["rx"]["packets"],
                         "rx_multicast": s["rx"]["multicast"], "tx_bytes": s["tx"]["bytes"],
                         "tx_packets": s["tx"]["packets"], "rx_dropped": s["rx"]["dropped"],
                         "tx_dropped": s["tx"]["dropped"]}
        return out

    def pids(self, host: str) -> list[int]:
        if self.ns[host] not in self.created:
            return []
        res = sh("ip", "netns", "pids", self.ns[host], check=False)
        return [int(p) for p in res.stdout.split() if p.isdigit()]

    def teardown(self) -> list[str]:
        """Kill whatever still runs in the namespaces, delete them (their veth ends go with them); the
        problems left, if any."""
        problems = []
        for host in (CAMERA, MAIN):
            for _ in range(50):
                pids = self.pids(host)
                if not pids:
                    break
                for pid in pids:
                    kill_quietly(pid, signal.SIGKILL)
                time.sleep(0.1)
            else:
                problems.append(f"processes left in {self.ns[host]}: {self.pids(host)}")
        for ns in list(self.created):
            for _ in range(20):
                if sh("ip", "netns", "del", ns, check=False).returncode == 0 or ns not in netns_list():
                    self.created.remove(ns)
                    break
                time.sleep(0.2)
            else:
                problems.append(f"cannot delete namespace {ns}")
        for dev in self.veth.values():  # never made out here; a half-made pair would be
            if dev in root_links():
                sh("ip", "link", "del", dev, check=False)
        left = [ns for ns in self.ns.values() if ns in netns_list()]
        left += [dev for dev in self.veth.values() if dev in root_links()]
        if left:
            problems.append(f"still present: {', '.join(left)}")
        return problems


def host_cpus(pin: bool) -> dict[str, set[int] | None]:
    """Each host's CPUs: the camera box the last one this process may use, the main PC the others (none: no
    pinning, or a single CPU)."""
    mine = sorted(os.sched_getaffinity(0))
    if not pin or len(mine) < 2:
        return {CAMERA: None, MAIN: None}
    return {CAMERA: {mine[-1]}, MAIN: set(mine[:-1])}


def niced(cmd: list[str], nice: int) -> list[str]:
    return ["nice", "-n", str(nice), *cmd] if nice else cmd


def netns_list() -> list[str]:
    res = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True)
    return [line.split()[0] for line in res.stdout.splitlines() if line.strip()]


def root_links() -> list[str]:
    res = subprocess.run(["ip", "-o", "link", "show"], capture_output=True, text=True)
    return [m.group(1) for m in re.finditer(r"^\d+: ([^:@]+)", res.stdout, re.M)]


def netns_usable() -> str | None:
    """Why this machine cannot run the script (None: it can)."""
    if os.geteuid() != 0:
        return "needs root (it creates network namespaces and a veth pair)"
    if shutil.which("ip") is None:
        return "needs the ip command (iproute2)"
    probe = f"gs2h-check-{os.getpid()}"
    res = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if res.returncode != 0:
        return f"ip netns does not work here: {res.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return None


# -- what the namespaces used -------------------------------------------------------------------------------
def udp_drops(pids: list[int]) -> dict[str, int]:
    """Datagrams each UDP socket of these processes dropped (a full receive buffer), by process and port."""
    owner = {}
    for pid in pids:
        try:
            name = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
            label = next((a.decode() for a in name if b"gaitstab_nodes." in a or b"--probe" == a), "")
            label = {"--probe": "probe"}.get(label, label.replace("gaitstab_nodes.", "")) or Path(name[0].decode()).name
            for fd in Path(f"/proc/{pid}/fd").iterdir():
                try:
                    link = os.readlink(fd)
                except OSError:
                    continue
                if link.startswith("socket:["):
                    owner[link[8:-1]] = f"{label}[{pid}]"
        except OSError:
            continue
    out = {}
    if not pids:
        return out
    try:
        lines = Path(f"/proc/{pids[0]}/net/udp").read_text().splitlines()[1:]
    except OSError:
        return out
    for line in lines:
        f = line.split()
        port, inode, drops = int(f[1].split(":")[1], 16), f[9], int(f[-1])
        if drops:
            out[f"{owner.get(inode, '?')}:{port}"] = drops
    return out


def udp_bindings(pid: int) -> list[str]:
    """Local addresses of the UDP sockets of ``pid``'s network namespace (/proc/PID/net/udp)."""
    out = set()
    try:
        lines = Path(f"/proc/{pid}/net/udp").read_text().splitlines()[1:]
    except OSError:
        return []
    for line in lines:
        hexaddr = line.split()[1].split(":")[0]
        out.add(".".join(str(int(hexaddr[i:i + 2], 16)) for i in (6, 4, 2, 0)))
    return sorted(out)


def shm_mapped(pids: list[int]) -> list[str]:
    """Fast DDS shared-memory segments mapped by any of ``pids``."""
    out = set()
    for pid in pids:
        try:
            for line in Path(f"/proc/{pid}/maps").read_text().splitlines():
                if "/dev/shm/fastrtps" in line or "/dev/shm/fastdds" in line:
                    out.add(line.split()[-1])
        except OSError:
            continue
    return sorted(out)


def udp_counters(pid: int) -> dict[str, int]:
    """UDP and IP reassembly counters of ``pid``'s network namespace (/proc/PID/net/snmp)."""
    try:
        lines = Path(f"/proc/{pid}/net/snmp").read_text().splitlines()
    except OSError:
        return {}
    table = {}
    for head, values in zip(lines[::2], lines[1::2]):
        name = head.split(":")[0]
        table[name] = dict(zip(head.split()[1:], (int(v) for v in values.split()[1:])))
    udp, ip = table.get("Udp", {}), table.get("Ip", {})
    keys = ("InDatagrams", "OutDatagrams", "RcvbufErrors", "SndbufErrors", "InErrors", "NoPorts")
    out = {k: udp.get(k, 0) for k in keys}
    out["ReasmFails"] = ip.get("ReasmFails", 0)
    out.update(multicast_counters(pid))
    return out


def multicast_groups(pid: int, dev: str) -> list[str]:
    """IPv4 multicast groups joined on ``dev`` in ``pid``'s network namespace (/proc/PID/net/igmp)."""
    out, current = [], None
    try:
        lines = Path(f"/proc/{pid}/net/igmp").read_text().splitlines()[1:]
    except OSError:
        return out
    for line in lines:
        if not line.startswith(("\t", " ")):
            fields = line.split()
            current = fields[1].rstrip(":") if len(fields) > 1 else None
        elif current == dev:
            g = line.split()[0]
            out.append(".".join(str(int(g[i:i + 2], 16)) for i in (6, 4, 2, 0)))
    return sorted(out)


def multicast_counters(pid: int) -> dict[str, int]:
    """IP multicast packets received and sent in ``pid``'s network namespace since it was made (IpExt of
    /proc/PID/net/netstat; the veth's own multicast counter is not kept by the driver)."""
    try:
        lines = Path(f"/proc/{pid}/net/netstat").read_text().splitlines()
    except OSError:
        return {}
    for head, values in zip(lines[::2], lines[1::2]):
        if head.startswith("IpExt:"):
            t = dict(zip(head.split()[1:], (int(v) for v in values.split()[1:])))
            return {"InMcastPkts": t.get("InMcastPkts", 0), "OutMcastPkts": t.get("OutMcastPkts", 0)}
    return {}


def cmdlines(pids: list[int]) -> dict[int, str]:
    out = {}
    for pid in pids:
        try:
            out[pid] = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()[:160]
        except OSError:
            pass
    return out


# -- the probe (run inside a namespace) ---------------------------------------------------------------------
def run_probe(role: str, out_path: Path, ready_path: Path) -> int:
    """Subscribe the topics of ``role``, write ``topic stamp_ns receive_ns`` per message (receive time on the
    system clock) to ``out_path``; ``ready_path`` once every topic but /scan has a publisher (across the veth
    too); the ROS node names it sees at the end."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from rclpy.signals import SignalHandlerOptions

    from gaitstab_msgs.msg import CenterOfMass, FallRisk, GaitState
    from sensor_msgs.msg import LaserScan

    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f"two_hosts_probe_{role}", start_parameter_services=False)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    out = open(out_path, "w")
    classes = {"/scan": LaserScan, "/gait_state": GaitState, "/com_state": CenterOfMass, "/fall_risk": FallRisk}
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)

    def callback(topic):
        # message info: the writer's source timestamp (taken by Fast DDS when the sender published) and the
        # reception timestamp (when Fast DDS received it here, before this Python callback), both on the
        # system clock of the host that took them; the probe's own scheduling delay is in neither
        def cb(msg, info):
            s = msg.header.stamp
            out.write(f"{topic} {s.sec * 1_000_000_000 + s.nanosec} {info['source_timestamp']} "
                      f"{info['received_timestamp']}\n")
        return cb

    subs = {t: node.create_subscription(classes[t], t, callback(t),
                                        qos_profile_sensor_data if t in SENSOR_TOPICS else reliable)
            for t in PROBE_TOPICS[role]}
    ready = False
    last_look = time.monotonic()
    seen: set[str] = set()  # every node this probe has seen in the domain, while it ran

    def look() -> None:
        seen.update(f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces())

    try:
        while not stop and rclpy.ok():
            ex.spin_once(timeout_sec=0.05)
            if not ready and all(s.get_publisher_count() > 0 for t, s in subs.items() if t not in SENSOR_TOPICS):
                ready = True
                look()
                ready_path.write_text(json.dumps({"t_ns": time.time_ns(), "nodes": sorted(seen)}))
            if time.monotonic() - last_look > 0.5:
                out.flush()
                look()
                last_look = time.monotonic()
        look()
        out.write(f"#nodes {json.dumps(sorted(seen))}\n")
    finally:
        out.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def read_probe(path: Path) -> tuple[dict[str, dict[int, tuple[int, int]]], list[str]]:
    """topic -> {stamp: (source time, reception time) of its first message}, and the node names seen."""
    arrivals: dict[str, dict[int, tuple[int, int]]] = {}
    nodes: list[str] = []
    if not path.is_file():
        return arrivals, nodes
    for line in path.read_text().splitlines():
        if line.startswith("#nodes "):
            nodes = json.loads(line[7:])
            continue
        parts = line.split()
        if len(parts) != 4:
            continue
        arrivals.setdefault(parts[0], {}).setdefault(int(parts[1]), (int(parts[2]), int(parts[3])))
    return arrivals, nodes


def stats_ms(values_ns: list[int]) -> dict | None:
    import numpy as np

    if not values_ns:
        return None
    a = np.asarray(values_ns, dtype=float) * 1e-6
    return {"n": int(a.size), "median_ms": round(float(np.median(a)), 3),
            "p95_ms": round(float(np.percentile(a, 95)), 3), "max_ms": round(float(a.max()), 3)}


SENT, RECEIVED = 0, 1


COM_TRACE_WRAPPER = """\
# scripts/two_hosts.py --trace-com: com_estimator as gaitstab launch runs it, each input callback logged first
# (callback start, the message's stamp, and from its message info the DDS source and reception times)
import os, sys, time
import gaitstab_nodes.com_estimator_node as node_module
_log = open(os.environ["GAITSTAB_COM_TRACE"], "w", buffering=1)
def _traced(name):
    original = getattr(node_module.ComEstimatorNode, name)
    def callback(self, msg, info):  # two arguments: rclpy passes the message info
        s = msg.header.stamp
        _log.write(f"{time.time_ns()} {name} {s.sec * 1000000000 + s.nanosec} "
                   f"{info['source_timestamp']} {info['received_timestamp']}\\n")
        return original(self, msg)
    setattr(node_module.ComEstimatorNode, name, callback)
for _name in ("on_camera_info", "on_depth", "on_keypoints", "on_gait_state"):
    _traced(_name)
sys.argv[0] = node_module.__file__
sys.exit(node_module.main())
"""


def com_trace_order(path: Path) -> dict | None:
    """From the --trace-com log: camera messages (depth, keypoints) whose stamp precedes a gait_state's that
    the com_estimator (a) received from DDS after that gait_state: the network or transport reordered them, or
    (b) received before it but served after it: its executor took the gait_state first."""
    import bisect

    if not path.is_file():
        return None
    rows = []
    for line in path.read_text().splitlines():
        f = line.split()
        if len(f) == 5:
            rows.append((int(f[0]), f[1], int(f[2]), int(f[3]), int(f[4])))
    gaits = sorted((r for r in rows if r[1] == "on_gait_state"), key=lambda r: r[2])
    stamps = [g[2] for g in gaits]
    received_after = served_after = 0
    examples = []
    for r in rows:
        if r[1] not in ("on_depth", "on_keypoints"):
            continue
        j = bisect.bisect_right(stamps, r[2])
        if j >= len(gaits):
            continue
        g = gaits[j]  # the first gait_state stamped after this camera message
        if r[4] > g[4]:
            received_after += 1
        elif r[0] > g[0]:
            served_after += 1
            if len(examples) < 3:
                examples.append({"camera": r[1][3:], "stamp_ns": r[2], "gait_stamp_ns": g[2],
                                 "received_before_ms": round((g[4] - r[4]) * 1e-6, 3),
                                 "served_after_ms": round((r[0] - g[0]) * 1e-6, 3)})
    return {"callbacks": len(rows), "received_after_the_gait_state": received_after,
            "served_after_the_gait_state": served_after, "examples": examples}


def trace_arrivals(path: Path) -> dict[str, dict[int, tuple[int, int]]]:
    """The --trace-com log as probe arrivals: topic -> {stamp: (source time, reception time)}."""
    names = {"on_gait_state": "/gait_state", "on_depth": "/camera/depth/image_raw", "on_keypoints": "/body_keypoints",
             "on_camera_info": "/camera/depth/camera_info"}
    out: dict[str, dict[int, tuple[int, int]]] = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            f = line.split()
            if len(f) == 5 and f[1] in names:
                out.setdefault(names[f[1]], {}).setdefault(int(f[2]), (int(f[3]), int(f[4])))
    return out


def latencies(main: dict, cam: dict) -> dict:
    """Latencies from the probes' message infos, matched by header stamp: a message's source timestamp (when its
    publisher wrote it, on the publisher's host) to another's reception timestamp (on the probe's host). Both
    namespaces read the same kernel clock, so a time taken on one host compares with one taken on the other
    (on two machines that needs their clocks synchronised: docs/two_hosts.md)."""
    def span(a: dict, ia: int, b: dict, ib: int) -> list[int]:
        return [b[s][ib] - a[s][ia] for s in a if s in b]

    scan, g_main, c_main = main.get("/scan", {}), main.get("/gait_state", {}), main.get("/com_state", {})
    g_cam = cam.get("/gait_state", {})
    return {
        # the scan published by the replay -> its fall_risk received on the main PC (through the camera box)
        "fall_risk": stats_ms(span(scan, SENT, main.get("/fall_risk", {}), RECEIVED)),
        # the gait_state published by the leg tracker (main PC) -> its com_state received on the main PC
        "com_state": stats_ms(span(g_main, SENT, c_main, RECEIVED)),
        # the parts of that path: one way main PC -> camera box, the com_estimator (from the gait_state's
        # reception on the camera box to the com_state's publication there), one way camera box -> main PC;
        # "received on the camera box" is the com_estimator's own reception with --trace-com, else the camera box
        # probe's (another process: its reception thread may run a little after the com_estimator's)
        "gait_state_main_to_camera": stats_ms(span(g_main, SENT, g_cam, RECEIVED)),
        "com_estimator": stats_ms(span(g_cam, RECEIVED, c_main, SENT)),
        "com_state_camera_to_main": stats_ms(span(c_main, SENT, c_main, RECEIVED)),
        # for scale, on the main PC alone: scan published -> the leg tracker's gait_state published
        "gait_state_local": stats_ms(span(scan, SENT, g_main, SENT)),
    }


# -- the run ----------------------------------------------------------------------------------------------
def wait_for(proc: subprocess.Popen, deadline: float, what: str) -> int:
    while True:
        try:
            return proc.wait(timeout=min(1.0, max(0.1, deadline - time.monotonic())))
        except subprocess.TimeoutExpired:
            if time.monotonic() > deadline:
                raise RunTimeout(f"{what} still running at the --timeout") from None


def tail(path: Path, n: int = 15) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return ""


def replay_summary(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def run_two_hosts(args, tmp: Path, out: Path, procs: Procs, net: NetPair, result: dict, deadline: float) -> None:
    from gaitstab_ros.replay.contract import load_contract

    contract_path = args.contract or (ROOT / "config" / "replay.yaml")
    contract = load_contract(contract_path)
    bag = input_bag(args, contract, tmp)
    result["bag"] = str(bag)
    payload = camera_payload_bytes(bag, [i.topic for i in contract.inputs])
    with_detector = ("/camera/color/image_raw" in [i.topic for i in contract.inputs]
                     and "/camera/color/image_raw" in payload)
    nodes = {CAMERA: NODES[CAMERA] + (["pose_detector"] if with_detector else []), MAIN: NODES[MAIN]}
    result["nodes"] = nodes
    if not with_detector:
        log("camera box runs com_estimator alone: the replay publishes no RGB images (the bag's body_keypoints "
            "stand for the detector's)")
    setup = tmp / "setup"
    setup.mkdir()
    graphs = {h: graph_file(h, nodes[h], setup, trace_com=args.trace_com) for h in (CAMERA, MAIN)}
    peers = [ADDRESS[CAMERA], ADDRESS[MAIN]]
    profiles = {}
    for h in (CAMERA, MAIN):
        profiles[h] = setup / f"fastdds_{h}.xml"
        profiles[h].write_text(fastdds_profile(ADDRESS[h], peers))
    domain = args.domain if args.domain is not None else 1 + os.getpid() % 101
    result["rps"] = not args.no_rps
    result["nice"] = args.nice
    result["load"] = args.load
    result["dds"] = {"domain": domain, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_STATIC_PEERS": None,
                     "profiles": {h: str(p) for h, p in profiles.items()}, "initial_peers": peers,
                     "udp_ports": list(rtps_ports(domain))}
    logs = tmp / "logs"
    logs.mkdir()

    net.up()
    result["namespaces"] = dict(net.ns)
    result["veth"] = dict(net.veth)
    topo = net.topology()
    result["topology"] = topo
    for h in (CAMERA, MAIN):
        t = topo[h]
        log(f"{h}: namespace {t['namespace']}, links {', '.join(t['links'])}, addresses {', '.join(t['addresses'])}, "
            f"routes {', '.join(t['routes']) or 'none'}")
    log(f"DDS domain {domain}, profiles {profiles[CAMERA].name} / {profiles[MAIN].name} (UDPv4 on the veth address "
        f"only, no shared memory, no multicast listener, initial peers {' '.join(peers)}; UDP ports "
        f"{rtps_ports(domain)[0]}-{rtps_ports(domain)[1]})")

    envs = {h: dds_env(domain, profiles[h], tmp / "ros_log" / h) for h in (CAMERA, MAIN)}
    cpus = host_cpus(args.pin)
    result["cpus"] = {h: sorted(c) if c else None for h, c in cpus.items()}
    if cpus[CAMERA]:
        log(f"CPUs: camera box {sorted(cpus[CAMERA])}, main PC {sorted(cpus[MAIN])} (as two machines would have)")
    t_start = time.time_ns()
    for h in (CAMERA, MAIN):
        procs.start(f"launch_{h}", net.wrap(h, gaitstab() + ["launch", str(graphs[h])], args.nice), envs[h],
                    logs / f"launch_{h}.log", cpus=cpus[h])
    for h in (CAMERA, MAIN):
        procs.start(f"probe_{h}", net.wrap(h, [python(), str(Path(__file__).resolve()), "--probe", h,
                                               "--probe-out", str(tmp / f"probe_{h}.txt")], args.nice),
                    envs[h], logs / f"probe_{h}.log", cpus=cpus[h])
    # both probes see their topics' publishers on the other host: discovery across the veth works
    ready_at = {}
    while len(ready_at) < 2:
        for h in (CAMERA, MAIN):
            f = tmp / f"probe_{h}.txt.ready"
            if h not in ready_at and f.is_file():
                ready_at[h] = json.loads(f.read_text())
        for name, proc, _ in procs.items:
            if proc.poll() is not None:
                raise SetupError(f"{name} exited with code {proc.returncode} before the graph was up:\n"
                                 + tail(logs / f"{name}.log"))
        if time.monotonic() > deadline:
            raise RunTimeout("the hosts had not discovered each other at the --timeout")
        time.sleep(0.1)
    result["discovery_s"] = round((max(r["t_ns"] for r in ready_at.values()) - t_start) * 1e-9, 2)
    log(f"both hosts see each other's publishers {result['discovery_s']:.2f} s after the launchers started")

    before = net.link_stats()
    pid_of = {h: net.pids(h)[0] for h in (CAMERA, MAIN)}
    udp_before = {h: udp_counters(pid_of[h]) for h in (CAMERA, MAIN)}
    hogs = [subprocess.Popen([python(), "-c", "while True: pass"], start_new_session=True)
            for _ in range(args.load)]
    for i, hog in enumerate(hogs):
        procs.items.append((f"load_{i}", hog, open(os.devnull, "w")))
    if hogs:
        log(f"{len(hogs)} busy loops on this machine's CPUs during the two-host replay (--load)")
    bags = {"two_hosts": out / "two_hosts_outputs", "one_host": out / "one_host_outputs"}
    summary = tmp / "replay_two_hosts.json"
    cmd = gaitstab() + ["replay", str(bag), "--out", str(bags["two_hosts"]), "--mode", "lockstep",
                        "--summary-json", str(summary)]
    if args.contract is not None:
        cmd += ["--contract", str(args.contract)]
    log(f"replaying {bag} in lockstep from the main PC (attach mode) ...")
    rp = procs.start("replay_two_hosts", net.wrap(MAIN, cmd, args.nice), envs[MAIN], logs / "replay_two_hosts.log",
                     cpus=cpus[MAIN])
    rc = wait_for(rp, deadline, "the two-host replay")
    for i in range(len(hogs)):
        procs.stop(f"load_{i}")
    after = net.link_stats()
    udp_after = {h: udp_counters(pid_of[h]) for h in (CAMERA, MAIN)}
    in_ns = {h: net.pids(h) for h in (CAMERA, MAIN)}
    result["replay_two_hosts"] = {"exit": rc, "summary": replay_summary(summary)}
    log(f"two-host replay: exit {rc}")
    if rc != 0:
        log(tail(logs / "replay_two_hosts.log"))

    # what the namespaces used, while everything still runs
    crossed = {"camera_to_main_bytes": after[CAMERA]["tx_bytes"] - before[CAMERA]["tx_bytes"],
               "main_to_camera_bytes": after[MAIN]["tx_bytes"] - before[MAIN]["tx_bytes"],
               "camera_to_main_packets": after[CAMERA]["tx_packets"] - before[CAMERA]["tx_packets"],
               "main_to_camera_packets": after[MAIN]["tx_packets"] - before[MAIN]["tx_packets"]}
    sockets = {h: udp_bindings(in_ns[h][0]) if in_ns[h] else [] for h in (CAMERA, MAIN)}
    shm = shm_mapped(in_ns[CAMERA] + in_ns[MAIN])
    result["traffic"] = {
        "during_replay": crossed, "veth_counters_at_end": after,
        "camera_payload_bytes_in_bag": payload, "udp_socket_addresses": sockets, "shm_segments_mapped": shm,
        "udp_socket_drops": {h: udp_drops(in_ns[h]) for h in (CAMERA, MAIN)},
        "udp_during_replay": {h: {k: udp_after[h].get(k, 0) - udp_before[h].get(k, 0) for k in udp_after[h]}
                              for h in (CAMERA, MAIN)},
        "processes_in_namespaces": {h: cmdlines(in_ns[h]) for h in (CAMERA, MAIN)},
    }
    # multicast: packets counted by the namespaces' IP stacks since they were made; groups joined on the veth
    mcast = {h: multicast_counters(in_ns[h][0]) if in_ns[h] else {} for h in (CAMERA, MAIN)}
    groups = {h: multicast_groups(in_ns[h][0], net.veth[h]) if in_ns[h] else [] for h in (CAMERA, MAIN)}
    result["traffic"]["multicast_packets_since_namespaces_made"] = mcast
    result["traffic"]["multicast_groups_joined_on_veth"] = groups
    on_veth = (all(set(sockets[h]) == {ADDRESS[h]} for h in (CAMERA, MAIN)) and not shm
               and all(g == ["224.0.0.1"] for g in groups.values())  # the all-hosts group every interface has
               and all(v.get("InMcastPkts", 1) == 0 for v in mcast.values())
               and crossed["main_to_camera_bytes"] >= sum(payload.values())
               and all(set(topo[h]["links"]) == {"lo", net.veth[h]} for h in (CAMERA, MAIN))
               and all(len(topo[h]["routes"]) == 1 for h in (CAMERA, MAIN)))
    result["traffic"]["kept_on_veth"] = on_veth

    for h in (CAMERA, MAIN):
        procs.stop(f"probe_{h}")
    for h in (MAIN, CAMERA):
        result.setdefault("launch_exit", {})[h] = procs.stop(f"launch_{h}")
    arrivals = {}
    for h in (CAMERA, MAIN):
        arrivals[h], seen = read_probe(tmp / f"probe_{h}.txt")
        result.setdefault("nodes_seen", {})[h] = seen
    traced = trace_arrivals(tmp / "com_trace.txt") if args.trace_com else {}
    result["latency"] = latencies(arrivals[MAIN], traced if traced.get("/gait_state") else arrivals[CAMERA])
    result["latency_camera_reception_by"] = "com_estimator (--trace-com)" if traced.get("/gait_state") else "probe"
    if args.trace_com:
        result["com_trace"] = com_trace_order(tmp / "com_trace.txt")
    expected = sorted({f"/{n}" for h in (CAMERA, MAIN) for n in nodes[h]}
                      | {"/gaitstab_replay", f"/two_hosts_probe_{CAMERA}", f"/two_hosts_probe_{MAIN}"})
    result["nodes_expected"] = expected
    # discovery reached the two hosts' participants and nothing else (each probe saw exactly these)
    result["nodes_seen_ok"] = all(result["nodes_seen"][h] == expected for h in (CAMERA, MAIN))
    result["teardown_problems"] = net.teardown()
    result["two_host_cleanup_ok"] = not result["teardown_problems"]

    # the same bag on one host (after the namespaces are gone: nothing else competes for the CPUs)
    env1 = {k: v for k, v in os.environ.items() if k not in DDS_VARS}
    env1.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1",
                ROS_LOG_DIR=str(tmp / "ros_log" / "one_host"))
    graph = ROOT / "config" / ("graph_with_detector.yaml" if with_detector else "graph.yaml")
    summary1 = tmp / "replay_one_host.json"
    cmd = gaitstab() + ["replay", str(bag), "--out", str(bags["one_host"]), "--graph", str(graph),
                        "--mode", "lockstep", "--summary-json", str(summary1)]
    if args.contract is not None:
        cmd += ["--contract", str(args.contract)]
    if args.reference is None:
        log(f"replaying the same bag on one host (--graph {graph.relative_to(ROOT)}) ...")
    if args.reference is not None:
        bags["one_host"] = args.reference.resolve()
        log(f"comparing with the one-host outputs {bags['one_host']} (--reference; not replayed again)")
        rc1 = 0
        result["replay_one_host"] = {"exit": 0, "summary": {}, "reference": str(bags["one_host"])}
    else:
        rp1 = procs.start("replay_one_host", niced(cmd, args.nice), env1, logs / "replay_one_host.log")
        rc1 = wait_for(rp1, deadline, "the one-host replay")
        result["replay_one_host"] = {"exit": rc1, "summary": replay_summary(summary1)}
    log(f"one-host replay: exit {rc1}")
    if rc1 != 0:
        log(tail(logs / "replay_one_host.log"))

    if rc == 0 and rc1 == 0:
        cmp = subprocess.run([python(), str(ROOT / "scripts" / "compare_bags.py"), str(bags["two_hosts"]),
                              str(bags["one_host"]), "--rtol", "0"], capture_output=True, text=True,
                             timeout=max(10.0, deadline - time.monotonic()))
        text = (cmp.stdout + cmp.stderr).strip()
        result["compare"] = {"exit": cmp.returncode, "equal": cmp.returncode == 0, "output": text}
    else:
        result["compare"] = {"exit": None, "equal": False, "output": "not compared: a replay failed"}
    result["bags"] = {k: str(v) for k, v in bags.items()}


def fmt_stats(s: dict | None) -> str:
    if not s:
        return "no samples"
    return f"n {s['n']:>5}  median {s['median_ms']:7.2f}  p95 {s['p95_ms']:7.2f}  max {s['max_ms']:8.2f}"


def print_summary(result: dict) -> None:
    print("\n== two hosts (network namespaces joined by one veth pair) ==")
    if "namespaces" in result:
        print(f"  camera box {result['namespaces'][CAMERA]} {ADDRESS[CAMERA]}: {', '.join(result['nodes'][CAMERA])}")
        print(f"  main PC    {result['namespaces'][MAIN]} {ADDRESS[MAIN]}: {', '.join(result['nodes'][MAIN])}, "
              "replay (attach mode), probe")
    if "dds" in result:
        d = result["dds"]
        print(f"  DDS: domain {d['domain']}, Fast DDS profile per host (UDPv4 on its veth address only, no SHM, no "
              f"multicast listener, initial peers {' '.join(d['initial_peers'])}), UDP {d['udp_ports'][0]}-"
              f"{d['udp_ports'][1]}")
    if result.get("cpus", {}).get(CAMERA):
        print(f"  CPUs: camera box {result['cpus'][CAMERA]}, main PC {result['cpus'][MAIN]}"
              + (f", niceness {result['nice']}" if result.get("nice") else ""))
    if "rps" in result:
        print(f"  veth receive steering to one CPU (rps_cpus): {'on' if result['rps'] else 'off (--no-rps)'}"
              + (f"; {result['load']} busy loops during the two-host replay (--load)" if result.get("load") else ""))
    if "discovery_s" in result:
        print(f"  discovery across the veth: {result['discovery_s']:.2f} s from the launchers' start")
    for key, label in (("replay_two_hosts", "two-host replay"), ("replay_one_host", "one-host replay")):
        r = result.get(key)
        if r and r.get("reference"):
            print(f"  {label}: not run, the outputs of {r['reference']} instead (--reference)")
        elif r:
            s = r.get("summary", {})
            n_out = s.get("messages_out", {})
            print(f"  {label}: exit {r['exit']}, {s.get('bag_s', 0):.1f} s of bag in {s.get('wall_s', 0):.1f} s, "
                  f"out {', '.join(f'{t} {n}' for t, n in n_out.items())}, timeouts {s.get('timeouts')}")
    c = result.get("compare")
    if c:
        first = c["output"].splitlines()[0] if c["output"] else ""
        print(f"  outputs two hosts vs one host (compare_bags --rtol 0): {'EQUAL' if c['equal'] else 'DIFFERENT'}"
              f" - {first}" + ("" if c["equal"] else f"\n    {c['output'][:1500]}"))
    lat = result.get("latency")
    if lat:
        print("  latency [ms] (DDS source/reception timestamps, system clock shared by both namespaces):")
        labels = {"com_state": "com_state: gait_state published (main PC) -> com_state received (main PC)",
                  "gait_state_main_to_camera": "  gait_state main PC -> camera box (one way)*",
                  "com_estimator": "  com_estimator: gait_state received* -> com_state published",
                  "com_state_camera_to_main": "  com_state camera box -> main PC (one way)",
                  "fall_risk": "fall_risk: scan published (main PC) -> fall_risk received (main PC)",
                  "gait_state_local": "for scale, local: scan published -> gait_state published"}
        for k, label in labels.items():
            print(f"    {label:<76} {fmt_stats(lat.get(k))}")
        print(f"    * received on the camera box by the {result.get('latency_camera_reception_by', 'probe')}")
        for key, label in (("replay_two_hosts", "two hosts"), ("replay_one_host", "one host")):
            rl = result.get(key, {}).get("summary", {}).get("latency", {})
            if rl:
                print(f"    replay's own, scan publish -> arrival ({label}): " + ", ".join(
                    f"{t} p50 {v['p50_ms']:.2f} / p99 {v['p99_ms']:.2f} / max {v['max_ms']:.2f}"
                    for t, v in rl.items() if t in ("/com_state", "/fall_risk")))
    co = result.get("com_trace")
    if co:
        print(f"  com_estimator trace: camera messages it received after the gait_state they precede "
              f"{co['received_after_the_gait_state']}; received before but served after it "
              f"{co['served_after_the_gait_state']} (of {co['callbacks']} callbacks)"
              + (f"; e.g. {co['examples'][0]}" if co["examples"] else ""))
    t = result.get("traffic")
    if t:
        cr = t["during_replay"]
        pb = sum(t["camera_payload_bytes_in_bag"].values())
        print(f"  traffic on the veth during the replay: main PC -> camera box "
              f"{cr['main_to_camera_bytes'] / 1e6:.1f} MB in {cr['main_to_camera_packets']} packets (camera payloads "
              f"in the bag {pb / 1e6:.1f} MB), camera box "
              f"-> main PC {cr['camera_to_main_bytes'] / 1e6:.2f} MB in {cr['camera_to_main_packets']} packets")
        mc = t.get("multicast_packets_since_namespaces_made", {})
        sent = sum(v.get("OutMcastPkts", 0) for v in mc.values())
        got = sum(v.get("InMcastPkts", 0) for v in mc.values())
        u = t.get("udp_during_replay", {})
        if u:
            print("  UDP during the replay: " + "; ".join(
                f"{h} in {v.get('InDatagrams')} out {v.get('OutDatagrams')} receive-buffer errors "
                f"{v.get('RcvbufErrors')} reassembly failures {v.get('ReasmFails')}" for h, v in u.items()))
            drops = {h: d for h, d in t.get("udp_socket_drops", {}).items() if d}
            if drops:
                print(f"    datagrams dropped by full receive buffers, per socket: {drops}")
        print(f"  kept on the veth: {'yes' if t['kept_on_veth'] else 'NO'} (UDP sockets bound to "
              f"{t['udp_socket_addresses']}; SHM segments mapped: {len(t['shm_segments_mapped'])}; multicast groups "
              f"joined on the veth: {t.get('multicast_groups_joined_on_veth')}; multicast packets received {got}, "
              f"sent {sent}: Fast DDS 2.14 still sends each participant announcement to 239.255.0.1 as well, "
              "which nobody here listens to - docs/two_hosts.md)")
    if "nodes_seen" in result:
        print(f"  nodes seen in the domain (main PC probe): {', '.join(result['nodes_seen'].get(MAIN, []))}"
              f" - {'as expected, on both hosts' if result.get('nodes_seen_ok') else 'NOT the expected set'}")
    if "cleanup" in result:
        cl = result["cleanup"]
        done = "namespaces, veth and processes removed" if cl["ok"] else "PROBLEMS: " + "; ".join(cl["problems"])
        print(f"  cleanup: {done}")
    if result.get("error"):
        print(f"  error: {result['error']}")
    print(f"  result: {result.get('status', '?')}")


# -- --compare-dds: what the ROS-level discovery settings do between the two namespaces ------------------------
COMPARE_SETTINGS = {
    "profile": "this script's Fast DDS profile (SUBNET, no static peers)",
    "subnet": "ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, Fast DDS defaults",
    "subnet+static_peers": "SUBNET + ROS_STATIC_PEERS=10.213.0.1;10.213.0.2",
    "localhost+static_peers": "LOCALHOST + ROS_STATIC_PEERS=10.213.0.1;10.213.0.2 (not used: the brief rules it out)",
}


def run_chatter(role: str, seconds: float, out_path: Path) -> int:
    """--compare-dds's talker (camera box) or listener (main PC): 100 kB messages at 10 Hz."""
    import rclpy
    from std_msgs.msg import String

    rclpy.init()
    node = rclpy.create_node(f"two_hosts_{role}")
    t0, n = time.monotonic(), 0
    if role == "talk":
        pub = node.create_publisher(String, "two_hosts_chatter", 10)
        msg = String(data="x" * 100_000)
        while time.monotonic() - t0 < seconds:
            pub.publish(msg)
            n += 1
            rclpy.spin_once(node, timeout_sec=0.1)
    else:
        got = []
        node.create_subscription(String, "two_hosts_chatter", lambda m: got.append(1), 10)
        while time.monotonic() - t0 < seconds:
            rclpy.spin_once(node, timeout_sec=0.1)
        n = len(got)
    mc = multicast_counters(os.getpid())
    dev = next((d for d in os.listdir("/sys/class/net") if d != "lo"), "")
    out_path.write_text(json.dumps({"count": n, "shm": shm_mapped([os.getpid()]), "udp": udp_bindings(os.getpid()),
                                    "mcast_out": mc.get("OutMcastPkts", 0), "mcast_in": mc.get("InMcastPkts", 0),
                                    "groups": multicast_groups(os.getpid(), dev)}))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def compare_dds(tmp: Path, procs: Procs, nets: list, seconds: float = 8.0) -> dict:
    out = {}
    peers = [ADDRESS[CAMERA], ADDRESS[MAIN]]
    for i, (key, label) in enumerate(COMPARE_SETTINGS.items()):
        net = NetPair(f"{os.getpid()}{'abcd'[i]}")
        nets.append(net)
        net.up()
        envs = {}
        for h in (CAMERA, MAIN):
            env = {k: v for k, v in os.environ.items() if k not in DDS_VARS}
            env.update(ROS_DOMAIN_ID="7", RMW_IMPLEMENTATION="rmw_fastrtps_cpp", PYTHONUNBUFFERED="1",
                       ROS_LOG_DIR=str(tmp / "ros_log"))
            if key == "profile":
                prof = tmp / f"{key}_{h}.xml"
                prof.write_text(fastdds_profile(ADDRESS[h], peers))
                env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET", FASTRTPS_DEFAULT_PROFILES_FILE=str(prof))
            else:
                env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(ROOT / "config" / "fastdds_discovery.xml")
                env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = key.split("+")[0].upper()
                if "static_peers" in key:
                    env["ROS_STATIC_PEERS"] = ";".join(peers)
            envs[h] = env
        files = {h: tmp / f"{key}_{h}.json" for h in (CAMERA, MAIN)}
        before = net.link_stats()
        talk = procs.start(f"talk_{key}", net.wrap(CAMERA, [python(), str(Path(__file__).resolve()), "--chatter",
                                                            "talk", str(seconds), str(files[CAMERA])]),
                           envs[CAMERA], tmp / f"{key}_talk.log")
        listen = procs.start(f"listen_{key}", net.wrap(MAIN, [python(), str(Path(__file__).resolve()), "--chatter",
                                                              "listen", str(seconds), str(files[MAIN])]),
                             envs[MAIN], tmp / f"{key}_listen.log")
        for p in (talk, listen):
            try:
                p.wait(timeout=seconds + 30)
            except subprocess.TimeoutExpired:
                stop_process(p)
        after = net.link_stats()
        res = {h: json.loads(files[h].read_text()) if files[h].is_file() else {} for h in (CAMERA, MAIN)}
        sent, got = res[CAMERA].get("count", 0), res[MAIN].get("count", 0)
        out[key] = {"setting": label, "published": sent, "received": got,
                    "veth_bytes_camera_to_main": after[CAMERA]["tx_bytes"] - before[CAMERA]["tx_bytes"],
                    "multicast_sent": sum(res[h].get("mcast_out", 0) for h in (CAMERA, MAIN)),
                    "multicast_taken_in": sum(res[h].get("mcast_in", 0) for h in (CAMERA, MAIN)),
                    "multicast_groups": sorted(set(res[CAMERA].get("groups", [])) | set(res[MAIN].get("groups", []))),
                    "shm_segments_mapped": len(set(res[CAMERA].get("shm", [])) | set(res[MAIN].get("shm", []))),
                    "udp_socket_addresses": sorted(set(res[CAMERA].get("udp", [])) | set(res[MAIN].get("udp", [])))}
        problems = net.teardown()
        if problems:
            out[key]["teardown_problems"] = problems
        r = out[key]
        log(f"{label}: received {got} of {sent} 100 kB messages; {r['veth_bytes_camera_to_main'] / 1e6:.2f} MB "
            f"crossed the veth; multicast sent {r['multicast_sent']}, taken in {r['multicast_taken_in']}, groups "
            f"{r['multicast_groups']}; {r['shm_segments_mapped']} SHM segments mapped")
    return out


# -- main ---------------------------------------------------------------------------------------------------
def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bag", type=Path, default=None, help="input bag (default: the sample walk, out/sample_walk)")
    p.add_argument("--seconds", type=float, default=None, help="replay only the bag's first S seconds")
    p.add_argument("--contract", type=Path, default=None, help="replay contract (default config/replay.yaml)")
    p.add_argument("--out", type=Path, default=ROOT / "out" / "two_hosts", help="output folder (default out/two_hosts)")
    p.add_argument("--json", type=Path, default=None, help="write the summary as JSON here")
    p.add_argument("--timeout", type=float, default=240.0, help="end (and clean up) after this many seconds (240)")
    p.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID for the run (default: from the pid)")
    p.add_argument("--keep-tmp", action="store_true", help="keep the temporary folder")
    p.add_argument("--load", type=int, default=0, metavar="N",
                   help="N busy loops on this machine during the two-host replay (robustness check)")
    p.add_argument("--nice", type=int, default=0, metavar="N",
                   help="run the graphs, probes and replays at this niceness (e.g. -5: ahead of other jobs)")
    p.add_argument("--trace-com", action="store_true",
                   help="run the camera box's com_estimator through a wrapper that logs the order it serves its "
                        "inputs in (explains a difference from the one-host run)")
    p.add_argument("--pin", action="store_true",
                   help="give each host CPUs of its own, as two machines: the camera box the last CPU, the main PC "
                        "the others (default: both share every CPU)")
    p.add_argument("--no-rps", action="store_true",
                   help="leave the veth's receive steering alone (default: each end's packets are queued on one "
                        "CPU, which keeps their order: see docs/two_hosts.md)")
    p.add_argument("--reference", type=Path, default=None, metavar="BAG",
                   help="compare with this one-host output bag instead of running the one-host replay")
    p.add_argument("--compare-dds", action="store_true",
                   help="only compare the DDS discovery settings between the two namespaces (~50 s)")
    p.add_argument("--probe", choices=(CAMERA, MAIN), help=argparse.SUPPRESS)
    p.add_argument("--probe-out", type=Path, help=argparse.SUPPRESS)
    p.add_argument("--chatter", nargs=3, metavar=("ROLE", "SECONDS", "OUT"), help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.timeout <= 0:
        p.error("--timeout must be > 0")
    if args.seconds is not None and args.seconds <= 0:
        p.error("--seconds must be > 0")
    if args.load < 0:
        p.error("--load must be >= 0")
    if args.domain is not None and not 0 <= args.domain <= 232:
        p.error("--domain must be in 0..232")
    return args


def main(argv=None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    if args.probe:
        return run_probe(args.probe, args.probe_out, Path(f"{args.probe_out}.ready"))
    if args.chatter:
        return run_chatter(args.chatter[0], float(args.chatter[1]), Path(args.chatter[2]))

    why = netns_usable()
    if why is not None:
        print(f"two_hosts: skipped: {why}", flush=True)
        return EXIT_SKIPPED

    def on_signal(signum, _frame):
        raise Interrupted(signal.Signals(signum).name)

    def on_alarm(_signum, _frame):
        raise RunTimeout(f"--timeout {args.timeout:g} s reached")

    handlers = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, args.timeout)
    deadline = time.monotonic() + args.timeout - 5.0  # leave the last seconds to the clean-up
    t0 = time.monotonic()
    result: dict = {"status": "error"}
    procs = Procs()
    nets: list[NetPair] = []
    tmp = Path(tempfile.mkdtemp(prefix=f"gaitstab-two-hosts-{os.getpid()}-"))
    result["tmp"] = str(tmp)
    code = 1
    try:
        if args.compare_dds:
            result["compare_dds"] = compare_dds(tmp, procs, nets)
            result["status"] = "done"
            code = 0
        else:
            out = args.out.resolve()
            out.mkdir(parents=True, exist_ok=True)
            net = NetPair(str(os.getpid()), rps=not args.no_rps)
            nets.append(net)
            run_two_hosts(args, tmp, out, procs, net, result, deadline)
            lat = result.get("latency", {})
            ok = (result["replay_two_hosts"]["exit"] == 0 and result["replay_one_host"]["exit"] == 0
                  and result["compare"]["equal"] and lat.get("com_state") and lat.get("fall_risk")
                  and result["traffic"]["kept_on_veth"] and result["nodes_seen_ok"])
            code = 0 if ok else 1
            result["status"] = "ok" if ok else "failed"
    except RunTimeout as exc:
        result.update(status="timeout", error=str(exc))
        code = EXIT_TIMEOUT
    except (Interrupted, KeyboardInterrupt) as exc:
        result.update(status="interrupted", error=f"interrupted ({exc or 'SIGINT'})")
        code = EXIT_INTERRUPTED
    except SetupError as exc:
        result.update(status="error", error=str(exc))
        code = 2
    except Exception as exc:  # noqa: BLE001 - reported, then cleaned up like any failure
        import traceback

        traceback.print_exc()
        result.update(status="error", error=f"{type(exc).__name__}: {exc}")
        code = 1
    finally:
        # the clean-up is not interruptible: a second Ctrl-C must not leave namespaces behind
        signal.setitimer(signal.ITIMER_REAL, 0)
        for s in handlers:
            signal.signal(s, signal.SIG_IGN)
        procs.stop_all()
        problems = []
        for net in nets:
            problems += net.teardown()
        for net in nets:
            left = [ns for ns in net.ns.values() if ns in netns_list()]
            left += [d for d in net.veth.values() if d in root_links()]
            if left:
                problems.append(f"still present: {', '.join(left)}")
        stray = [pid for pid, cmd in cmdlines([int(p.name) for p in Path("/proc").glob("[0-9]*")]).items()
                 if str(tmp) in cmd and pid != os.getpid()]
        for pid in stray:
            kill_quietly(pid, signal.SIGKILL)
        if stray:
            problems.append(f"killed {len(stray)} stray processes")
        result["cleanup"] = {"ok": not problems, "problems": problems,
                             "namespaces": [ns for n in nets for ns in n.ns.values()],
                             "veth": [d for n in nets for d in n.veth.values()]}
        if problems and code == 0:
            code = 1
            result["status"] = "failed"
        if not args.compare_dds and (tmp / "setup").is_dir():
            out = args.out.resolve()
            for sub in ("setup", "logs"):
                if (tmp / sub).is_dir():
                    shutil.rmtree(out / sub, ignore_errors=True)
                    shutil.copytree(tmp / sub, out / sub)
        if not args.keep_tmp:
            shutil.rmtree(tmp, ignore_errors=True)
        result["wall_s"] = round(time.monotonic() - t0, 1)
        print_summary(result)
        if args.compare_dds and "compare_dds" in result:
            print("  DDS settings between the namespaces (100 kB messages at 10 Hz, camera box -> main PC):")
            for r in result["compare_dds"].values():
                print(f"    {r['setting']}:\n      received {r['received']}/{r['published']}, veth "
                      f"{r['veth_bytes_camera_to_main'] / 1e6:.2f} MB, multicast sent {r['multicast_sent']} / taken in "
                      f"{r['multicast_taken_in']}, groups {', '.join(r['multicast_groups'])}, SHM segments "
                      f"{r['shm_segments_mapped']}, UDP sockets on {', '.join(r['udp_socket_addresses'])}")
        if args.json is not None:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(result, indent=2, default=str) + "\n")
        for s, h in handlers.items():
            signal.signal(s, h)
    return code


if __name__ == "__main__":
    sys.exit(main())
