"""Bulk offline evaluation: the graph's three cores chained in one process, without DDS (issue 18).

For one bag, :func:`run_bag` does what ``gaitstab replay BAG --graph config/graph.yaml --mode lockstep`` makes the
launched graph do, message by message in bag order, with the replay's simulated clock:

- **clock**: every input message (``/scan`` and the camera topics, :data:`INPUTS`) first advances the clock to
  its bag time, as the replay's ``/clock`` (never backwards); the nodes' ``now`` is that clock.
- **leg_tracker** (``nodes/leg_tracker_node.py``): ``LegTracker(cfg, default_rng(cfg.seed))``, one ``step`` per
  scan; a scan that raises gives ``GaitEstimate.lost`` (the node answers it LOST). One session per bag (the
  replay launches a fresh graph per bag): the session id is constant, so the monitor sees no restart.
- **com_estimator** (``nodes/com_estimator_node.py``): ``build_pipeline`` from the same parameters, camera
  messages through :func:`gaitstab_ros.messages.camera.feed` (the node's and the dataset builder's path) in bag
  order, so every camera message before a scan is in before that scan's gait_state; one ``estimate`` per
  gait_state stamp.
- **stability_predictor** (``nodes/stability_node.py``): the model bundle (``load_bundle``), ``make_predictor``
  and :class:`~gaitstab_ros.stability.alarm.FallRiskMonitor` themselves (not the offline mirror
  ``lab.stability.decisions.node_states``: the monitor's reasons, pairing and ``at_publish`` are what the node
  publishes). Per scan: ``on_gait`` then ``on_com`` at ``now`` = the clock, each decision through
  ``at_publish(d, now)``. The heartbeat timer (``heartbeat_period / HEARTBEAT_CHECKS_PER_PERIOD`` on the node
  clock, created at clock 0) is emulated: when the clock reaches the timer's next tick, ``heartbeat(now)`` runs
  before the message that advanced it is handled, and the tick moves to the next multiple of the period after
  ``now`` (rcl skips missed ticks). Heartbeat decisions are flagged (``heartbeat``).

The message round trip is emulated where it changes a value: a LOST gait_state carries zero leg fields and
``visible`` false; everything else is float64 in the messages, so the samples equal the node's.

The result is per-frame arrays (:class:`GraphRun`), saved as one ``.npz`` per input bag by :func:`save`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gaitstab_ros.bag import BagReader
from gaitstab_ros.com import config as com_config
from gaitstab_ros.com.types import ComEstimate, ComStatus
from gaitstab_ros.lab.legs.bagdata import find_bags, scan_from_msg  # noqa: F401  (find_bags: the CLI's)
from gaitstab_ros.lab.stability.dataset import CAMERA_INPUTS, SCAN
from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.legs.estimate import GaitEstimate, TrackStatus
from gaitstab_ros.legs.tracker import LegTracker
from gaitstab_ros.messages.camera import feed, stamp_ns
from gaitstab_ros.paths import config_dir, models_dir
from gaitstab_ros.stability.alarm import ComSample, Decision, FallRiskMonitor, GaitSample
from gaitstab_ros.stability.artifact import ModelBundle, load_bundle
from gaitstab_ros.stability.config import HEARTBEAT_CHECKS_PER_PERIOD, StabilityConfig
from gaitstab_ros.stability.inference import make_predictor

INPUTS = (*CAMERA_INPUTS, SCAN)  # the replay's inputs (config/graph.yaml), read in bag order
SESSION = 1  # one session per bag for both estimators (a fresh graph per replayed bag)


@dataclass(frozen=True)
class GraphConfig:
    """The three nodes' parameters and the model, as the graph file's params files give them."""

    legs: LegTrackerConfig
    com: com_config.ComEstimatorConfig
    stability: StabilityConfig
    bundle: ModelBundle

    @classmethod
    def from_files(cls, leg_params: Path | None = None, com_params: Path | None = None,
                   stability_params: Path | None = None) -> "GraphConfig":
        cfg = config_dir()
        stab = StabilityConfig.from_file(stability_params or cfg / "stability_predictor.yaml")
        model = Path(stab.model_file)
        return cls(LegTrackerConfig.from_file(leg_params or cfg / "leg_tracker.yaml"),
                   com_config.ComEstimatorConfig.from_file(com_params or cfg / "com_estimator.yaml"), stab,
                   load_bundle(model if model.is_absolute() else models_dir() / model))


@dataclass
class GraphRun:
    """One bag's outputs, per message in publishing order: ``gait`` / ``com`` / ``fall_risk`` arrays by field."""

    bag: str
    gait: dict[str, np.ndarray]
    com: dict[str, np.ndarray]
    fall_risk: dict[str, np.ndarray]
    bag_s: float  # first to last input message [s of bag time]
    wall_s: float
    counters: dict = field(default_factory=dict)

    def arrays(self) -> dict[str, np.ndarray]:
        return {f"{topic}:{k}": v for topic, d in (("gait_state", self.gait), ("com_state", self.com),
                                                   ("fall_risk", self.fall_risk)) for k, v in d.items()}


def _gait_sample(est: GaitEstimate, stamp: int) -> GaitSample:
    """The predictor's view of the gait_state the tracker publishes for ``est`` (LOST: zero legs, not visible)."""
    if est.status == TrackStatus.LOST:
        return GaitSample(stamp, (0.0, 0.0), (0.0, 0.0), int(est.phase), int(est.status), False, SESSION)
    left, right = est.left.position, est.right.position
    return GaitSample(stamp, (float(left[0]), float(left[1])), (float(right[0]), float(right[1])), int(est.phase),
                      int(est.status), bool(est.left.visible or est.right.visible), SESSION)


