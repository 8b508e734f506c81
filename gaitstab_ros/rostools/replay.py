"""Replay a bag's input topics into a live graph, publish ``/clock``, record the graph's outputs.

Modes:
- ``lockstep``: publish one input message, then wait until every output it must cause (per the replay
  contract, matched by ``header.stamp``) has arrived before publishing the next. Results do not depend on
  machine speed.
- ``realtime``: publish at the bag's pace scaled by ``rate``; no waiting on outputs.

Matching (both modes): every input that drives outputs adds what it expects to a per-``(output, stamp)``
count, so an input whose stamp repeats an earlier one (or is 0) waits for outputs of its own, not for those
its twin already had. What is still missing when the replay ends is reported per input message
(``ReplayStats.unanswered``); outputs beyond what the inputs expect are counted (``unexpected_out``, e.g. the
predictor's heartbeats in a bag gap), not matched.

Timeouts count the graph's silence, not wall time: a lockstep wait ends only when no output owed to any
input has come for the contract's ``timeout`` (checked again after this process has taken every message that
had arrived, in case it was the one starved), so a busy machine slows a replay but does not fail it. In
attach mode, five timeouts in a row without any owed output end the replay (the graph has stopped answering);
with a graph of its own the launcher says so (``graph_failed``) and the replay ends at once.

Camera messages (inputs that drive no outputs: depth, camera_info, keypoints) change the outputs of later
scans. No input is published before its publisher is matched with every subscriber the graph has on its topic
(at the start, and - with a graph of its own - again after the launcher restarted a subscribing node: the new
instance's subscription, not the dead one's that stays announced until its DDS lease ends; ``undelivered``
counts what had to go without). Reaching the com_estimator first is not enough: its executor may serve a
gait_state before camera messages that arrived microseconds earlier (docs/two_hosts.md, "Lockstep across
hosts"). So an input with an ``ack`` topic in the contract is owed an acknowledgement (its topic and stamp,
counted like outputs; the com_estimator publishes one on ``~/consumed`` for each camera message it has fed to
its pipeline), and lockstep publishes the next input that drives outputs only once every acknowledged input
before it has been acknowledged: every camera message that precedes a scan in the bag is consumed before that
scan's gait_state exists. At most ``_ACK_WINDOW`` messages of one topic are left unacknowledged (a camera burst
without scans waits too: the node's sensor-data queue keeps 5). An acknowledgement that does not come within
the contract's ``timeout`` of silence is a timeout and, if it never comes, an input not acknowledged
(``ReplayStats.unacknowledged``): the run fails as for a missing output. A message not acknowledged while its
topic has had no acknowledgement yet (the start, or after a restart) is re-sent first, up to 3 times: the
node's reader may not have matched the replay yet. Acknowledgements arrive transient local (a reader matched a
moment late still gets them); those that come before the first acknowledged input is published are an earlier
run's (attach mode) and ignored, later ones no input is owed are counted (``unexpected_acks``). Realtime mode
neither waits for nor counts them.

Whose outputs count (:class:`PublisherGuard`): when the replay started the graph itself (``graph_nodes``),
every publisher of a recorded topic must be a node of that graph, one per node name, checked with rclpy's
graph API (node name and endpoint GID) at the start and on every received message, before it is counted; a
foreign one (another node, or a second publisher with a graph node's name) stops the replay with a one-line
error naming the topic, the node and the GID, and nothing is written. Publishers of the input topics other
than the replay and the graph are errors too. A node of the graph that the launcher respawned is accepted
(``graph_restarts``). ``graph_failed`` is asked all along: a graph that stopped ends the replay at once.
Without ``graph_nodes`` (attach mode) the publishers a recorded topic has at the start are the expected ones,
and a topic with publishers of more than one node, or that gains one from another node, is warned about once.

Outputs are recorded into an mcap bag with the message's own ``header.stamp`` as bag time (the clock
time for messages without a header), so two lockstep replays give identical output bags.

Before the first message the bag is checked against the contract (``check_bag``: readable, not truncated,
the contract's inputs with their types), and while the graph is discovered every subscriber of an input
topic and every publisher of a recorded topic is compared with the types the replay uses: a graph that
subscribes ``/scan`` as another type than the bag's is an error as soon as its subscription is seen (DDS
would never match the two, and the wait would end in "no subscriber" only after the discovery timeout).
"""

from __future__ import annotations

import os
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock

from gaitstab_ros.rostools.cdr import from_cdr, message_class, stamp_ns
from gaitstab_ros.bag import BagError, BagReader, BagWriter
from gaitstab_ros.replay.contract import ACK_TYPE, BagCheck, ReplayContract, check_bag
from gaitstab_ros.replay.stats import ReplayStats, Timeout
from gaitstab_ros.stamps import stamp_ns as stamp_of

