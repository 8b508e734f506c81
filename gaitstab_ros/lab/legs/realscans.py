"""The leg detector and tracker on real laser scans (the shared bags from angusleigh/leg_tracker).

- :func:`labelled_detection_scores`: recall and precision of the detector against labelled leg positions
  (``/leg_cluster_positions``, PoseArray in the scan's frame) within a distance tolerance. Precision is given
  twice: over every detection in the region of interest, and over detections near the labelled person only
  (the labels cover one person; other leg-like things in the room are not labelled).
- :func:`track_bag`: the tracker over every scan of a bag (counting errors instead of stopping);
  :func:`plot_tracks` draws the tracks over the scans.
- :func:`evaluate_person_positions`: the tracker over a bag with person-position ground truth (PoseArray,
  PoseStamped, PointStamped, people types such as ``leg_tracker/msg/PersonArray``: see :func:`truth_layout`),
  scored with CLEAR-MOT and the single-user figures of :mod:`gaitstab_ros.lab.legs.clear_mot`.

Both expect a config whose laser pose and region of interest suit the recording (``config/leg_tracker_room.yaml``:
laser frame = base_link, region of interest = the room).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype

from gaitstab_ros.bag import BagReader
from gaitstab_ros.lab.legs.bagdata import read_scans as _read_scans
from gaitstab_ros.messages.laser import scan_from_msg
from gaitstab_ros.lab.legs.clear_mot import (MATCH_DISTANCE, NEAR_DISTANCE, ClearMot, assign_truth_ids,
                                         proximity_scores)
from gaitstab_ros.legs.config import LegTrackerConfig
from gaitstab_ros.legs.detection import LegDetector
from gaitstab_ros.legs.estimate import TrackStatus
from gaitstab_ros.legs.static_map import StaticMap
from gaitstab_ros.lab.legs.metrics import EstimateArrays
from gaitstab_ros.legs.tracker import LegTracker
from gaitstab_ros.stamps import stamp_ns
from gaitstab_ros.types import LaserScanData

LASER_SCAN = "sensor_msgs/msg/LaserScan"


def read_labelled(path: Path | str, scan_topic: str = "/training_scan",
                  label_topic: str = "/leg_cluster_positions") -> list[tuple[LaserScanData, np.ndarray]]:
    """(scan, labelled positions (K, 2)) pairs: each scan with the latest label message before it."""
    out: list[tuple[LaserScanData, np.ndarray]] = []
    labels: np.ndarray | None = None
    with BagReader(path) as bag:
        for raw, msg in bag.decoded([scan_topic, label_topic]):
            if raw.topic == label_topic:
                labels = np.array([[p.position.x, p.position.y] for p in msg.poses], float).reshape(-1, 2)
            elif labels is not None:
                out.append((scan_from_msg(msg), labels))
    return out


def _greedy_pairs(d: np.ndarray, tol: float, one_set: bool = False) -> list[tuple[int, int]]:
    """One-to-one (row, column) pairs of a distance matrix, closest first, each at most ``tol`` apart: each row
    and each column is used once. ``one_set``: rows and columns are the same items (a square matrix with inf
    on and below the diagonal), each used once in either role."""
    row_used, col_used = np.zeros(d.shape[0], bool), np.zeros(d.shape[1], bool)
    if one_set:
        col_used = row_used
    out = []
    for flat in np.argsort(d, axis=None):
        i, j = np.unravel_index(flat, d.shape)
        if d[i, j] > tol:
            break
        if not row_used[i] and not col_used[j]:
            row_used[i] = col_used[j] = True
            out.append((int(i), int(j)))
    return out


def _matches(det: np.ndarray, lab: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """(label matched (K,), detection matched (M,)) with one-to-one greedy matching by distance <= tol."""
    lab_ok, det_ok = np.zeros(len(lab), bool), np.zeros(len(det), bool)
    if len(det) and len(lab):
        for i, j in _greedy_pairs(np.hypot(*(det[:, None, :] - lab[None, :, :]).transpose(2, 0, 1)), tol):
            det_ok[i] = lab_ok[j] = True
    return lab_ok, det_ok


def labelled_detection_scores(pairs: list[tuple[LaserScanData, np.ndarray]], config: LegTrackerConfig,
                              tolerance: float = 0.15, near: float = 0.6) -> dict:
    """Recall / precision of detections vs labels within ``tolerance`` [m] (one-to-one matching).

    ``precision_near_person`` counts only detections within ``near`` [m] of a label of that scan.
    """
    detector = LegDetector(config)
    n_lab = n_lab_hit = n_det = n_det_hit = n_near = n_near_hit = 0
    for scan, lab in pairs:
        det = detector.detect(scan).positions
        lab_ok, det_ok = _matches(det, lab, tolerance)
        n_lab += len(lab)
        n_lab_hit += int(lab_ok.sum())
        n_det += len(det)
        n_det_hit += int(det_ok.sum())
        if len(det) and len(lab):
            close = np.hypot(*(det[:, None, :] - lab[None, :, :]).transpose(2, 0, 1)).min(axis=1) <= near
        else:
            close = np.zeros(len(det), bool)
        n_near += int(close.sum())
        n_near_hit += int((det_ok & close).sum())
    return {
        "scans": len(pairs), "labels": n_lab, "detections": n_det, "tolerance_m": tolerance,
        "recall": n_lab_hit / n_lab if n_lab else float("nan"),
        "precision": n_det_hit / n_det if n_det else float("nan"),
        "precision_near_person": n_near_hit / n_near if n_near else float("nan"),
        "near_person_m": near,
    }


@dataclass
class TrackRun:
    """The tracker over one bag: scans, estimates and how many scans raised an error (should be 0)."""

    scans: list[LaserScanData]
    estimates: EstimateArrays
    errors: int = 0
    detections: list[np.ndarray] = field(default_factory=list)
    resets: dict = field(default_factory=dict)


def track_bag(path: Path | str, config: LegTrackerConfig, topic: str = "/scan") -> TrackRun:
    """Run :class:`LegTracker` over every scan on ``topic``; an exception counts as an error and a LOST frame."""
    from gaitstab_ros.legs.estimate import GaitEstimate

    tracker = LegTracker(config, np.random.default_rng(config.seed))
    scans, est, dets = [], [], []
    errors = 0
    with BagReader(path) as bag:
        for _, msg in bag.decoded([topic]):
            scan = scan_from_msg(msg)
            scans.append(scan)
            try:
                est.append(tracker.step(scan))
            except Exception:  # noqa: BLE001 - counted and reported: the deliverable is "no error"
                errors += 1
                est.append(GaitEstimate.lost(scan.stamp))
            d = tracker.last_detections
            dets.append(d.positions.copy() if d is not None else np.zeros((0, 2)))
    return TrackRun(scans, EstimateArrays.from_estimates(est), errors, dets, dict(tracker.resets))


def track_summary(run: TrackRun) -> dict:
    """Counts for the report: scans, errors, statuses, track starts."""
    st = run.estimates.status
    tracked = st != TrackStatus.LOST
    starts = int(np.count_nonzero(tracked[1:] & ~tracked[:-1]) + (1 if len(st) and tracked[0] else 0))
    return {"scans": len(run.scans), "errors": run.errors,
            "tracking": int(np.sum(st == TrackStatus.TRACKING)), "partial": int(np.sum(st == TrackStatus.PARTIAL)),
            "lost": int(np.sum(st == TrackStatus.LOST)), "track_starts": starts,
            "mean_detections": float(np.mean([len(d) for d in run.detections])) if run.detections else 0.0,
            "resets": run.resets}


def plot_tracks(run: TrackRun, config: LegTrackerConfig, out: Path | str, title: str = "") -> Path:
    """Top view: scan points of a few scans (grey), detections (dots) and both legs' tracks coloured by time;
    and x/y of the tracks over time. Saved as a small PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    detector = LegDetector(config)
    e = run.estimates
    ok = e.status != TrackStatus.LOST
    t = e.stamp - e.stamp[0] if len(e.stamp) else e.stamp
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4.6), gridspec_kw={"width_ratios": [1.1, 1]})
    for k in np.linspace(0, len(run.scans) - 1, 6).astype(int) if run.scans else []:
        p = detector.points(run.scans[k])
        ax.plot(p[:, 0], p[:, 1], ".", color="0.75", ms=1.0, rasterized=True)
    det = np.concatenate([d for d in run.detections if len(d)] or [np.zeros((0, 2))])
    ax.plot(det[:, 0], det[:, 1], ".", color="0.45", ms=0.6, rasterized=True, label="leg candidates")
    sc = None
    for leg, marker in ((e.left, "o"), (e.right, "s")):
        sc = ax.scatter(leg[ok, 0], leg[ok, 1], c=t[ok], s=2.0, marker=marker, cmap="viridis", rasterized=True)
    if sc is not None:
        fig.colorbar(sc, ax=ax, label="time [s]", fraction=0.04)
    ax.plot([config.laser_x], [config.laser_y], "r^", ms=5, label="laser")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("tracks (left: o, right: s) over the scans")
    ax.legend(loc="upper right", fontsize=7, markerscale=3)
    for leg, name, col in ((e.left, "left", "tab:blue"), (e.right, "right", "tab:orange")):
        x = np.where(ok, leg[:, 0], np.nan)
        y = np.where(ok, leg[:, 1], np.nan)
        bx.plot(t, x, "-", color=col, lw=0.8, label=f"{name} x")
        bx.plot(t, y, "--", color=col, lw=0.8, label=f"{name} y")
    lost = ~ok
    if lost.any():
        bx.fill_between(t, 0, 1, where=lost, color="0.9", transform=bx.get_xaxis_transform(), label="LOST")
    bx.set_xlabel("time [s]")
    bx.set_ylabel("position [m]")
    bx.legend(fontsize=7, ncol=3, loc="upper right")
    bx.set_title("track coordinates")
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out


