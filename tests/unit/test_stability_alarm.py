"""The fall-risk monitor: never SAFE on stale or missing input; warm-up, hysteresis, resets."""

import math

import numpy as np
import pytest

from gaitstab_ros.stability.alarm import (FALL_RISK, REASON_CLOCK_AHEAD, REASON_COM_STALE, REASON_LEGS_STALE, REASON_MODEL_ERROR,
                                          REASON_WARMING_UP, SAFE, UNKNOWN, ComSample, FallRiskMonitor,
                                          GaitSample, MonitorConfig)

DT = 0.025
NS = 1_000_000_000


def ns(t):
    return int(round(t * NS))


class ScriptedPredictor:
    """Returns the probabilities of a script, one per step; counts frames like the real ones."""

    def __init__(self, probs, window=100):
        self.probs = list(probs)
        self.i = 0
        self.n = 0
        self.window = window

    @property
    def frames(self):
        return min(self.n, self.window)

    def reset(self):
        self.n = 0

    def step(self, x):
        assert x.shape == (8,) and np.all(np.isfinite(x))
        p = self.probs[min(self.i, len(self.probs) - 1)]
        self.i += 1
        self.n += 1
        if isinstance(p, Exception):
            raise p
        return p


def gait(t, status=0):
    return GaitSample(ns(t), (-0.5, 0.1), (-0.5, -0.1), 1, status)


def com(t, status=0, age=0.0, session=0):
    return ComSample(ns(t), (-0.45, 0.0), status, age, session)


def run(monitor, n, t0=0.0, com_every=1, gait_status=0):
    out = []
    for k in range(n):
        t = t0 + k * DT
        out += monitor.on_gait(gait(t, gait_status), now=ns(t))
        if k % com_every == 0:
            out += monitor.on_com(com(t), now=ns(t))
    return out


CFG = MonitorConfig(on_threshold=0.6, off_threshold=0.4, min_off_frames=3, warmup_frames=10,
                    max_input_age=0.25, pair_timeout=0.1)


def test_warming_up_then_safe():
    m = FallRiskMonitor(ScriptedPredictor([0.1] * 100), CFG)
    d = run(m, 20)
    assert len(d) == 20 and [x.stamp for x in d] == [ns(k * DT) for k in range(20)]
    assert all(x.state == UNKNOWN and x.reasons == REASON_WARMING_UP for x in d[:9])
    assert all(x.state == SAFE and x.reasons == 0 for x in d[9:])
    assert d[-1].frames_in_window == 20


def test_hysteresis_holds_the_alarm():
    probs = [0.1] * 10 + [0.7] + [0.5, 0.3, 0.5, 0.3, 0.3, 0.3] + [0.1] * 5
    m = FallRiskMonitor(ScriptedPredictor(probs), CFG)
    states = [x.state for x in run(m, len(probs))][10:]
    # on at 0.7; 0.5 keeps it; 0.3, then 0.5 restarts the count; three 0.3 in a row turn it off
    assert states[:6] == [FALL_RISK] * 6
    assert states[6:] == [SAFE] * (len(states) - 6)


def test_unknown_when_com_stops():
    m = FallRiskMonitor(ScriptedPredictor([0.1] * 1000), CFG)
    run(m, 20)
    out = []
    for k in range(20, 40):  # gait continues, CoM silent
        out += m.on_gait(gait(k * DT), now=ns(k * DT))
    assert out, "gait frames without CoM must still be decided"
    assert all(d.state == UNKNOWN and d.reasons & REASON_COM_STALE for d in out)
    first_unknown = out[0].stamp
    assert first_unknown <= ns(20 * DT + CFG.max_input_age)


def test_stale_status_and_lost_legs_are_unknown():
    m = FallRiskMonitor(ScriptedPredictor([0.1] * 1000), CFG)
    run(m, 20)
    d = m.on_gait(gait(0.6, status=2), now=ns(0.6)) + m.on_com(com(0.6), now=ns(0.6))
    assert d[-1].state == UNKNOWN and d[-1].reasons & REASON_LEGS_STALE
    # after lost legs the window restarts: warming up again
    d = m.on_gait(gait(0.625), now=ns(0.625)) + m.on_com(com(0.625), now=ns(0.625))
    assert d[-1].reasons == REASON_WARMING_UP
    run(m, 20, t0=0.65)
    # a CoM beyond the prediction horizon is UNKNOWN but keeps the window (the CoM age is a feature)
    n = m.predictor.frames
    d = m.on_gait(gait(1.2), now=ns(1.2)) + m.on_com(com(1.2, status=1), now=ns(1.2))
    assert d[-1].state == UNKNOWN and d[-1].reasons == REASON_COM_STALE and d[-1].frames_in_window == n + 1
    assert np.isfinite(d[-1].probability)
    d = m.on_gait(gait(1.225), now=ns(1.225)) + m.on_com(com(1.225), now=ns(1.225))
    assert d[-1].state == SAFE


