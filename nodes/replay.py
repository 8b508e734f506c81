"""Replay a bag's input topics into a live graph, publish ``/clock``, record the graph's outputs.

Modes:
- ``lockstep``: publish one input message, then wait until every output it must cause (per the replay
  contract, matched by ``header.stamp``) has arrived, or the contract's timeout (reported) passes; only
  then publish the next. Results do not depend on machine speed.
- ``realtime``: publish at the bag's pace scaled by ``rate``; no waiting on outputs.

Outputs are recorded into an mcap bag with the message's own ``header.stamp`` as bag time (the clock
time for messages without a header), so two lockstep replays give identical output bags.

Before the first message the bag is checked against the contract (``check_bag``: readable, not truncated,
the contract's inputs with their types), and while the graph is discovered every subscriber of an input
topic and every publisher of a recorded topic is compared with the types the replay uses: a graph that
subscribes ``/scan`` as another type than the bag's is an error as soon as its subscription is seen (DDS
would never match the two, and the wait would end in "no subscriber" only after the discovery timeout).
"""

from __future__ import annotations

import time
from collections import defaultdict
from pathlib import Path
from typing import Callable

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, DurabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock

from gaitstab_nodes.cdr import from_cdr, message_class, stamp_ns
from gaitstab_ros.bag import BagError, BagReader, BagWriter
from gaitstab_ros.replay.contract import BagCheck, ReplayContract, check_bag
from gaitstab_ros.replay.stats import ReplayStats, Timeout

# Deep queues: lockstep never has more than a handful in flight, realtime at high rate may. Reliable and
# transient local: compatible with every subscriber, including the graph's transient-local state readers
# (a bag's gait_state may be replayed into the com_estimator).
_PUB_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
_CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


class ReplayError(RuntimeError):
    """The replay could not run (graph not found, bad bag, ...); message is for the user."""


def _sub_qos(name: str) -> QoSProfile:
    if name == "sensor_data":
        return qos_profile_sensor_data
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)