# -- person-position ground truth: evaluate legs --real -----------------------------------------------------------

class TruthError(ValueError):
    """The bag or its truth topic cannot be used for the evaluation (one line, fit for a user)."""


_POSITION_FIELDS = ("pose", "position", "pos", "point")  # followed, in this order, down to a point
_ID_FIELDS = ("id", "object_id", "track_id", "name")


@dataclass(frozen=True)
class TruthLayout:
    """Where a truth message type keeps its person positions.

    ``list_field``: the sequence of persons (``poses``, ``people``), or None for one position per message;
    ``position_path``: attributes from an entry (or the message) down to a point with x, y [m];
    ``id_field``: an entry's id, if it has one; ``has_header``: the message has ``std_msgs/Header header``."""

    msgtype: str
    list_field: str | None
    position_path: tuple[str, ...]
    id_field: str | None
    has_header: bool


def _fields(defs: dict, typename: str) -> dict:
    return dict(defs[typename][1]) if typename in defs else {}


def _position_path(defs: dict, typename: str, depth: int = 4) -> tuple[str, ...] | None:
    """Attributes from a message of ``typename`` down to a point (x, y base fields), or None."""
    fields = _fields(defs, typename)
    if fields.get("x", (None,))[0] == Nodetype.BASE and fields.get("y", (None,))[0] == Nodetype.BASE:
        return ()
    if depth == 0:
        return None
    for name in _POSITION_FIELDS:
        desc = fields.get(name)
        if desc is not None and desc[0] == Nodetype.NAME:
            sub = _position_path(defs, desc[1], depth - 1)
            if sub is not None:
                return (name, *sub)
    return None