def test_old_inputs_on_node_clock_are_stale():
    m = FallRiskMonitor(ScriptedPredictor([0.1] * 1000), CFG)
    run(m, 20)
    late = 0.5 + 1.0
    d = m.on_gait(gait(0.5), now=ns(late)) + m.on_com(com(0.5), now=ns(late))
    assert d[-1].state == UNKNOWN and d[-1].reasons & REASON_LEGS_STALE


def test_heartbeat_when_everything_stops():
    m = FallRiskMonitor(ScriptedPredictor([0.1] * 1000), CFG)
    run(m, 20)
    assert m.heartbeat(now=ns(19 * DT + 0.05)) is None
    hb = m.heartbeat(now=ns(19 * DT + 0.15))  # silent for more than heartbeat_period: said, window kept
    assert hb.state == UNKNOWN and hb.reasons == REASON_LEGS_STALE | REASON_COM_STALE and hb.frames_in_window == 20
    hb = m.heartbeat(now=ns(19 * DT + 1.0))  # older than max_input_age: the window is cleared too
    assert hb.state == UNKNOWN and hb.reasons == REASON_LEGS_STALE | REASON_COM_STALE
    assert math.isnan(hb.probability) and hb.frames_in_window == 0


def test_model_error_is_unknown():
    m = FallRiskMonitor(ScriptedPredictor([0.1] * 15 + [RuntimeError("boom")] + [0.1] * 10), CFG)
    d = run(m, 17)
    assert d[15].state == UNKNOWN and d[15].reasons == REASON_MODEL_ERROR
    assert d[16].reasons == REASON_WARMING_UP
    m2 = FallRiskMonitor(ScriptedPredictor([float("nan")] * 5), CFG)
    assert run(m2, 1)[0].reasons == REASON_MODEL_ERROR


def test_time_going_backwards_resets():
    m = FallRiskMonitor(ScriptedPredictor([0.1] * 1000), CFG)
    run(m, 20, t0=100.0)
    d = run(m, 3, t0=5.0)
    assert m.counters["resets"] == 1
    assert [x.reasons for x in d] == [REASON_WARMING_UP] * 3


def test_com_before_gait_still_pairs():
    m = FallRiskMonitor(ScriptedPredictor([0.1] * 100), CFG)
    out = []
    for k in range(15):
        t = k * DT
        out += m.on_com(com(t), now=ns(t))
        out += m.on_gait(gait(t), now=ns(t))
    assert len(out) == 15 and out[-1].state == SAFE


def test_blind_laser_turns_unknown_even_if_the_tracker_coasts():
    m = FallRiskMonitor(ScriptedPredictor([0.1] * 1000), CFG)
    run(m, 20)
    out = []
    for k in range(20, 40):  # the tracker still reports PARTIAL, but no leg is seen
        t = k * DT
        g = GaitSample(ns(t), (-0.5, 0.1), (-0.5, -0.1), 1, 1, observed=False)
        out += m.on_gait(g, now=ns(t)) + m.on_com(com(t), now=ns(t))
    limit = int(CFG.max_input_age / DT) + 1
    assert all(d.state == SAFE for d in out[: limit - 1])
    assert all(d.state == UNKNOWN and d.reasons & REASON_LEGS_STALE for d in out[limit:])


def test_com_gap_within_the_horizon_neither_clears_nor_warms_up():
    m = FallRiskMonitor(ScriptedPredictor([0.1] * 1000), CFG)
    run(m, 20)
    out = []
    for k in range(20, 36):  # 0.4 s without a camera detection: the UKF predicts (status OK, age grows)
        t = k * DT
        out += m.on_gait(gait(t), now=ns(t)) + m.on_com(com(t, age=(k - 19) * DT), now=ns(t))
    assert all(d.state == SAFE and d.reasons == 0 for d in out)
    assert out[-1].frames_in_window == 36


def test_com_beyond_the_horizon_is_unknown_or_an_alarm_never_safe():
    for beyond_alarm in (False, True):
        cfg = MonitorConfig(**{**CFG.__dict__, "max_com_age": 0.3, "alarm_beyond_horizon": beyond_alarm})
        m = FallRiskMonitor(ScriptedPredictor([0.1] * 20 + [0.1] * 5 + [0.9] * 5), cfg)
        run(m, 20)
        out = []
        for k in range(20, 30):
            t = k * DT
            out += m.on_gait(gait(t), now=ns(t)) + m.on_com(com(t, age=0.5), now=ns(t))
        assert all(d.state == UNKNOWN and d.reasons == REASON_COM_STALE for d in out[:5])
        assert all(d.state == (FALL_RISK if beyond_alarm else UNKNOWN) for d in out[5:])
        assert all(d.state != SAFE for d in out)


