"""Multi-subject datasets: one bag per subject plus ``manifest.json``; the default benchmark; the sample bag.

* ``default_dataset(out)``: the benchmark the project trains and tests on: the five subjects of
  ``profiles.DEFAULT_COHORT`` (the paper's Table I bodies, five pathological profiles), 62 s each, i.e.
  about 11,000 LRF frames in all (the size of the paper's data before augmentation).
* ``make_sample_bag(path)``: one minute of one pathological subject with fall-risk episodes, always the
  same bytes for the same code (seed fixed), for the demo and the regression tests.
* ``simulate_dataset(subjects, durations, seed, out)``: anything else (the CLI's ``--subjects`` / ``--profile``).

Seeds: subject i of a dataset with seed K is simulated with seed ``K * 1000 + i``; the manifest records both.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from gaitstab_ros.sim.profiles import HEALTHY, PROFILES, Subject, default_cohort, make_subject, table2_rmse
from gaitstab_ros.sim.session import SensorSetup, SessionSummary, simulate_session

DEFAULT_DURATION = 62.0   # [s] per subject: 5 x 62 s x 35.7 Hz = 11,070 LRF frames
DEFAULT_SEED = 0
SAMPLE_PROFILE = "stumbling"
SAMPLE_DURATION = 60.0
SAMPLE_SEED = 3
# the range of the default dataset's Safe share that tests assert. The paper's data are 73 % Safe; here
# Fall Risk comes from the profiles' events (trips, lurches, freezes) and is rarer: about 90 % Safe since the
# walker's variability was calibrated (docs/simulator.md)
SAFE_SHARE_RANGE = (0.75, 0.95)
MANIFEST = "manifest.json"


def bag_name(subject: Subject) -> str:
    return f"{subject.subject_id}_{subject.profile.name}"


def subject_seed(seed: int, index: int) -> int:
    return int(seed) * 1000 + int(index)


def random_subjects(n: int, profiles: Sequence[str] | None, seed: int) -> list[Subject]:
    """``n`` subjects cycling through ``profiles`` (all pathological ones if None), with random bodies."""
    names = list(profiles) if profiles else [p for p in PROFILES if p != HEALTHY]
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7]))
    out = []
    for i in range(n):
        h = float(np.clip(rng.normal(1.62, 0.09), 1.40, 1.85))
        m = float(np.clip(rng.normal(24.5 * h * h, 8.0), 45.0, 110.0))
        out.append(make_subject(f"S{i + 1}", names[i % len(names)], round(h, 3), round(m, 1)))
    return out


def simulate_dataset(subjects: Sequence[Subject], duration: float, seed: int, out: Path | str,
                     setup: SensorSetup = SensorSetup(),
                     progress: Callable[[float], None] | None = None) -> dict:
    """Simulate every subject into ``out/<id>_<profile>/`` and write ``out/manifest.json``; returns the manifest."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sessions: list[SessionSummary] = []
    n = len(subjects)
    for i, subj in enumerate(subjects):
        def sub_progress(f: float, i=i) -> None:
            if progress is not None:
                progress((i + f) / n)

        s = simulate_session(subj, duration, subject_seed(seed, i), out / bag_name(subj), setup, sub_progress)
        s.bag = bag_name(subj)
        sessions.append(s)
    manifest = make_manifest(sessions, seed, setup)
    (out / MANIFEST).write_text(json.dumps(manifest, indent=2, sort_keys=False) + "\n")
    return manifest


def make_manifest(sessions: Sequence[SessionSummary], seed: int, setup: SensorSetup) -> dict:
    safe = sum(s.label_counts["safe"] for s in sessions)
    frames = sum(s.lrf_frames for s in sessions)
    phases: dict[str, int] = {}
    for s in sessions:
        for k, v in s.phase_counts.items():
            phases[k] = phases.get(k, 0) + v
    subjects = []
    for s in sessions:
        d = s.as_dict()
        d["table2_com_rmse"] = table2_rmse(s.subject["subject_id"]) if s.subject["profile"] != HEALTHY else None
        subjects.append(d)
    from gaitstab_ros.sim.fingerprint import simulator_fingerprint

    return {
        "generator": "gaitstab simulate",
        "simulator_sha256": simulator_fingerprint(),
        "seed": int(seed),
        "subjects": subjects,
        "totals": {
            "lrf_frames": frames,
            "camera_frames": sum(s.camera_frames for s in sessions),
            "duration": sum(s.duration for s in sessions),
            "safe_share": safe / frames if frames else float("nan"),
            "fall_risk_share": 1 - safe / frames if frames else float("nan"),
            "phase_shares": {k: v / frames for k, v in phases.items()} if frames else {},
            "fall_risk_episodes": sum(s.fall_risk_episodes for s in sessions),
        },
        "sensors": setup.as_dict(),
    }


def default_dataset(out: Path | str, seed: int = DEFAULT_SEED, duration: float = DEFAULT_DURATION,
                    setup: SensorSetup = SensorSetup(), progress: Callable[[float], None] | None = None) -> dict:
    """The default benchmark dataset (see the module docstring)."""
    return simulate_dataset(default_cohort(), duration, seed, out, setup, progress)


def sample_subject() -> Subject:
    return make_subject("sample", SAMPLE_PROFILE, 1.64, 70.0)


def make_sample_bag(path: Path | str, setup: SensorSetup = SensorSetup()) -> SessionSummary:
    """The sample bag (about a minute of a stumbling subject with fall-risk episodes), deterministic."""
    return simulate_session(sample_subject(), SAMPLE_DURATION, SAMPLE_SEED, path, setup)