# Deep queues: lockstep never has more than a handful in flight, realtime at high rate may. Reliable and
# transient local: compatible with every subscriber, including the graph's transient-local state readers
# (a bag's gait_state may be replayed into the com_estimator).
_PUB_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
_CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
# acknowledgements: the same deep, reliable, transient-local profile, so those sent before the node's writer
# matched us are not lost
_ACK_QOS = _PUB_QOS
# unacknowledged messages of one topic at most: the keep-last depth of the sensor-data QoS that the graph's
# camera subscriptions use (one more and a slow node's reader would overwrite the oldest before taking it)
_ACK_WINDOW = qos_profile_sensor_data.depth
_RESENDS = 3  # re-sends of an input the graph has not answered while it (or a restarted node) is new
_POLL_S = 0.1  # how often the graph's publishers are checked while waiting
_UNNAMED_GRACE_S = 30.0  # a publisher whose node has not announced its name by then is foreign (default)
_SILENT_INPUTS_ABORT = 5  # lockstep timeouts in a row with no output at all: the graph has stopped answering
# Synchronous publication (Fast DDS's default, made sure of for the replay's own participant): ``publish``
# returns once the sample is with the transport of every matched reader, so inputs reach a node in bag order
# (inputs without an ``ack`` rely on that alone). Set while the replay's participant is created, then restored
# (the graph's nodes are not affected).
_PUBLICATION_MODE = ("RMW_FASTRTPS_PUBLICATION_MODE", "SYNCHRONOUS")


class ReplayError(RuntimeError):
    """The replay could not run (graph not found, bad bag, a foreign publisher, the graph died, ...); the
    message is one line for the user."""


def _sub_qos(name: str) -> QoSProfile:
    if name == "sensor_data":
        return qos_profile_sensor_data
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)


# -- whose publishers count -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Endpoint:
    """A publisher as the ROS graph shows it: its node's fully qualified name ("" while unknown) and GID."""

    node: str
    gid: str


def endpoint_of(info) -> Endpoint:
    """rclpy's ``TopicEndpointInfo`` -> :class:`Endpoint` (GID as dotted hex, like Fast DDS prints GUIDs)."""
    gid = bytes(info.endpoint_gid)
    gid = gid[:16] if len(gid) > 16 and not any(gid[16:]) else gid
    if "_NODE_NAME_UNKNOWN_" in info.node_name:  # the endpoint is known before its node's name is
        node = ""
    else:
        node = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
    return Endpoint(node, ".".join(f"{b:02x}" for b in gid))


@dataclass(frozen=True)
class Verdict:
    hold: bool = False  # an endpoint is not identified yet: keep its topic's messages until it is
    error: str | None = None  # a foreign publisher: the replay must stop (one line)
    warning: str | None = None  # attach mode: say once


class PublisherGuard:
    """Which publishers of a topic belong to the graph (pure logic over :class:`Endpoint` lists).

    ``graph_nodes``: the fully qualified node names of the graph the replay started (owned mode), or None
    (attach mode: the publishers a topic has when first checked are the expected ones, others are warned
    about). ``me``: the replay's own node name (its publishers of the input topics are not foreign).

    Owned mode: the graph's publishers seen first are accepted; one that appears later is accepted only as a
    respawned node of the graph: its node's old publisher is gone, or the launcher has restarted that node
    since the old one was accepted (``restarts``: node -> restarts so far; a killed process's publisher stays
    announced until its DDS lease runs out) - the old one is then ignored."""

    def __init__(self, graph_nodes: Iterable[str] | None, me: str, domain: str = "",
                 unnamed_grace: float = _UNNAMED_GRACE_S):
        self.graph = None if graph_nodes is None else frozenset(graph_nodes)
        self.me = me
        self.domain = domain
        self.unnamed_grace = unnamed_grace  # [s] a publisher's node must have said its name by then
        self._own: dict[str, dict[str, str]] = {}  # topic -> gid -> node (owned mode)
        self._accepted_at: dict[tuple[str, str], int] = {}  # (topic, gid) -> its node's restarts then
        self._stale: set[tuple[str, str]] = set()  # (topic, gid) of the graph's that went away or was replaced
        self._expected: dict[str, set[str]] = {}  # attach: topic -> node names publishing it at the start
        self._unnamed_since: dict[tuple[str, str], float] = {}
        self._warned: set[str] = set()

    @property
    def owned(self) -> bool:
        return self.graph is not None

    def _where(self) -> str:
        return f"DDS domain {self.domain}" if self.domain else "this DDS domain"

    def _foreign(self, topic: str, ep: Endpoint) -> str:
        graph = ", ".join(sorted(n.lstrip("/") for n in self.graph or ()))
        return (f"topic {topic}: a publisher outside the replay's graph: node {ep.node} (GID {ep.gid}); the graph "
                f"is {graph}: another graph or tool publishes into {self._where()}")

    def _twin(self, topic: str, ep: Endpoint, other: str, other_is_ours: bool) -> str:
        which = f"the graph's is GID {other}" if other_is_ours else f"and GID {other}"
        return (f"topic {topic}: a second publisher of node {ep.node} (GID {ep.gid}; {which}): another graph "
                f"with the same node names publishes into {self._where()}")

    def check(self, topic: str, endpoints: Iterable[Endpoint], now: float, *, recorded: bool = True,
              restarts: dict[str, int] | None = None) -> Verdict:
        """The topic's publishers now. ``recorded``: an output topic (else an input topic, on which the
        replay itself and the graph's nodes may publish)."""
        restarts = restarts or {}
        present: dict[str, str] = {}
        mine = 0
        for ep in endpoints:
            if ep.node == self.me and mine == 0 and not recorded:
                mine += 1  # the replay's own publisher of this input topic (it has one per topic)
                continue
            if (topic, ep.gid) not in self._stale:
                present[ep.gid] = ep.node
        if not self.owned:
            return self._check_attached(topic, present, now) if recorded else Verdict()
        own = self._own.setdefault(topic, {})
        for gid in [g for g in own if g not in present]:  # gone (a node that stopped): if the graph shows it
            del own[gid]  # again (a dead participant's late announcement), it is still no one else's
            self._stale.add((topic, gid))
        hold = False
        for gid, node in present.items():
            if gid in own or (topic, gid) in self._stale:  # stale: replaced by a respawn in this loop
                continue
            if not node:
                first = self._unnamed_since.setdefault((topic, gid), now)
                if now - first > self.unnamed_grace:
                    return Verdict(error=f"topic {topic}: a publisher whose node never announced its name (GID "
                                         f"{gid}), not one of the replay's graph: something else publishes "
                                         f"into {self._where()}")
                hold = True
                continue
            ep = Endpoint(node, gid)
            if node not in self.graph:
                return Verdict(error=self._foreign(topic, ep))
            twin = next((g for g, n in present.items() if n == node and g != gid), None)
            if twin is not None and twin in own and restarts.get(node, 0) > self._accepted_at.get((topic, twin), 0):
                del own[twin]  # the node was restarted since: the twin is its dead instance's, still announced
                self._stale.add((topic, twin))
            elif twin is not None:
                return Verdict(error=self._twin(topic, ep, twin, twin in own))
            own[gid] = node  # the graph's node (at the start, or respawned)
            self._accepted_at[(topic, gid)] = restarts.get(node, 0)
        return Verdict(hold=hold)

    def _check_attached(self, topic: str, present: dict[str, str], now: float) -> Verdict:
        if any(not n for n in present.values()):
            return Verdict()  # look again once the names are known
        names = list(present.values())
        if topic not in self._expected:
            self._expected[topic] = set(names)
        expected = self._expected[topic]
        outside = [f"node {n} (GID {g})" for g, n in present.items() if n not in expected]
        if len(set(names)) > 1 or len(names) > len(set(names)) or outside:
            if topic not in self._warned:
                self._warned.add(topic)
                who = ", ".join(f"node {n} (GID {g})" for g, n in present.items())
                new = f"; new since the start: {', '.join(outside)}" if outside else ""
                return Verdict(warning=f"warning: recorded topic {topic} has publishers outside one graph ({who}{new}; "
                                       "another graph in this DDS domain, or a node restarted while its old instance "
                                       "is still announced): their messages are recorded and matched too")
        return Verdict()