def truth_layout(defs: dict, msgtype: str) -> TruthLayout:
    """The :class:`TruthLayout` of ``msgtype`` from typestore field definitions; :class:`TruthError` if the type
    holds no person positions (a list of entries with ``.pose.position`` / ``.position`` / ``.pos``, or one
    pose or point)."""
    fields = _fields(defs, msgtype)
    if not fields:
        raise TruthError(f"unknown message type {msgtype}")
    has_header = fields.get("header", (None, None))[1] == "std_msgs/msg/Header"
    for name, desc in fields.items():  # a list of persons first (PoseArray, PersonArray, ...)
        if desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE) and desc[1][0][0] == Nodetype.NAME:  # of messages
            entry = desc[1][0][1]
            path = _position_path(defs, entry)
            if path is not None:
                entry_fields = _fields(defs, entry)
                id_field = next((f for f in _ID_FIELDS if entry_fields.get(f, (None,))[0] == Nodetype.BASE), None)
                return TruthLayout(msgtype, name, path, id_field, has_header)
    path = _position_path(defs, msgtype)
    if path is not None and path:  # a message that is itself a bare point is no person position
        id_field = next((f for f in _ID_FIELDS if fields.get(f, (None,))[0] == Nodetype.BASE), None)
        return TruthLayout(msgtype, None, path, id_field, has_header)
    raise TruthError(f"{msgtype} holds no person positions (wanted: PoseArray, PoseStamped, PointStamped, or a "
                     "list of entries with .pose.position, .position or .pos)")


