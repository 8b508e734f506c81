"""What the stability node would publish, frame by frame, from offline per-frame probabilities; and the
alarm's event figures (episodes caught, delay, false alarms, nuisance stops, UNKNOWN share).

``node_states`` mirrors :class:`gaitstab_ros.stability.alarm.FallRiskMonitor` on one session (a test runs
both on the same frames and compares): inside a *valid* run (the window) the first ``warmup_frames - 1``
frames are UNKNOWN; after them the hysteresis steps on every frame; a frame whose CoM is beyond the
prediction horizon (``com_ok`` false) is UNKNOWN, or FALL_RISK with ``alarm_beyond_horizon`` while the alarm
is on. Outside the valid runs every frame is UNKNOWN and the window starts again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitstab_ros.stability.alarm import FALL_RISK, SAFE, UNKNOWN, Hysteresis, MonitorConfig
from gaitstab_ros.gait.margins import episodes
from gaitstab_ros.lab.stability.session_data import valid_runs


def node_states(valid, com_ok, probs, cfg: MonitorConfig, preds=None) -> np.ndarray:
    """(n,) SAFE / FALL_RISK / UNKNOWN. ``probs``: P(Fall Risk) per frame computed over each valid run from
    its start (as the node's window); or ``preds`` (0/1 per frame) for a per-frame classifier (no warm-up,
    no hysteresis)."""
    valid = np.asarray(valid, bool)
    com_ok = np.asarray(com_ok, bool) & valid
    out = np.full(len(valid), UNKNOWN, np.int64)
    for a, b in valid_runs(valid, 1):
        if preds is not None:
            alarm = np.asarray(preds[a:b]).astype(bool)
        else:
            h = Hysteresis.from_config(cfg)
            alarm = np.zeros(b - a, bool)
            for k, p in enumerate(np.asarray(probs[a:b], float)):
                if k + 1 >= cfg.warmup_frames:
                    alarm[k] = h.step(p)
        state = np.where(alarm, FALL_RISK, SAFE)
        if preds is None:
            state[:max(cfg.warmup_frames - 1, 0)] = UNKNOWN
        ok = com_ok[a:b]
        beyond = np.where(alarm & cfg.alarm_beyond_horizon, FALL_RISK, UNKNOWN)
        out[a:b] = np.where(ok, state, np.where(state == UNKNOWN, UNKNOWN, beyond))
    return out


def merge_close(runs: list[tuple[int, int]], gap: int) -> list[tuple[int, int]]:
    """``[a, b)`` runs (sorted, disjoint) with fewer than ``gap`` frames between them merged into one."""
    out: list[tuple[int, int]] = []
    for a, b in runs:
        if out and a - out[-1][1] < gap:
            out[-1] = (out[-1][0], b)
        else:
            out.append((a, b))
    return out


@dataclass
class EventCounts:
    """Event figures summed over sessions (rates from the sums)."""

    episodes: int = 0  # ground-truth Fall Risk episodes (maximal runs of Fall Risk frames)
    alarmed: int = 0  # episodes with a FALL_RISK frame in [onset, end + tolerance)
    delays: list = None  # [s] onset -> first FALL_RISK, per alarmed episode
    # bouts: episodes less than the tolerance apart merged (a trip or a freeze gives one episode per step)
    bouts: int = 0
    bouts_alarmed: int = 0  # bouts with a FALL_RISK frame in [first onset, last end + tolerance)
    false_alarms: int = 0  # FALL_RISK stretches overlapping no episode (± tolerance)
    nuisance_stops: int = 0  # non-SAFE stretches (UNKNOWN or FALL_RISK) starting in Safe walking, away from episodes
    safe_frames: int = 0
    safe_unknown_frames: int = 0
    safe_minutes: float = 0.0

    def __post_init__(self):
        self.delays = [] if self.delays is None else self.delays

    def add(self, labels, states, dt: float, tolerance_s: float = 0.5) -> "EventCounts":
        y = np.asarray(labels).astype(int)
        st = np.asarray(states)
        tol = int(round(tolerance_s / dt))
        alarm = st == FALL_RISK
        near = np.zeros(len(y), bool)  # frames within the tolerance of an episode
        for a, b in episodes(y):
            self.episodes += 1
            near[max(a - tol, 0):min(b + tol, len(y))] = True
            hit = np.flatnonzero(alarm[a:min(b + tol, len(y))])
            if hit.size:
                self.alarmed += 1
                self.delays.append(float(hit[0] * dt))
        for a, b in merge_close(episodes(y), tol):
            self.bouts += 1
            self.bouts_alarmed += int(alarm[a:min(b + tol, len(y))].any())
        for a, b in episodes(alarm.astype(int)):
            if not near[a:b].any():
                self.false_alarms += 1
        for a, b in episodes((st != SAFE).astype(int)):
            if a > 0 and y[a] == 0 and not near[a]:  # a stretch from start-up is the start, not a stop
                self.nuisance_stops += 1
        safe = y == 0
        self.safe_frames += int(safe.sum())
        self.safe_unknown_frames += int((st[safe] == UNKNOWN).sum())
        self.safe_minutes += float(safe.sum() * dt / 60.0)
        return self

    def summary(self) -> dict:
        per_min = (lambda k: k / self.safe_minutes) if self.safe_minutes > 0 else (lambda k: float("nan"))
        return {"episodes": self.episodes, "episodes_alarmed": self.alarmed,
                "episode_recall": self.alarmed / self.episodes if self.episodes else float("nan"),
                "bouts": self.bouts, "bouts_alarmed": self.bouts_alarmed,
                "bout_recall": self.bouts_alarmed / self.bouts if self.bouts else float("nan"),
                "mean_delay_s": float(np.mean(self.delays)) if self.delays else float("nan"),
                "false_alarms_per_min": per_min(self.false_alarms),
                "nuisance_stops_per_min": per_min(self.nuisance_stops),
                "unknown_share_of_safe": self.safe_unknown_frames / self.safe_frames if self.safe_frames else float("nan"),
                "safe_minutes": self.safe_minutes}