def test_stamps_ahead_of_the_clock_are_unknown_and_do_not_hold_off_the_heartbeat():
    m = FallRiskMonitor(ScriptedPredictor([0.1] * 1000), CFG)
    run(m, 20)
    now0 = ns(19 * DT)
    out = []
    for k in range(30):  # a sender whose clock is 5 s ahead keeps publishing
        t = 19 * DT + 5.0 + k * DT
        now = now0 + ns(k * DT)
        out += m.on_gait(gait(t), now=now) + m.on_com(com(t), now=now)
    assert out and all(d.state == UNKNOWN and d.reasons & REASON_CLOCK_AHEAD for d in out)
    assert m.counters["clock_ahead"] == 30
    # the in-time inputs stopped at now0: the heartbeat says so (future stamps are no sign of life)
    hb = m.heartbeat(now=now0 + ns(29 * DT) + ns(CFG.heartbeat_period))
    assert hb is not None and hb.state == UNKNOWN and hb.reasons & REASON_LEGS_STALE


def test_a_restarted_input_node_clears_the_window():
    for side in ("gait", "com"):
        m = FallRiskMonitor(ScriptedPredictor([0.1] * 1000), CFG)
        out = []
        for k in range(40):
            t = k * DT
            session = 7 if k < 20 else 8  # the node restarted at frame 20 with a new session id
            g = GaitSample(ns(t), (-0.5, 0.1), (-0.5, -0.1), 1, 0, True, session if side == "gait" else 1)
            c = com(t, session=session if side == "com" else 1)
            out += m.on_gait(g, now=ns(t)) + m.on_com(c, now=ns(t))
        assert out[19].state == SAFE
        assert all(d.reasons == REASON_WARMING_UP for d in out[20:29]) and out[29].state == SAFE
        assert m.counters["restarts_seen"] == 1


def test_heartbeat_keeps_every_silence_inside_the_period():
    cfg = MonitorConfig(**{**CFG.__dict__, "heartbeat_period": 0.1})
    m = FallRiskMonitor(ScriptedPredictor([0.1] * 1000), cfg)
    run(m, 20)
    last_out = ns(19 * DT)
    times = []
    check = ns(0.1 / 4)
    now = last_out
    while now < last_out + ns(2.0):  # the node's timer: four checks per heartbeat period
        now += check
        hb = m.heartbeat(now)
        if hb is not None:
            times.append(now)
    gaps = np.diff([last_out] + times) / NS
    assert len(times) >= 15 and gaps.max() <= 0.1 + 0.1 / 4 + 1e-9
    # a frame every 28 ms (the laser) never triggers it
    m2 = FallRiskMonitor(ScriptedPredictor([0.1] * 1000), cfg)
    for k in range(100):
        t = k * 0.028
        m2.on_gait(gait(t), now=ns(t))
        m2.on_com(com(t), now=ns(t))
        assert m2.heartbeat(ns(t + 0.02)) is None


def test_debounce_ignores_one_frame_spikes():
    from gaitstab_ros.stability.alarm import Hysteresis

    h = Hysteresis(0.5, 0.4, 3, min_on_frames=2)
    assert [h.step(p) for p in [0.6, 0.1, 0.6, 0.6, 0.45, 0.3, 0.3, 0.3]] == [False, False, False, True, True,
                                                                            True, True, False]


def test_evidence_adds_up_moderate_peaks_of_several_steps_but_not_one():
    from gaitstab_ros.stability.alarm import Hysteresis

    # a freeze: steps of 4 frames at P = 0.6, 7 frames at 0.2 between them; on_threshold 0.75 is never reached
    step = [0.6] * 4 + [0.2] * 7
    plain = Hysteresis(0.75, 0.35, 16)
    cusum = Hysteresis(0.75, 0.35, 16, evidence_level=0.3, evidence_threshold=8.0)
    assert not any(plain.step(p) for p in step * 6)
    got = [cusum.step(p) for p in step * 6]
    # per step: 4 x (logit 0.6 - logit 0.3) = +5.0, then 7 x (logit 0.2 - logit 0.3) = -3.4: +1.6 net, so
    # the evidence passes 8 within the fourth step (1.6 * 3 + 5.0 = 9.8 >= 8 at its third frame)
    first = got.index(True)
    assert 3 * 11 <= first < 4 * 11 and all(got[first:])  # then held by the off-rule (0.2 < 0.35 only 7 frames)
    # one peak alone never reaches it, and the evidence never goes below zero
    one = Hysteresis(0.75, 0.35, 16, evidence_level=0.3, evidence_threshold=8.0)
    assert not any(one.step(p) for p in step + [0.05] * 200) and one.evidence == 0.0
    # turning on clears the evidence, and the off-rule is the plain one: 16 frames below off_threshold
    assert cusum.evidence == 0.0
    cusum_off = [cusum.step(0.05) for _ in range(16)]
    assert cusum_off == [True] * 8 + [False] * 8 and cusum.evidence == 0.0  # 7 of the 16 were the last step's
    # evidence_threshold 0 is the plain rule exactly
    rng = np.random.default_rng(4)
    ps = rng.random(500)
    a, b = Hysteresis(0.6, 0.4, 5, 2), Hysteresis(0.6, 0.4, 5, 2, evidence_level=0.3, evidence_threshold=0.0)
    assert [a.step(p) for p in ps] == [b.step(p) for p in ps]