def _get(obj: Any, path: tuple[str, ...]) -> Any:
    for name in path:
        obj = getattr(obj, name)
    return obj


@dataclass(frozen=True)
class TruthFrame:
    """One truth message: positions (K, 2) [m] in ``frame_id``, their ids (None: the type has none), its header
    stamp and bag time [ns] (header 0: none or unset)."""

    header_ns: int
    bag_ns: int
    positions: np.ndarray
    ids: list | None
    frame_id: str


def truth_frame(layout: TruthLayout, msg: Any, bag_ns: int) -> TruthFrame:
    """Person positions of one truth message (see :class:`TruthLayout`)."""
    entries = list(getattr(msg, layout.list_field)) if layout.list_field else [msg]
    xy = np.array([[float(p.x), float(p.y)] for p in (_get(e, layout.position_path) for e in entries)],
                  float).reshape(-1, 2)
    ids = [getattr(e, layout.id_field) for e in entries] if layout.id_field else None
    if ids is not None and (len(set(ids)) != len(ids) or any(i == "" for i in ids)):
        ids = None  # not usable as identities
    header_ns = stamp_ns(msg.header.stamp) if layout.has_header else 0
    frame = str(msg.header.frame_id) if layout.has_header else ""
    return TruthFrame(header_ns, int(bag_ns), xy, ids, frame)


def pair_legs(legs: np.ndarray, max_separation: float = 0.8) -> tuple[np.ndarray, int]:
    """Persons (P, 2) [m] from leg positions (K, 2): the closest pairs at most ``max_separation`` [m] apart
    first, each pair's mean a person; a leg left without a partner is a person at that leg, off its centre by
    about half a step. Also returns how many persons came from one leg."""
    legs = np.asarray(legs, float).reshape(-1, 2)
    m = len(legs)
    used = np.zeros(m, bool)
    persons = []
    if m:
        d = np.hypot(*(legs[:, None, :] - legs[None, :, :]).transpose(2, 0, 1))
        d[np.tril_indices(m)] = np.inf
        for i, j in _greedy_pairs(d, max_separation, one_set=True):
            used[i] = used[j] = True
            persons.append((legs[i] + legs[j]) / 2)
    persons += [legs[k] for k in np.flatnonzero(~used)]
    return np.array(persons, float).reshape(-1, 2), int(np.sum(~used))


def _to_base(xy: np.ndarray, config: LegTrackerConfig) -> np.ndarray:
    """Points [m] in the laser frame -> base_link, with the config's laser pose."""
    c, s = math.cos(config.laser_yaw), math.sin(config.laser_yaw)
    return xy @ np.array([[c, s], [-s, c]]) + np.array([config.laser_x, config.laser_y])