class Replayer:
    """Owns its own rclpy context, a node with the input publishers and output subscriptions."""

    def __init__(self, contract: ReplayContract, *, node_name: str = "gaitstab_replay",
                 log: Callable[[str], None] = print):
        self.contract = contract
        self.log = log
        self.context = Context()
        rclpy.init(args=[], context=self.context)
        self.node = Node(node_name, context=self.context, start_parameter_services=False,
                         enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.clock_pub = self.node.create_publisher(Clock, "/clock", _CLOCK_QOS)
        self.stats = ReplayStats()
        self._pubs: dict[str, object] = {}
        self._received: dict[tuple[str, int], int] = defaultdict(int)
        self._published_at: dict[int, float] = {}  # stamp -> wall time of the first input with that stamp
        self._records: list[tuple[str, str, int, bytes]] = []
        self._clock_ns = 0
        self._subs = {}
        for out in contract.outputs:
            cls = message_class(out.msgtype)
            self._subs[out.topic] = self.node.create_subscription(
                cls, out.topic, self._make_cb(out.topic, out.msgtype), _sub_qos(out.qos), raw=True)

    # -- receiving ---------------------------------------------------------------------------------------
    def _make_cb(self, topic: str, msgtype: str):
        def cb(data: bytes) -> None:
            now = time.monotonic()
            try:
                stamp = stamp_ns(from_cdr(data, msgtype))
            except Exception:  # a message we cannot decode is still recorded, just not matched
                stamp = None
            key_stamp = self._clock_ns if stamp is None else stamp
            self._received[(topic, key_stamp)] += 1
            self.stats.messages_out[topic] += 1
            sent = self._published_at.get(key_stamp)
            if sent is not None and stamp is not None:
                self.stats.latencies_s[topic].append(now - sent)
            self._records.append((topic, msgtype, key_stamp, bytes(data)))
        return cb

    # -- discovery -----------------------------------------------------------------------------------------
    def wait_for_graph(self, input_types: dict[str, str], timeout: float | None = None) -> None:
        """Create publishers and wait until the graph has subscribed/published everything we need."""
        for topic, msgtype in input_types.items():
            self._pubs[topic] = self.node.create_publisher(message_class(msgtype), topic, _PUB_QOS)
        timeout = self.contract.discovery_timeout if timeout is None else timeout
        deadline = time.monotonic() + timeout
        needed_in = [t for t in input_types if self.contract.input(t) and self.contract.input(t).expect]
        needed_out = sorted({o for t in needed_in for o in self.contract.input(t).expect})
        while True:
            self._check_graph_types(input_types)
            missing = [f"subscriber of {t}" for t in needed_in if self._pubs[t].get_subscription_count() < 1]
            # matched endpoints, not just discovered ones: a message sent before the match would be lost
            missing += [f"publisher of {t}" for t in needed_out if self._subs[t].get_publisher_count() < 1]
            if not missing:
                self._wait_graph_settled(deadline, input_types)
                return
            if time.monotonic() > deadline:
                raise ReplayError(f"graph not ready after {timeout:.0f} s: no {', no '.join(missing)}")
            self.executor.spin_once(timeout_sec=0.05)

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

    def _endpoint_counts(self) -> tuple:
        topics = sorted({i.topic for i in self.contract.inputs} | set(self.contract.output_topics))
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

    def _wait_outputs(self, topic: str, stamp: int, expect: dict[str, int]) -> None:
        deadline = time.monotonic() + self.contract.timeout
        while True:
            missing = {o: n - self._received[(o, stamp)] for o, n in expect.items() if self._received[(o, stamp)] < n}
            if not missing:
                return
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                self.stats.timeouts.append(Timeout(topic, stamp, missing))
                return
            self.executor.spin_once(timeout_sec=min(remaining, 0.05))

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
        with BagReader(bag_path) as bag:
            input_types = dict(checked.input_types)
            self.wait_for_graph(input_types)
            if on_ready is not None:
                on_ready()
            t_wall0 = time.monotonic()
            t_bag0 = None
            t_last = None
            for raw in bag.messages(list(input_types)):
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
                stamp = raw.timestamp if stamp is None else stamp
                self._publish_clock(raw.timestamp)
                self._published_at.setdefault(stamp, time.monotonic())
                self._pubs[raw.topic].publish(raw.data)
                self.stats.messages_in[raw.topic] += 1
                spec = self.contract.input(raw.topic)
                if mode == "lockstep" and spec is not None and spec.expect:
                    self._wait_outputs(raw.topic, stamp, spec.expect)
                    # Discovery matches endpoints asymmetrically: the graph's (best-effort) reader may not
                    # know us yet when our writer already sees it, and then drops the very first samples.
                    # While the graph has produced nothing at all, a timed-out input is re-sent.
                    retries = 0
                    while (self.stats.timeouts and self.stats.timeouts[-1].stamp_ns == stamp
                           and not self.stats.messages_out and retries < 3):
                        self.stats.timeouts.pop()
                        retries += 1
                        self.stats.first_message_retries += 1
                        self._pubs[raw.topic].publish(raw.data)
                        self._wait_outputs(raw.topic, stamp, spec.expect)
                else:
                    self.executor.spin_once(timeout_sec=0)
            # let trailing outputs arrive (realtime, or outputs nobody waited for)
            quiet_until = time.monotonic() + settle
            n_seen = sum(self.stats.messages_out.values())
            while time.monotonic() < quiet_until:
                self.executor.spin_once(timeout_sec=0.05)
                n_now = sum(self.stats.messages_out.values())
                if n_now != n_seen:
                    n_seen, quiet_until = n_now, time.monotonic() + settle
            self.stats.wall_s = time.monotonic() - t_wall0
            self.stats.bag_s = 0.0 if t_bag0 is None else (t_last - t_bag0) * 1e-9
        if out_path is not None:
            self._write(out_path)
        return self.stats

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