def test_reconfigure_takes_the_evidence_rule_while_running():
    freeze = ([0.6] * 4 + [0.2] * 7) * 12
    cfg = CFG.replace(on_threshold=0.75, off_threshold=0.35, min_off_frames=16)
    m = FallRiskMonitor(ScriptedPredictor([0.1] * 10 + freeze * 2), cfg)
    d = run(m, 10 + len(freeze))
    assert not any(x.state == FALL_RISK for x in d)  # a threshold the freeze never reaches
    m.reconfigure(cfg.replace(evidence_level=0.3, evidence_threshold=8.0))
    d = run(m, len(freeze), t0=(10 + len(freeze)) * DT)
    states = [x.state for x in d]
    assert FALL_RISK in states and states.index(FALL_RISK) < 4 * 11


def test_a_decision_for_an_old_frame_is_never_safe_whatever_the_backlog():
    """The node's path under load: each frame waits a backlog before its callback (the age check at decide time),
    then inference and the other decisions of the callback take more time before it is published; at_publish
    with the clock at publishing turns every SAFE older than max_input_age into UNKNOWN | LEGS_STALE."""
    rng = np.random.default_rng(16)
    probs = list(rng.choice([0.1, 0.1, 0.1, 0.9], size=3000))
    m = FallRiskMonitor(ScriptedPredictor(probs), CFG)
    max_age = ns(CFG.max_input_age)
    published = []  # (age at publish [ns], decision)
    now = 0
    for k in range(3000):
        t = k * DT
        backlog = ns(rng.choice([0.0, 0.01, 0.2, 0.24, 0.26]))  # the wait before the callback
        now = max(now, ns(t) + backlog)
        decisions = m.on_gait(gait(t), now=now) + m.on_com(com(t), now=now)
        for d in decisions:
            now += ns(rng.choice([0.0005, 0.005, 0.03]))  # inference, conversion, the publisher
            published.append((now - d.stamp, m.at_publish(d, now)))
    old = [d for age, d in published if age > max_age]
    fresh = [d for age, d in published if age <= max_age]
    assert len(old) > 300 and len(fresh) > 300
    assert not any(d.state == SAFE for d in old)
    assert any(d.state == SAFE for d in fresh) and any(d.state == FALL_RISK for d in old)
    stale = [d for d in old if d.reasons == REASON_LEGS_STALE]
    assert stale and all(d.state == UNKNOWN for d in stale)
    assert m.counters["stale_at_publish"] > 0  # some were SAFE when decided, and only publishing made them old


def test_at_publish_changes_only_a_safe_that_has_grown_old():
    m = FallRiskMonitor(ScriptedPredictor([0.1] * 100), CFG)
    d = run(m, 20)[-1]
    assert d.state == SAFE
    assert m.at_publish(d, d.stamp + ns(CFG.max_input_age)) is d  # exactly max_input_age: still fresh
    late = m.at_publish(d, d.stamp + ns(CFG.max_input_age) + 1)
    assert late.state == UNKNOWN and late.reasons == REASON_LEGS_STALE
    assert late.stamp == d.stamp and late.probability == d.probability and late.frames_in_window == 20
    assert m.counters["stale_at_publish"] == 1
    warm = run(FallRiskMonitor(ScriptedPredictor([0.1] * 100), CFG), 3)[-1]
    assert m.at_publish(warm, warm.stamp + ns(10.0)) is warm  # UNKNOWN stays as it is
    # the window is kept: the next fresh frame is SAFE again, not warming up
    nxt = m.on_gait(gait(20 * DT), now=ns(20 * DT)) + m.on_com(com(20 * DT), now=ns(20 * DT))
    assert nxt[-1].state == SAFE and nxt[-1].frames_in_window == 21
