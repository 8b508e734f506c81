"""The offline emulation of the node (decisions.node_states) equals the real monitor frame by frame, and the
event figures count what they say."""

import numpy as np
import pytest

from gaitstab_ros.stability.alarm import (FALL_RISK, SAFE, UNKNOWN, ComSample, FallRiskMonitor, GaitSample,
                                          MonitorConfig)
from gaitstab_ros.lab.stability.decisions import EventCounts, node_states

DT = 0.028


class IndexedPredictor:
    """P(Fall Risk) of global frame i (the offline probabilities), with the window count of a real one."""

    def __init__(self, probs):
        self.probs, self.i, self.n = probs, 0, 0

    @property
    def frames(self):
        return min(self.n, 100)

    def reset(self):
        self.n = 0

    def step(self, x):
        self.n += 1
        return float(self.probs[self.i])


@pytest.mark.parametrize("evidence", [0.0, 3.0])
@pytest.mark.parametrize("beyond", [False, True])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_node_states_equal_the_monitor(seed, beyond, evidence):
    rng = np.random.default_rng(seed)
    n = 1500
    legs_ok = np.ones(n, bool)
    for a in rng.integers(0, n, 6):  # legs lost now and then
        legs_ok[a:a + rng.integers(1, 30)] = False
    age = np.zeros(n)
    for a in rng.integers(0, n, 15):  # camera gaps of up to 1.5 s
        length = int(rng.integers(1, 55))
        age[a:a + length] = np.arange(1, len(age[a:a + length]) + 1) * DT
    probs = np.clip(np.convolve(rng.random(n), np.ones(15) / 15, "same") * 1.6 - 0.3, 0, 1)
    cfg = MonitorConfig(on_threshold=0.55, off_threshold=0.4, min_off_frames=6, warmup_frames=40,
                        max_com_age=0.5, alarm_beyond_horizon=beyond, evidence_level=0.35,
                        evidence_threshold=evidence)
    m = FallRiskMonitor(IndexedPredictor(probs), cfg)
    got = []
    for i in range(n):
        t = int(round(i * DT * 1e9))
        m.predictor.i = i
        g = GaitSample(t, (-0.5, 0.1), (-0.5, -0.1), 1, 0 if legs_ok[i] else 2)
        c = ComSample(t, (-0.4, 0.0), 0 if age[i] <= 0.5 else 1, float(age[i]))
        d = m.on_gait(g, now=t) + m.on_com(c, now=t)
        assert len(d) == 1
        got.append(d[0].state)
    # offline: the same frames; a valid run restarts the window where the legs came back
    want = node_states(legs_ok, age <= 0.5, probs, cfg)
    np.testing.assert_array_equal(np.array(got), want)
    assert (want == FALL_RISK).any() and (want == SAFE).any() and (want == UNKNOWN).any()


def test_event_counts():
    y = np.zeros(400, int)
    y[100:120] = 1  # one episode
    y[300:310] = 1  # another, missed
    st = np.full(400, SAFE)
    st[:40] = UNKNOWN  # start-up warm-up: not a stop
    st[105:130] = FALL_RISK  # alarm 5 frames after onset
    st[200:210] = FALL_RISK  # false alarm
    st[250:260] = UNKNOWN  # nuisance stop in Safe walking
    ev = EventCounts().add(y, st, 0.02).summary()
    assert ev["episodes"] == 2 and ev["episodes_alarmed"] == 1
    assert ev["mean_delay_s"] == pytest.approx(0.1)
    safe_min = 370 * 0.02 / 60
    assert ev["false_alarms_per_min"] == pytest.approx(1 / safe_min)
    assert ev["nuisance_stops_per_min"] == pytest.approx(2 / safe_min)  # the false alarm and the UNKNOWN stretch
    assert ev["unknown_share_of_safe"] == pytest.approx(50 / 370)
    assert ev["bouts"] == 2 and ev["bouts_alarmed"] == 1  # 180 frames apart: two bouts


def test_bouts_merge_the_episodes_of_one_trip():
    # a freeze: five one-step episodes 8 frames apart (under the 0.5-s tolerance), alarmed from the third on;
    # then a lone episode 2 s later, missed
    y = np.zeros(600, int)
    for a in range(100, 160, 12):
        y[a:a + 4] = 1
    y[400:404] = 1
    st = np.full(600, SAFE)
    st[124:170] = FALL_RISK
    ev = EventCounts().add(y, st, 0.02).summary()
    assert ev["episodes"] == 6 and ev["episodes_alarmed"] == 5  # the first two are caught within the tolerance
    assert ev["bouts"] == 2 and ev["bouts_alarmed"] == 1 and ev["bout_recall"] == pytest.approx(0.5)
    st[124:170] = SAFE
    st[165:170] = FALL_RISK  # after the bout's last step, within the tolerance: the bout counts as alarmed
    ev = EventCounts().add(y, st, 0.02).summary()
    assert ev["bouts_alarmed"] == 1 and ev["episodes_alarmed"] == 1  # only the last step is within 0.5 s


def test_tuned_alarm_always_turns_off_again():
    """The validation tuning never picks a latch (an off-threshold of 0 would hold an alarm for ever and
    count every later episode as caught)."""
    from gaitstab_ros.lab.stability.experiments import ALARM_GRID, tune_alarm
    from gaitstab_ros.lab.stability.session_data import SessionData

    rng = np.random.default_rng(0)
    n = 3000
    y = np.zeros(n, int)
    for a in range(200, n, 400):
        y[a:a + 5] = 1
    z = np.zeros
    s = SessionData(subject="S", profile="p", stamps=(np.arange(n) * DT * 1e9).astype(np.int64),
                    features=z((n, 8)), valid=np.ones(n, bool), com_ok=np.ones(n, bool), labels=y,
                    gt_phase=z(n, int), gt_com=z((n, 2)), gt_com_vel=z((n, 2)), gt_legs=z((n, 4)), gt_feet=z((n, 4)),
                    gt_heading=z((n, 2)), gt_margin=z(n), foot_length=0.25, foot_width=0.1, com_height=0.9)
    p = np.clip(0.02 + 0.2 * y + 0.05 * rng.random(n), 0, 1)  # weak evidence: the lowest thresholds win
    cfg, _ = tune_alarm([s], [p], MonitorConfig())
    assert cfg.off_threshold > 0 and cfg.on_threshold >= min(ALARM_GRID["on_threshold"])
