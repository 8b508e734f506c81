"""Book-keeping of a replay: messages in/out per topic, per-output latency, lockstep timeouts, and every input
left without the outputs (or the acknowledgement) the contract expects of it."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Timeout:
    """A lockstep wait that ended (the graph silent for the contract's ``timeout``) before the expected
    outputs arrived."""

    input_topic: str
    stamp_ns: int
    missing: dict[str, int]  # output topic -> messages still missing


@dataclass
class ReplayStats:
    messages_in: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    messages_out: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    latencies_s: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    timeouts: list[Timeout] = field(default_factory=list)
    # inputs still without (all of) their outputs when the replay ended, one entry per input message: the
    # truth of the run, in lockstep and realtime alike (a timed-out input whose outputs came late is not here)
    unanswered: list[Timeout] = field(default_factory=list)
    # outputs beyond what the inputs with their stamp expect (e.g. the predictor's heartbeats in a bag gap)
    unexpected_out: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    # lockstep: inputs with an ``ack`` topic whose acknowledgement never came, one entry per input message
    # (missing: {ack topic: 1}); like ``unanswered``, a timed-out one acknowledged late is not here
    unacknowledged: list[Timeout] = field(default_factory=list)
    # lockstep: acknowledgements that no published input was owed, by the input they name (frame_id)
    unexpected_acks: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    # lockstep: inputs published while a subscriber the graph had on their topic was not matched (lost for it)
    undelivered: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    wall_s: float = 0.0
    bag_s: float = 0.0
    # re-sends of a driving input while the graph (or a node of it that was restarted) had answered nothing yet,
    # and of unacknowledged inputs while their topic had no acknowledgement yet
    first_message_retries: int = 0

    @property
    def failed(self) -> bool:
        """Whether the run lost anything: a lockstep timeout, an input without its outputs or its
        acknowledgement, an input that a subscriber of the graph cannot have received."""
        return bool(self.timeouts or self.unanswered or self.unacknowledged or self.undelivered)

    def latency_summary(self) -> dict[str, dict[str, float]]:
        out = {}
        for topic, values in sorted(self.latencies_s.items()):
            a = np.asarray(values) * 1e3
            out[topic] = {
                "n": int(a.size),
                "p50_ms": float(np.percentile(a, 50)),
                "p90_ms": float(np.percentile(a, 90)),
                "p99_ms": float(np.percentile(a, 99)),
                "max_ms": float(a.max()),
            }
        return out

    def to_dict(self, mode: str) -> dict:
        def examples(items: list[Timeout]) -> list[dict]:
            return [{"input": t.input_topic, "stamp_ns": t.stamp_ns, "missing": t.missing} for t in items[:20]]

        return {
            "mode": mode,
            "messages_in": dict(sorted(self.messages_in.items())),
            "messages_out": dict(sorted(self.messages_out.items())),
            "latency": self.latency_summary(),
            "timeouts": len(self.timeouts),
            "timeout_examples": examples(self.timeouts),
            "inputs_without_outputs": len(self.unanswered),
            "inputs_without_outputs_examples": examples(self.unanswered),
            "unexpected_outputs": dict(sorted(self.unexpected_out.items())),
            "inputs_not_acknowledged": len(self.unacknowledged),
            "inputs_not_acknowledged_examples": examples(self.unacknowledged),
            "unexpected_acks": dict(sorted(self.unexpected_acks.items())),
            "undelivered_inputs": dict(sorted(self.undelivered.items())),
            "first_message_retries": self.first_message_retries,
            "wall_s": round(self.wall_s, 3),
            "bag_s": round(self.bag_s, 3),
            "realtime_factor": round(self.bag_s / self.wall_s, 2) if self.wall_s > 0 else None,
        }

    def format(self, mode: str) -> str:
        lines = [f"replay ({mode}): {self.bag_s:.2f} s of bag in {self.wall_s:.2f} s wall"]
        lines.append("  in:")
        for t, n in sorted(self.messages_in.items()):
            lines.append(f"    {t:<34} {n:>7}")
        lines.append("  out:")
        lat = self.latency_summary()
        for t, n in sorted(self.messages_out.items()):
            extra = ""
            if t in lat:
                s = lat[t]
                extra = f"   latency p50 {s['p50_ms']:.2f} ms  p90 {s['p90_ms']:.2f} ms  p99 {s['p99_ms']:.2f} ms  max {s['max_ms']:.2f} ms"
            lines.append(f"    {t:<34} {n:>7}{extra}")
        lines.append(f"  lockstep timeouts: {len(self.timeouts)}"
                     + (f" (an input re-sent {self.first_message_retries}x while the graph came up)"
                        if self.first_message_retries else ""))
        for t in self.timeouts[:5]:
            lines.append(f"    {t.input_topic} stamp {t.stamp_ns}: missing {t.missing}")
        for what, items in (("without their outputs", self.unanswered), ("not acknowledged", self.unacknowledged)):
            lines.append(f"  inputs {what}: {len(items)}")
            for t in items[:5]:
                lines.append(f"    {t.input_topic} stamp {t.stamp_ns}: missing {t.missing}")
        if self.undelivered:
            lines.append("  inputs published while a subscriber of the graph was not matched: "
                         + ", ".join(f"{n} {t}" for t, n in sorted(self.undelivered.items())))
        if self.unexpected_out:
            lines.append("  outputs no input asked for (not an error): "
                         + ", ".join(f"{n} {t}" for t, n in sorted(self.unexpected_out.items())))
        if self.unexpected_acks:
            lines.append("  acknowledgements no input was owed (not an error), by the input they name: "
                         + ", ".join(f"{n} {t}" for t, n in sorted(self.unexpected_acks.items())))
        return "\n".join(lines)