def evaluate_person_positions(path: Path | str, truth_topic: str, config: LegTrackerConfig, *,
                              scan_topic: str | None = None, tolerance: float = 0.1, truth_kind: str = "persons",
                              leg_pair_max: float = 0.8, threshold: float = MATCH_DISTANCE,
                              near: float = NEAR_DISTANCE) -> dict:
    """Run :class:`LegTracker` over every scan of a bag and score its person against the truth topic.

    - The tracked person of a scan is the mean of both legs' positions when the status is not LOST. A track id
      starts with each LOST -> tracking transition and with each restart (an increase of ``tracker.resets``).
    - Each scan is scored against the truth message nearest in time, if within ``tolerance`` [s]; scans
      without one are not scored. Times are header stamps when every scan and truth message has one, else the
      bag's record times for both.
    - ``truth_kind="legs"``: the truth gives leg positions; :func:`pair_legs` makes persons of them.
    - Truth in the scan's frame is moved to base_link with the config's laser pose; truth in ``base_link`` is
      used as is; another frame cannot be transformed and is compared as if it were the scan's (a warning says
      so).
    - True persons without ids are named by :func:`assign_truth_ids`.

    Returns counts, CLEAR-MOT (``threshold`` [m]), the share within ``near`` [m] and its RMSE, restarts, and the
    warnings. Raises :class:`TruthError` for a missing topic or a truth type without positions,
    :class:`~gaitstab_ros.bag.BagError` for a bag that cannot be read.
    """
    from gaitstab_ros.legs.estimate import GaitEstimate

    if truth_kind not in ("persons", "legs"):
        raise TruthError(f"truth kind must be 'persons' or 'legs', got {truth_kind!r}")
    path = Path(path)
    warnings: list[str] = []
    scans: list[tuple[int, LaserScanData]] = []
    truth: list[TruthFrame] = []
    with BagReader(path) as bag:
        topics = bag.topics()
        if truth_topic not in topics:
            raise TruthError(f"{path}: no truth topic {truth_topic} (topics: {', '.join(sorted(topics))})")
        if scan_topic is None:
            found = sorted(t for t, i in topics.items() if i.msgtype == LASER_SCAN)
            if len(found) != 1:
                raise TruthError(f"{path}: {'no' if not found else 'several'} LaserScan topics"
                                 f"{' (' + ', '.join(found) + ')' if found else ''}; name one with --scan-topic")
            scan_topic = found[0]
        elif scan_topic not in topics:
            raise TruthError(f"{path}: no scan topic {scan_topic} (topics: {', '.join(sorted(topics))})")
        elif topics[scan_topic].msgtype != LASER_SCAN:
            raise TruthError(f"{path}: {scan_topic} is {topics[scan_topic].msgtype}, not a LaserScan")
        truth_type = topics[truth_topic].msgtype
        try:
            layout = truth_layout(bag.store.fielddefs, truth_type)
        except TruthError as exc:
            raise TruthError(f"{path} (topic {truth_topic}): {exc}") from None
        for raw, msg in bag.decoded([scan_topic, truth_topic]):
            if raw.topic == scan_topic:
                scans.append((raw.timestamp, scan_from_msg(msg)))
            if raw.topic == truth_topic:
                truth.append(truth_frame(layout, msg, raw.timestamp))
    if not scans:
        raise TruthError(f"{path}: no scans on {scan_topic}")
    if not truth:
        raise TruthError(f"{path}: no messages on {truth_topic}")

    # clock: header stamps if every message has one, else bag record times
    use_header = all(t.header_ns > 0 for t in truth) and all(s.stamp > 0 for _, s in scans)
    if use_header:
        scan_t = np.array([round(s.stamp * 1e9) for _, s in scans], np.int64)
        truth_t = np.array([t.header_ns for t in truth], np.int64)
    else:
        scan_t = np.array([b for b, _ in scans], np.int64)
        truth_t = np.array([t.bag_ns for t in truth], np.int64)
        warnings.append("messages without header stamps: scans and truth matched by the bag's record times")
    order = np.argsort(truth_t, kind="stable")
    truth_t, truth = truth_t[order], [truth[k] for k in order]

    # frames
    scan_frame = scans[0][1].frame_id
    truth_frames = sorted({t.frame_id for t in truth})
    other = [f for f in truth_frames if f not in (scan_frame, "base_link")]
    if other:
        warnings.append(f"truth in frame {', '.join(repr(f) for f in other)}, scans in {scan_frame!r}: no transform "
                        "known, compared as if in the scan's frame")

    # the tracker over every scan
    tracker = LegTracker(config, np.random.default_rng(config.seed))
    person: list[np.ndarray | None] = []
    track_id: list[int | None] = []
    errors, n_ids, prev_tracked, prev_resets = 0, 0, False, 0
    for _, scan in scans:
        try:
            est = tracker.step(scan)
        except Exception:  # noqa: BLE001 - counted and reported, as in track_bag
            errors += 1
            est = GaitEstimate.lost(scan.stamp)
        resets = sum(tracker.resets.values())
        tracked = est.status != TrackStatus.LOST
        if tracked and (not prev_tracked or resets > prev_resets):
            n_ids += 1
        prev_tracked, prev_resets = tracked, resets
        person.append(0.5 * (est.left.position + est.right.position) if tracked else None)
        track_id.append(n_ids if tracked else None)

    # scans with truth: the nearest truth message in time (the earlier one on a tie)
    j = np.searchsorted(truth_t, scan_t)
    lo, hi = np.clip(j - 1, 0, len(truth_t) - 1), np.clip(j, 0, len(truth_t) - 1)
    idx = np.where(np.abs(scan_t - truth_t[lo]) <= np.abs(truth_t[hi] - scan_t), lo, hi)
    scored = np.flatnonzero(np.abs(scan_t - truth_t[idx]) <= round(tolerance * 1e9))
    one_leg = 0
    true_xy: list[np.ndarray] = []
    true_ids: list[list | None] = []
    for k in scored:
        t = truth[int(idx[k])]
        xy = t.positions
        if t.frame_id != "base_link":
            xy = _to_base(xy, config)
        ids = t.ids
        if truth_kind == "legs":
            xy, singles = pair_legs(xy, leg_pair_max)
            one_leg += singles
            ids = None
        true_xy.append(xy)
        true_ids.append(ids)
    if any(i is None for i in true_ids):
        named = assign_truth_ids(true_xy)
        true_ids = [i if i is not None else n for i, n in zip(true_ids, named)]
    mot = ClearMot(threshold)
    for xy, ids, k in zip(true_xy, true_ids, scored):
        p = person[int(k)]
        mot.update(xy, ids, np.zeros((0, 2)) if p is None else p[None, :], [] if p is None else [track_id[int(k)]])
    if not any(p is not None for p in person):
        warnings.append("the tracker never started a track: are the region of interest and the start region "
                        "(user_x, user_y, user_start_radius) where the person is?")
    near_scores = proximity_scores(true_xy, [person[int(k)] for k in scored], near)
    return {
        "bag": str(path), "scan_topic": scan_topic, "truth_topic": truth_topic, "truth_type": truth_type,
        "truth_kind": truth_kind, "scan_frame": scan_frame, "truth_frames": truth_frames,
        "clock": "header stamps" if use_header else "bag record times", "tolerance_s": tolerance,
        "scans": len(scans), "truth_messages": len(truth), "scored_scans": int(len(scored)),
        "true_persons": int(sum(len(x) for x in true_xy)), "persons_from_one_leg": one_leg if truth_kind == "legs"
        else None, "tracked_scans": int(sum(p is not None for p in person)), "errors": errors,
        "clear_mot": mot.summary(), "near": near_scores, "track_ids": n_ids,
        "restarts": int(sum(tracker.resets.values())), "restart_reasons": dict(tracker.resets),
        "warnings": warnings,
    }