class _Recorder:
    def __init__(self):
        self.gait, self.com, self.risk = [], [], []

    def decisions(self, ds: list[Decision], heartbeat: bool = False) -> None:
        self.risk += [(d.stamp, d.probability, d.state, d.reasons, d.frames_in_window, heartbeat) for d in ds]

    def result(self, bag: Path, bag_s: float, wall_s: float, counters: dict) -> GraphRun:
        g = np.array(self.gait, float).reshape(-1, 9)
        c = np.array(self.com, float).reshape(-1, 6)
        r = np.array(self.risk, float).reshape(-1, 6)
        i64 = np.int64
        gait = {"stamp": np.array([x[0] for x in self.gait], i64), "left": g[:, 1:3], "right": g[:, 3:5],
                "visible": g[:, 5:7].astype(bool), "phase": g[:, 7].astype(i64), "status": g[:, 8].astype(i64)}
        com = {"stamp": np.array([x[0] for x in self.com], i64), "xy": c[:, 1:3], "measured": c[:, 3].astype(bool),
               "age": c[:, 4], "status": c[:, 5].astype(i64)}
        risk = {"stamp": np.array([x[0] for x in self.risk], i64), "probability": r[:, 1], "state": r[:, 2].astype(i64),
                "reasons": r[:, 3].astype(i64), "frames_in_window": r[:, 4].astype(i64),
                "heartbeat": r[:, 5].astype(bool)}
        return GraphRun(str(bag), gait, com, risk, bag_s, wall_s, counters)


def run_bag(bag: Path | str, cfg: GraphConfig) -> GraphRun:
    """The lockstep replay of ``bag`` through the three cores (module docstring)."""
    t0 = time.perf_counter()
    bag = Path(bag)
    tracker = LegTracker(cfg.legs, np.random.default_rng(cfg.legs.seed))
    pipeline = com_config.build_pipeline(cfg.com)
    st = cfg.stability
    monitor = FallRiskMonitor(make_predictor(cfg.bundle, st.inference, st.threads), st.monitor)
    tick = int(round(st.heartbeat_period / HEARTBEAT_CHECKS_PER_PERIOD * 1e9))
    next_tick = tick  # the node's timer, created at clock 0 (sim time before the first /clock)
    rec = _Recorder()
    clock = 0
    first = last = None
    with BagReader(bag) as reader:
        topics = [t for t in INPUTS if t in reader.topics()]
        for raw, msg in reader.decoded(topics):
            if raw.timestamp > clock or clock == 0:  # the replay's /clock
                clock = raw.timestamp
            first = raw.timestamp if first is None else first
            last = raw.timestamp
            if clock >= next_tick:
                hb = monitor.heartbeat(clock)
                if hb is not None:
                    rec.decisions([monitor.at_publish(hb, clock)], heartbeat=True)
                next_tick = (clock // tick + 1) * tick
            if raw.topic != SCAN:
                feed(pipeline, CAMERA_INPUTS[raw.topic], msg)  # a malformed one is counted (pipeline.counters)
                continue
            stamp = stamp_ns(msg.header.stamp)
            try:
                est = tracker.step(scan_from_msg(msg))
            except Exception:  # the node answers such a scan LOST
                est = GaitEstimate.lost(math.nan)
            g = _gait_sample(est, stamp)
            valid = est.status != TrackStatus.LOST
            rec.gait.append((stamp, *g.left_xy, *g.right_xy, valid and est.left.visible, valid and est.right.visible,
                             g.phase, g.status))
            decided = [monitor.at_publish(d, clock) for d in monitor.on_gait(g, clock)]
            try:
                com = pipeline.estimate(stamp)
            except Exception:  # the node still answers this stamp
                com = ComEstimate(stamp, *([math.nan] * 4), [math.nan] * 16, False, math.inf, ComStatus.STALE)
            rec.com.append((stamp, com.x, com.y, com.measured, com.time_since_measurement, int(com.status)))
            c = ComSample(stamp, (float(com.x), float(com.y)), int(com.status), float(com.time_since_measurement),
                          SESSION)
            decided += [monitor.at_publish(d, clock) for d in monitor.on_com(c, clock)]
            rec.decisions(decided)
    bag_s = 0.0 if first is None else (last - first) * 1e-9
    counters = {"monitor": dict(monitor.counters), "com": pipeline.counters.as_dict(),
                "legs_resets": {str(k): int(v) for k, v in dict(tracker.resets).items()}}
    return rec.result(bag, bag_s, time.perf_counter() - t0, counters)


def save(run: GraphRun, path: Path) -> Path:
    """``run``'s arrays (``gait_state:stamp``, ``fall_risk:probability``, ...) and its bag and times, as .npz."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **{k.replace(":", "__"): v for k, v in run.arrays().items()},
                        bag=np.array(run.bag), bag_s=np.array(run.bag_s), wall_s=np.array(run.wall_s))
    return path


def load(path: Path) -> dict[str, np.ndarray]:
    """The arrays :func:`save` wrote, by their ``topic:field`` names (plus ``bag``, ``bag_s``, ``wall_s``)."""
    with np.load(path) as z:
        return {k.replace("__", ":"): z[k] for k in z.files}