class Replayer:
    """Owns its own rclpy context, a node with the input publishers and output subscriptions.

    ``graph_nodes``: the fully qualified names of the nodes of the graph the caller started for this replay
    (only their outputs are accepted); None to attach to a graph that runs already. ``graph_failed``: called
    while replaying, returns why the graph has stopped (or None while it runs). ``graph_restarts``: node (fully
    qualified name) -> how often the launcher has restarted it (a respawned node's new publishers are the
    graph's). ``warn``: where attach-mode warnings go (default ``log``). ``progress_every``: seconds between
    progress lines (0: none)."""

    def __init__(self, contract: ReplayContract, *, node_name: str = "gaitstab_replay",
                 log: Callable[[str], None] = print, warn: Callable[[str], None] | None = None,
                 graph_nodes: Iterable[str] | None = None, graph_failed: Callable[[], str | None] | None = None,
                 graph_restarts: Callable[[], dict[str, int]] | None = None, progress_every: float = 5.0):
        self.contract = contract
        self.log = log
        self.warn = warn or log
        self.graph_failed = graph_failed
        self.graph_restarts = graph_restarts
        self.progress_every = progress_every
        self.context = Context()
        var, value = _PUBLICATION_MODE
        before = os.environ.get(var)
        os.environ[var] = value
        try:
            rclpy.init(args=[], context=self.context)
            self.node = Node(node_name, context=self.context, start_parameter_services=False,
                             enable_rosout=False)
        finally:
            if before is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = before
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.clock_pub = self.node.create_publisher(Clock, "/clock", _CLOCK_QOS)
        self.stats = ReplayStats()
        # a node's name comes with its participant's ros_discovery_info, seconds after its endpoints at times
        self.guard = PublisherGuard(graph_nodes, self.node.get_fully_qualified_name(),
                                    os.environ.get("ROS_DOMAIN_ID", "0"), unnamed_grace=contract.discovery_timeout)
        self._pubs: dict[str, object] = {}
        self._types: dict[str, str] = {}  # input topic -> type
        self._sub_nodes: dict[str, set[str]] = {}  # input topic -> the graph's nodes subscribing it at the start
        self._sub_seen: dict[tuple[str, str], int] = {}  # (topic, subscriber gid) -> its node's restarts then
        self._delivery_ok: dict[str, tuple] = {}  # input topic -> (key, subscriptions) when last fine
        self._gave_up: set[str] = set()  # input topics whose lost subscriber was waited for in vain
        self._expected: dict[tuple[str, int], int] = defaultdict(int)  # (output, stamp) -> messages owed
        self._asked_by: dict[int, list[str]] = defaultdict(list)  # stamp -> input topic of each driving input
        self._received: dict[tuple[str, int], int] = defaultdict(int)
        self._published_at: dict[int, float] = {}  # stamp -> wall time of the first input with that stamp
        self._records: list[tuple[str, str, int, bytes]] = []
        self._held: dict[str, list[tuple[str, str, bytes, float]]] = defaultdict(list)
        self._fatal: str | None = None
        self._started = False  # discovery done: publishers are checked on every message from now on
        # acknowledgements (lockstep only): (input topic, stamp) -> owed / matched; the acknowledged inputs
        # published since the last wait for them (topic, stamp, data: re-sent while their topic is new)
        self._acking = False
        self._ack_owed: dict[tuple[str, int], int] = defaultdict(int)
        self._ack_got: dict[tuple[str, int], int] = defaultdict(int)
        self._unacked: list[tuple[str, int, bytes]] = []
        # inputs not re-sent any more: one was acknowledged, or re-sending was tried (since the start or a restart)
        self._no_resend: set[str] = set()
        self._ack_wanted = False  # an acknowledged input has been published (acks before it: an earlier run's)
        self._clock_ns = 0
        # when the graph last produced an output that some input was owed (not heartbeats, nor a chatty
        # publisher in attach mode: those must not keep a wait for a missing output alive)
        self._last_progress = time.monotonic()
        self._progress = 0  # outputs so far that were owed
        self._fresh = True  # no owed output yet since the start, or since a node of the graph was restarted
        self._callbacks = 0
        self._last_poll = 0.0
        self._subs = {}
        for out in contract.outputs:
            cls = message_class(out.msgtype)
            self._subs[out.topic] = self.node.create_subscription(
                cls, out.topic, self._make_cb(out.topic, out.msgtype), _sub_qos(out.qos), raw=True)
        self._ack_subs = {a: self.node.create_subscription(message_class(ACK_TYPE), a, self._make_cb(a, ACK_TYPE),
                                                           _ACK_QOS, raw=True) for a in contract.ack_topics}
        self._guarded = [*contract.output_topics, *self._ack_subs]  # topics only the graph may publish

    # -- receiving ---------------------------------------------------------------------------------------
    def _make_cb(self, topic: str, msgtype: str):
        def cb(data: bytes) -> None:
            now = time.monotonic()
            self._callbacks += 1
            if self._fatal is not None:
                return
            if self._started and self.guard.owned:  # who may have sent it: checked before it counts
                verdict = self._check_publishers(topic, now)
                if self._fatal is not None:
                    return
                if verdict.hold or self._held[topic]:
                    self._held[topic].append((topic, msgtype, bytes(data), now))
                    self._last_progress = now  # it may be owed: the graph is not silent
                    return
            self._accept(topic, msgtype, bytes(data), now)
        return cb

    def _accept(self, topic: str, msgtype: str, data: bytes, now: float) -> None:
        if topic in self._ack_subs:
            self._accept_ack(data, now)
            return
        try:
            stamp = stamp_ns(from_cdr(data, msgtype))
        except Exception:  # a message we cannot decode is still recorded, just not matched
            stamp = None
        key_stamp = self._clock_ns if stamp is None else stamp
        key = (topic, key_stamp)
        self._received[key] += 1
        if self._received[key] <= self._expected.get(key, 0):
            self._progress += 1
            self._last_progress = now
            self._fresh = False
        self.stats.messages_out[topic] += 1
        sent = self._published_at.get(key_stamp)
        if sent is not None and stamp is not None:
            self.stats.latencies_s[topic].append(now - sent)
        self._records.append((topic, msgtype, key_stamp, data))

    def _accept_ack(self, data: bytes, now: float) -> None:
        """An acknowledgement: matched to an owed (input topic, stamp), counted; or no input was owed it."""
        if not self._acking or not self._ack_wanted:  # realtime, or an earlier run's (transient local history)
            return
        try:
            header = from_cdr(data, ACK_TYPE)
            key = (str(header.frame_id), stamp_of(header.stamp))
        except Exception:  # noqa: BLE001 - not an acknowledgement we can read: owed to nobody
            key = ("(undecodable)", 0)
        if self._ack_got.get(key, 0) < self._ack_owed.get(key, 0):
            self._ack_got[key] += 1
            self._no_resend.add(key[0])
            self._last_progress = now  # the graph is not silent (not _fresh: the scans' outputs say that)
        else:
            self.stats.unexpected_acks[key[0]] += 1

    # -- the graph's publishers ----------------------------------------------------------------------------
    def _endpoints(self, topic: str) -> list[Endpoint]:
        return [endpoint_of(i) for i in self.node.get_publishers_info_by_topic(topic)]

    def _check_publishers(self, topic: str, now: float, recorded: bool = True) -> Verdict:
        restarts = self.graph_restarts() if self.graph_restarts is not None else None
        verdict = self.guard.check(topic, self._endpoints(topic), now, recorded=recorded, restarts=restarts)
        if verdict.error is not None and self._fatal is None:
            self._fatal = verdict.error
        if verdict.warning is not None:
            self.warn(verdict.warning)
        return verdict

    def _poll(self, force: bool = False) -> None:
        """Stop on a foreign publisher or a stopped graph; release held messages once their publishers are
        identified. Checks the publishers every ``_POLL_S`` (``force``: now)."""
        now = time.monotonic()
        if self._fatal is None and (force or now - self._last_poll >= _POLL_S):
            self._last_poll = now
            self._check_all_publishers(now)
        if self._fatal is not None:
            raise ReplayError(self._fatal)
        if self.graph_failed is not None:
            reason = self.graph_failed()
            if reason:
                raise ReplayError(reason)

    # -- discovery -----------------------------------------------------------------------------------------
    def wait_for_graph(self, input_types: dict[str, str], timeout: float | None = None) -> None:
        """Create publishers and wait until the graph has subscribed/published everything we need, every
        graph subscriber of an input is matched with our publisher, and every publisher of a recorded topic
        is known by its node (the graph's, when the replay started it)."""
        for topic, msgtype in input_types.items():
            self._pubs[topic] = self.node.create_publisher(message_class(msgtype), topic, _PUB_QOS)
        timeout = self.contract.discovery_timeout if timeout is None else timeout
        deadline = time.monotonic() + timeout
        needed_in = [t for t in input_types if self.contract.input(t) and self.contract.input(t).expect]
        needed_out = sorted({o for t in needed_in for o in self.contract.input(t).expect})
        acks = {}  # ack topic -> the inputs of the bag it acknowledges (lockstep waits for them)
        for t in input_types:
            if self._acking and (ack := self.contract.input(t).ack):
                acks.setdefault(ack, []).append(t)
        settled = False
        while True:
            self._check_graph_types(input_types)
            missing = [f"subscriber of {t}" for t in needed_in if self._pubs[t].get_subscription_count() < 1]
            # matched endpoints, not just discovered ones: a message sent before the match would be lost
            missing += [f"publisher of {t}" for t in needed_out if self._subs[t].get_publisher_count() < 1]
            missing += [f"publisher of {a} (acknowledges {', '.join(ins)})" for a, ins in acks.items()
                        if self._ack_subs[a].get_publisher_count() < 1]
            if not missing and not settled:
                self._wait_graph_settled(deadline, input_types)
                settled = True
            if not missing:
                missing = self._unmatched_inputs(input_types) + self._unidentified_publishers()
                if self._fatal is not None:
                    raise ReplayError(self._fatal)
            if not missing:
                self._types = dict(input_types)
                self._sub_nodes = {t: self._subscriber_nodes(t) for t in input_types}
                self._start_guard()
                return
            if self._fatal is not None:
                raise ReplayError(self._fatal)
            if self.graph_failed is not None and (reason := self.graph_failed()):
                raise ReplayError(reason)
            if time.monotonic() > deadline:
                raise ReplayError(f"graph not ready after {timeout:.0f} s: no {', no '.join(missing)}")
            self.executor.spin_once(timeout_sec=0.05)

    def _graph_subscribers(self, topic: str) -> int:
        me = self.node.get_fully_qualified_name()
        return sum(1 for i in self.node.get_subscriptions_info_by_topic(topic) if endpoint_of(i).node != me)

    def _subscriber_nodes(self, topic: str) -> set[str]:
        """The graph's nodes that subscribe ``topic`` (owned graph only: in attach mode the replay cannot tell
        a node of the graph from a tool that comes and goes, e.g. ``ros2 topic echo``)."""
        if not self.guard.owned:
            return set()
        nodes = {endpoint_of(i).node for i in self.node.get_subscriptions_info_by_topic(topic)}
        return {n for n in nodes if n in self.guard.graph}

    def _unmatched_inputs(self, input_types: dict[str, str]) -> list[str]:
        """Input topics whose publisher is not yet matched with every subscriber the graph has on them."""
        return [f"match with all {n} subscriber(s) of {t}" for t in input_types
                if self._pubs[t].get_subscription_count() < (n := self._graph_subscribers(t))]

    def _unidentified_publishers(self) -> list[str]:
        """Owned graph: recorded topics with a publisher whose node is not known yet (a foreign one is fatal:
        ``_fatal``); the graph's publishers seen here are the ones accepted from the start."""
        if not self.guard.owned:
            return []
        now = time.monotonic()
        return [f"node name of every publisher of {t}" for t in self._guarded if self._check_publishers(t, now).hold]

    def _check_all_publishers(self, now: float) -> None:
        """Every recorded (and acknowledgement) topic's publishers, releasing held messages of those now
        identified as the graph's, and, with a graph of its own, every input topic's."""
        for topic in self._guarded:
            verdict = self._check_publishers(topic, now)
            if not verdict.hold and self._held[topic] and self._fatal is None:
                held, self._held[topic] = self._held[topic], []
                for rec in held:
                    self._accept(*rec)
        if self.guard.owned:
            for topic in self._pubs:
                if topic not in self._subs:
                    self._check_publishers(topic, now, recorded=False)

    def _start_guard(self) -> None:
        self._check_all_publishers(time.monotonic())
        if self._fatal is not None:
            raise ReplayError(self._fatal)
        self._started = True

    def _check_graph_types(self, input_types: dict[str, str]) -> None:
        """A subscriber of an input topic (a publisher of a recorded topic) with another type than ours: DDS
        never matches the two, so say so now rather than time out waiting for the match."""
        def who(info) -> str:  # the endpoint may be known before its node's name is
            if "_NODE_NAME_UNKNOWN_" in info.node_name:
                return ""
            return f" (node {info.node_namespace.rstrip('/')}/{info.node_name})"

        for topic, msgtype in input_types.items():
            for info in self.node.get_subscriptions_info_by_topic(topic):
                if info.topic_type != msgtype:
                    raise ReplayError(f"topic {topic}: the bag has {msgtype}, the graph subscribes "
                                      f"{info.topic_type}{who(info)}")
        for out in self.contract.outputs:
            for info in self.node.get_publishers_info_by_topic(out.topic):
                if info.topic_type != out.msgtype:
                    raise ReplayError(f"topic {out.topic}: the replay contract records {out.msgtype}, the graph "
                                      f"publishes {info.topic_type}{who(info)}")
        for topic in self._ack_subs:
            for info in self.node.get_publishers_info_by_topic(topic):
                if info.topic_type != ACK_TYPE:
                    raise ReplayError(f"topic {topic}: the replay contract takes acknowledgements ({ACK_TYPE}) "
                                      f"from it, the graph publishes {info.topic_type}{who(info)}")

    def _endpoint_counts(self) -> tuple:
        topics = sorted({i.topic for i in self.contract.inputs} | set(self._guarded))
        return tuple((self.node.count_publishers(t), self.node.count_subscribers(t)) for t in topics)

    def _wait_graph_settled(self, deadline: float, input_types: dict[str, str], quiet: float = 1.0) -> None:
        """Edges inside the graph (e.g. com_estimator -> stability_predictor) match on their own, out of our
        sight: wait until no endpoint on the contract's topics has appeared for ``quiet`` seconds."""
        last, since = self._endpoint_counts(), time.monotonic()
        while time.monotonic() - since < quiet and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
            now = self._endpoint_counts()
            if now != last:
                self._check_graph_types(input_types)
                last, since = now, time.monotonic()

    # -- publishing ------------------------------------------------------------------------------------------
    def _publish_clock(self, t_ns: int) -> None:
        if t_ns > self._clock_ns or self._clock_ns == 0:
            self._clock_ns = t_ns
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(int(t_ns), 1_000_000_000)
            self.clock_pub.publish(msg)

    def _missing(self, stamp: int, outputs: Iterable[str]) -> dict[str, int]:
        missing = {}
        for o in outputs:
            owed = self._expected[(o, stamp)] - self._received[(o, stamp)]
            if owed > 0:
                missing[o] = owed
        return missing

    def _drain(self) -> None:
        """Take every message that has arrived (this process may have been starved while the graph
        answered): spin without waiting until no callback runs any more."""
        for _ in range(10_000):
            before = self._callbacks
            self.executor.spin_once(timeout_sec=0)
            if self._callbacks == before:
                self.executor.spin_once(timeout_sec=0)  # a timer or guard condition may have taken the turn
                if self._callbacks == before:
                    return

    def _silent_for(self, since: float) -> float:
        """Seconds the graph has been silent (no owed output), counted from ``since`` at the earliest."""
        return time.monotonic() - max(self._last_progress, since)

    def _wait_for(self, missing: Callable[[], dict]) -> dict:
        """Spin until ``missing()`` is empty or the graph has been silent for the contract's timeout; what is
        still missing then ({} when everything came)."""
        t0 = time.monotonic()
        while True:
            self._poll()
            left = missing()
            if not left:
                return left
            if self._silent_for(t0) >= self.contract.timeout:
                self._drain()
                left = missing()
                if not left:
                    return left
                if self._silent_for(t0) >= self.contract.timeout:
                    self._poll(force=True)  # a stopped graph or a foreign publisher is the reason, not a timeout
                    return left
            self.executor.spin_once(timeout_sec=0.05)

    def _wait_outputs(self, topic: str, stamp: int, expect: dict[str, int]) -> bool:
        """Wait until the outputs owed for ``stamp`` have come, or the graph has been silent for the contract's
        timeout (recorded); True when they came."""
        missing = self._wait_for(lambda: self._missing(stamp, expect))
        if missing:
            self.stats.timeouts.append(Timeout(topic, stamp, missing))
        return not missing

    def _unacknowledged(self, topic: str | None = None) -> dict[tuple[str, int], int]:
        """Of the acknowledged inputs published since the last wait for them (on ``topic`` only, if given):
        (topic, stamp) -> acknowledgements still owed."""
        short = {}
        for t, stamp, _ in self._unacked:
            n = self._ack_owed[(t, stamp)] - self._ack_got[(t, stamp)]
            if n > 0 and topic in (None, t):
                short[(t, stamp)] = n
        return short

    def _wait_acks(self) -> None:
        """Lockstep: wait until every acknowledged input published since the last wait has been acknowledged, or
        the graph has been silent for the contract's timeout: each one still owed is then a timeout and is not
        waited for again. One whose topic has had no acknowledgement yet (since the start, or a node's restart)
        is re-sent first, up to ``_RESENDS`` times (once per topic): the node's reader may not have matched the
        replay yet."""
        if not self._unacked:
            return
        missing = self._wait_for(self._unacknowledged)
        for _ in range(_RESENDS):
            resend = [(t, data) for t, stamp, data in self._unacked
                      if (t, stamp) in missing and t not in self._no_resend]
            if not resend:
                break
            self.stats.first_message_retries += 1
            for t, data in resend:
                self._pubs[t].publish(data)
            missing = self._wait_for(self._unacknowledged)
        self._no_resend.update(t for t, _ in missing)  # in vain: the next wait for them is one timeout
        for (t, stamp), n in missing.items():
            self.stats.timeouts.append(Timeout(t, stamp, {self.contract.input(t).ack: n}))
        self._unacked.clear()

    def _delivery_state(self, topic: str) -> tuple[bool, tuple, frozenset]:
        """Whether an input published on ``topic`` now reaches every node of the graph that subscribed it at
        the start: each has a subscription from its current instance (one seen first after the launcher's last
        restart of that node: a crashed instance's subscription stays announced, and matched, until its DDS
        lease runs out), and our publisher is matched with all of their subscriptions. Also a key that stays
        the same while nothing changes (no need to look again), and the current instances' subscriptions."""
        restarts = self.graph_restarts() if self.graph_restarts is not None else {}
        key = (self._pubs[topic].get_subscription_count(), tuple(sorted(restarts.items())))
        if self._delivery_ok.get(topic, (None,))[0] == key:
            return True, key, self._delivery_ok[topic][1]
        wanted = self._sub_nodes.get(topic, set())
        if not wanted:
            return True, key, frozenset()
        live, current, n = set(), set(), 0
        for info in self.node.get_subscriptions_info_by_topic(topic):
            ep = endpoint_of(info)
            if ep.node not in wanted:  # not yet named (looked at again), or not a subscriber we wait for
                continue
            n += 1
            first_seen = self._sub_seen.setdefault((topic, ep.gid), restarts.get(ep.node, 0))
            if restarts.get(ep.node, 0) <= first_seen:
                live.add(ep.node)
                current.add(ep.gid)
        # matched with at least as many as those nodes show (a dead instance's subscription stays matched too)
        return wanted <= live and key[0] >= n, key, frozenset(current)

    def _wait_delivery(self, topic: str) -> None:
        """Lockstep: publish an input only once it reaches every node that subscribed its topic at the start
        (:meth:`_delivery_state`): a node being respawned loses what is published before its new subscription
        is matched. Waits up to the contract's ``discovery_timeout`` (a node's start), once per loss: an input
        published without reaching them is ``undelivered``. When a subscribing node has a new instance, waits
        1 s more for its side of the match, and the next driving input is re-sent if lost all the same."""
        t0 = time.monotonic()
        while True:
            ok, key, current = self._delivery_state(topic)
            if ok:
                before = self._delivery_ok.get(topic)
                if before is not None and before[1] != current:  # a respawned node: its reader is new
                    self._wait_graph_settled(time.monotonic() + self.contract.discovery_timeout, dict(self._types))
                    self._fresh = True
                    self._no_resend.clear()
                self._delivery_ok[topic] = (key, current)
                self._gave_up.discard(topic)
                return
            if topic in self._gave_up:  # waited in vain once: count, do not wait again until it is back
                self.stats.undelivered[topic] += 1
                return
            self._poll()
            if self._silent_for(t0) >= self.contract.discovery_timeout:
                self._poll(force=True)
                self.stats.undelivered[topic] += 1
                self._gave_up.add(topic)
                return
            self.executor.spin_once(timeout_sec=0.05)

    def run(self, bag_path: Path, out_path: Path | None, *, mode: str = "lockstep", rate: float = 1.0,
            settle: float = 1.0, on_ready: Callable[[], None] | None = None,
            checked: BagCheck | None = None) -> ReplayStats:
        """Replay ``bag_path``; record outputs into ``out_path`` (mcap) if given.

        ``on_ready`` is called once the graph is discovered, just before the first message (benchmarks
        start their clocks there). ``checked``: the bag's :func:`check_bag` result if the caller made it
        already (before starting a graph); otherwise the bag is checked here first (BagError)."""
        if mode not in ("lockstep", "realtime"):
            raise ReplayError(f"unknown mode {mode!r}")
        if not rate > 0:
            raise ReplayError("rate must be positive")
        if checked is None or Path(checked.path) != Path(bag_path):
            checked = check_bag(bag_path, self.contract)
        self._acking = mode == "lockstep"
        with BagReader(bag_path) as bag:
            input_types = dict(checked.input_types)
            total_in = sum(checked.counts.get(t, 0) for t in input_types)
            self.wait_for_graph(input_types)
            if on_ready is not None:
                on_ready()
            t_wall0 = time.monotonic()
            t_bag0 = None
            t_last = None
            last_progress = t_wall0
            silent_timeouts = 0  # lockstep timeouts in a row during which the graph produced nothing
            n_in = 0
            for raw in bag.messages(list(input_types)):
                self._poll()
                if t_bag0 is None:
                    t_bag0 = raw.timestamp
                t_last = raw.timestamp
                if mode == "realtime":
                    due = t_wall0 + (raw.timestamp - t_bag0) * 1e-9 / rate
                    while (wait := due - time.monotonic()) > 0:
                        self.executor.spin_once(timeout_sec=min(wait, 0.01))
                try:
                    stamp = stamp_ns(from_cdr(raw.data, raw.msgtype))
                except Exception as exc:
                    raise BagError(bag_path, f"cannot decode {raw.msgtype}: {exc}", raw.topic) from exc
                spec = self.contract.input(raw.topic)
                acked = self._acking and spec is not None and spec.ack is not None
                if acked and stamp is None:
                    raise ReplayError(f"topic {raw.topic}: the replay contract waits for acknowledgements of it by "
                                      f"header.stamp, but {raw.msgtype} has no header")
                stamp = raw.timestamp if stamp is None else stamp
                driving = spec is not None and bool(spec.expect)
                if mode == "lockstep":
                    if driving or (acked and sum(self._unacknowledged(raw.topic).values()) >= _ACK_WINDOW):
                        self._wait_acks()  # every camera message before it is consumed: no executor race
                    self._wait_delivery(raw.topic)
                self._publish_clock(raw.timestamp)
                self._published_at.setdefault(stamp, time.monotonic())
                if driving:  # owed before publishing: an answer may come before publish() returns
                    for o, n in spec.expect.items():
                        self._expected[(o, stamp)] += n
                    self._asked_by[stamp].append(raw.topic)
                if acked:  # the same for its acknowledgement
                    self._ack_owed[(raw.topic, stamp)] += 1
                    self._unacked.append((raw.topic, stamp, raw.data))
                    self._ack_wanted = True
                self._pubs[raw.topic].publish(raw.data)
                self.stats.messages_in[raw.topic] += 1
                n_in += 1
                if mode == "lockstep" and driving:
                    progress_before = self._progress
                    answered = self._wait_outputs(raw.topic, stamp, spec.expect)
                    # Discovery matches endpoints asymmetrically: the graph's (best-effort) reader may not
                    # know us yet when our writer already sees it, and then drops the very first samples.
                    # While the graph (or a node of it the launcher restarted) has not answered anything yet,
                    # a timed-out input is re-sent.
                    retries = 0
                    while not answered and self._fresh and retries < _RESENDS:
                        self.stats.timeouts.pop()
                        retries += 1
                        self.stats.first_message_retries += 1
                        self._pubs[raw.topic].publish(raw.data)
                        answered = self._wait_outputs(raw.topic, stamp, spec.expect)
                    if answered or self._progress != progress_before:
                        silent_timeouts = 0
                    else:
                        silent_timeouts += 1
                        # attach mode (the graph's launcher would say it stopped, see graph_failed)
                        if silent_timeouts >= _SILENT_INPUTS_ABORT and self.graph_failed is None:
                            raise ReplayError(
                                f"the graph stopped answering: none of the last {silent_timeouts} inputs got any "
                                f"output ({silent_timeouts * self.contract.timeout:.0f} s of silence), the last "
                                f"{raw.topic} stamp {stamp}")
                else:
                    self.executor.spin_once(timeout_sec=0)
                if self.progress_every > 0 and time.monotonic() - last_progress >= self.progress_every:
                    last_progress = time.monotonic()
                    self.log(f"replay progress: {n_in} of {total_in} input messages, "
                             f"{(raw.timestamp - t_bag0) * 1e-9:.1f} s of bag, "
                             f"{sum(self.stats.messages_out.values())} outputs, {len(self.stats.timeouts)} timeouts")
            if mode == "lockstep":
                self._wait_acks()  # camera messages after the last scan
            # let trailing outputs arrive (realtime; lockstep: late ones of timed-out inputs): until no owed
            # output has come for ``settle`` (realtime, while outputs are owed: for the contract's timeout)
            quiet_from = time.monotonic()
            while True:
                self._poll()
                owed = any(self._received[k] < n for k, n in self._expected.items())
                limit = self.contract.timeout if (owed and mode == "realtime") else settle
                if self._silent_for(quiet_from) >= limit:
                    self._drain()
                    if self._silent_for(quiet_from) >= limit:
                        break
                self.executor.spin_once(timeout_sec=0.05)
            self._poll(force=True)
            if self._held and any(self._held.values()):
                raise ReplayError("outputs from a publisher that was never identified: "
                                  + ", ".join(f"{len(v)} on {t}" for t, v in self._held.items() if v))
            self._reconcile()
            self.stats.wall_s = time.monotonic() - t_wall0
            self.stats.bag_s = 0.0 if t_bag0 is None else (t_last - t_bag0) * 1e-9
        if out_path is not None:
            self._write(out_path)
        return self.stats

    def _reconcile(self) -> None:
        """Every driving input still without (all of) its outputs, one entry per input message, and the outputs
        that no input asked for. Inputs sharing a stamp share its outputs; what is short goes to the last."""
        unanswered = []
        for stamp, topics in self._asked_by.items():
            short = {o: self._expected[(o, stamp)] - self._received[(o, stamp)]
                     for o in {o for t in topics for o in self.contract.input(t).expect}}
            for t in reversed(topics):
                missing = {}
                for o, n in self.contract.input(t).expect.items():
                    take = min(n, max(short[o], 0))
                    if take:
                        missing[o] = take
                        short[o] -= take
                if missing:
                    unanswered.append(Timeout(t, stamp, dict(sorted(missing.items()))))
        self.stats.unanswered = sorted(unanswered, key=lambda u: (u.stamp_ns, u.input_topic))
        self.stats.unacknowledged = [Timeout(t, stamp, {self.contract.input(t).ack: 1})
                                     for (t, stamp) in sorted(self._ack_owed, key=lambda k: (k[1], k[0]))
                                     for _ in range(self._ack_owed[(t, stamp)] - self._ack_got[(t, stamp)])]
        extra: dict[str, int] = defaultdict(int)
        for (o, stamp), n in self._received.items():
            over = n - self._expected.get((o, stamp), 0)
            if over > 0:
                extra[o] += over
        self.stats.unexpected_out = extra

    def _write(self, out_path: Path) -> None:
        # sorted by (bag time, topic, bytes): the order of arrival between topics is not part of the result
        records = sorted(self._records, key=lambda r: (r[2], r[0], r[3]))
        with BagWriter(out_path, overwrite=True) as w:
            for out in self.contract.outputs:
                w.add_topic(out.topic, out.msgtype)
            for topic, msgtype, t, data in records:
                w.write(topic, msgtype, t, data)

    def close(self) -> None:
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            if self.context.ok():
                rclpy.shutdown(context=self.context)

    def __enter__(self) -> "Replayer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