# -- identity on unlabelled recordings (scripts/leg_identity_real.py) ---------------------------------------
def identity_run(bag: Path | str, config: LegTrackerConfig, furniture_after: float = 20.0, jump: float = 0.5
                 ) -> dict:
    """Does a track stay on its person? The tracker over an unlabelled bag of people (``/scan``), with:

    tracked scans, track starts and restarts by reason, median track length; **scans on furniture** (tracked
    scans whose seen legs all stand where leg candidates had stood for ``furniture_after`` [s]: a track held
    by a table leg instead of a person); **jumps** (consecutive scans of one track whose person — midway
    between its legs — moved more than ``jump`` [m]: a track hopping to someone else, or a coasting leg
    reseeded far from where it was predicted). ``_arrays``: per-scan stamps, track ids (-1 LOST), person
    positions and leg candidates, for :func:`plot_identity`.
    """
    tr = LegTracker(config, np.random.default_rng(config.seed))
    furniture = StaticMap(furniture_after)
    stamps, track, centre, cands = [], [], [], []
    tid, last_resets, was_lost = 0, 0, True
    for _, scan in _read_scans(bag):
        e = tr.step(scan)
        det = tr.last_detections
        furniture.update(det.positions, scan.stamp)
        resets = sum(tr.resets.values())
        lost = e.status == TrackStatus.LOST
        if not lost and (was_lost or resets > last_resets):
            tid += 1  # a new track: after LOST, or a restart
        last_resets, was_lost = resets, lost
        seen = [leg.position for leg in (e.left, e.right) if leg.visible]
        # the person: midway between both legs' estimates (a hidden leg's predicted), steadier than the seen
        # legs alone, whose mean shifts by half a step each time one of them is hidden
        c = (e.left.position + e.right.position) / 2 if not lost else np.full(2, np.nan)
        on_furniture = bool(seen) and not lost and bool(furniture.is_static(np.array(seen), scan.stamp).all())
        stamps.append(scan.stamp)
        track.append(-1 if lost else tid)
        centre.append(c)
        cands.append((det.positions.copy(), on_furniture))
    track, centre = np.array(track), np.array(centre)
    same = (track[1:] == track[:-1]) & (track[1:] >= 0)
    step = np.hypot(*(centre[1:] - centre[:-1]).T)
    lengths = np.bincount(track[track >= 0])[1:] if (track >= 0).any() else np.zeros(0, int)
    return {
        "scans": len(track), "tracked": int(np.sum(track >= 0)), "tracks": int(tid),
        "restarts": dict(tr.resets), "median_track_scans": float(np.median(lengths)) if len(lengths) else 0.0,
        "tracks_over_50_scans": int(np.sum(lengths >= 50)),
        "scans_on_furniture": int(sum(f for _, f in cands)),
        "jumps": int(np.sum(same & np.isfinite(step) & (step > jump))),
        "_arrays": (np.array(stamps), track, centre, [p for p, _ in cands]),
    }


def plot_identity(result: dict, path: Path | str, title: str) -> None:
    """x and y of every track over time (one colour per track) over all leg candidates (grey)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    stamps, track, centre, cands = result["_arrays"]
    t = stamps - stamps[0]
    fig, ax = plt.subplots(2, 1, figsize=(13, 7), sharex=True)
    for a in range(2):
        tt = np.concatenate([np.full(len(p), t[k]) for k, p in enumerate(cands)])
        vv = np.concatenate([p[:, a] for p in cands])
        ax[a].plot(tt, vv, ",", color="0.55")
        for k, tid in enumerate(np.unique(track[track >= 0])):
            m = track == tid
            ax[a].plot(t[m], centre[m, a], ".", ms=2.5, color=plt.get_cmap("tab10")(k % 10))
        ax[a].set_ylabel(("x", "y")[a] + " [m] (laser frame)")
    ax[1].set_xlabel("time [s]")
    ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
