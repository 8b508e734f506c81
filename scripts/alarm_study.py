#!/usr/bin/env python3
"""Alarm study (issue 14): does the evidence-accumulating on-rule catch the bouts that the threshold misses?

A freeze gives a Fall Risk episode at each of several steps, with moderate probabilities at each (0.5-0.6
where the on-threshold chosen without it is 0.75). ``stability.alarm.Hysteresis`` with ``evidence_threshold`` > 0
also turns on once a CUSUM of the log-odds above ``evidence_level`` reaches it: several moderate peaks add up;
one does not.

Both rules, "plain" (the evidence rule off) and "evidence" (``ALARM_GRID["evidence"]``), are tuned per fold on the
validation split by ``experiments.tune_alarm`` and scored on the test subject. The networks are not retrained: their
per-frame probabilities come from ``gaitstab experiments --save-probs DIR`` (the same folds; a check compares
the plain rule's pooled figures with that run's JSON). ``--heldout`` also scores the shipped model on the
held-out seed, with the alarm tuned on the shipped model's validation split.

Usage:
  .venv/bin/python scripts/alarm_study.py --probs out/i14ev/probs --json out/i14ev/study.json \\
      [--check out/i14ev/experiments_baselines.json] [--heldout]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gaitstab_ros.lab.stability import experiments as ex  # noqa: E402
from gaitstab_ros.lab.stability.dataset import load_dataset  # noqa: E402
from gaitstab_ros.lab.stability.decisions import EventCounts, node_states  # noqa: E402

def events_on(sessions, probs, cfg) -> dict:
    ev = EventCounts()
    for s, p in zip(sessions, probs):
        ev.add(s.labels, node_states(s.valid, s.com_ok, p, cfg), s.dt)
    return ev.summary()


KEEP = ("episodes", "episodes_alarmed", "bouts", "bouts_alarmed", "mean_delay_s", "false_alarms_per_min",
        "nuisance_stops_per_min", "unknown_share_of_safe", "safe_minutes")


def study_split(name, val, val_probs, test, test_probs, base, grids) -> dict:
    out = {}
    for label, grid in grids.items():
        t0 = time.monotonic()
        cfg, e_val = ex.tune_alarm(val, val_probs, base, evidence=grid)
        e = events_on(test, test_probs, cfg)
        out[label] = {"alarm": {k: getattr(cfg, k) for k in ex.ALARM_KEYS},
                      "validation": {k: e_val[k] for k in KEEP}, "test": {k: e[k] for k in KEEP}}
        print(f"{name} {label}: alarm {out[label]['alarm']}; validation {e_val['episodes_alarmed']}/"
              f"{e_val['episodes']}; test {e['episodes_alarmed']}/{e['episodes']} episodes, "
              f"{e['bouts_alarmed']}/{e['bouts']} bouts, {e['false_alarms_per_min']:.2f} false alarms/min "
              f"({time.monotonic() - t0:.0f} s)", flush=True)
    return out


def pooled(per: dict, label: str) -> dict:
    f = [v[label]["test"] for v in per.values()]
    safe = sum(v["safe_minutes"] for v in f)
    eps, al = sum(v["episodes"] for v in f), sum(v["episodes_alarmed"] for v in f)
    delays = [v["mean_delay_s"] for v in f for _ in range(v["episodes_alarmed"]) if np.isfinite(v["mean_delay_s"])]
    return {"episodes": eps, "episodes_alarmed": al, "bouts": sum(v["bouts"] for v in f),
            "bouts_alarmed": sum(v["bouts_alarmed"] for v in f),
            "mean_delay_s": float(np.mean(delays)) if delays else float("nan"),
            "false_alarms_per_min": sum(v["false_alarms_per_min"] * v["safe_minutes"] for v in f) / safe,
            "nuisance_stops_per_min": sum(v["nuisance_stops_per_min"] * v["safe_minutes"] for v in f) / safe}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--probs", type=Path, default=None,
                    help="gaitstab experiments --save-probs folder (leave-one-subject-out; without it, --heldout only)")
    ap.add_argument("--data", type=Path, default=ROOT / "data" / "default")
    ap.add_argument("--method", default=ex.CHOSEN, choices=list(ex.ARCHITECTURES))
    ap.add_argument("--check", type=Path, default=None, help="that run's JSON: the plain rule must reproduce it")
    ap.add_argument("--heldout", action="store_true", help="also the shipped model on the held-out seed 300")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    cfg = ex.ExperimentConfig()
    grids = {"plain": ((0.5, 0.0),), "evidence": ex.ALARM_GRID["evidence"]}
    res = {"method": args.method}
    if args.probs is not None:
        folds = ex.make_folds(load_dataset(args.data), cfg)
        model_cfg = ex.ARCHITECTURES[args.method]
        per = {}
        for f in folds:
            z = np.load(ex.probs_file(args.probs, model_cfg, cfg.window, f.test_subject))
            per[f.test_subject] = study_split(f.test_subject, f.val, [z[f"val{i}"] for i in range(len(f.val))],
                                              f.test, [z[f"test{i}"] for i in range(len(f.test))], cfg.monitor, grids)
        res["loso"] = {"per_subject": per, "pooled": {g: pooled(per, g) for g in grids}}
        for g in grids:
            print(f"LOSO pooled, {g}: {res['loso']['pooled'][g]}")
    if args.check and "loso" in res:
        want = json.loads(args.check.read_text())["tables"]["baselines"]
        name = "FC1+FC2+LSTM" if args.method == ex.CHOSEN else "LSTM"
        w, got = want[name]["events"], res["loso"]["pooled"]["plain"]
        same = all(w[k] == got[k] for k in ("episodes_alarmed", "bouts_alarmed")) and abs(
            w["false_alarms_per_min"] - got["false_alarms_per_min"]) < 1e-9
        print(f"check against {args.check}: {'the same' if same else 'DIFFERENT'}")
        res["check_same"] = same
    if args.heldout:
        from gaitstab_ros.lab.stability.shipping import check_trained_on
        from gaitstab_ros.stability.artifact import load_bundle

        card = ROOT / "models" / "stability_fc_lstm.json"
        bundle = load_bundle(card)
        train = [s for d in ("default", "cohort-seed100", "cohort-seed200", "healthy-seed400")
                 for s in load_dataset(ROOT / "data" / d)]
        sp = ex.split_for_training(train, cfg, np.random.default_rng(cfg.seed))
        check_trained_on(bundle, sp, card)
        test = [ex.variant(s, cfg) for s in load_dataset(ROOT / "data" / "cohort-seed300")]
        vp = ex._predict_sessions(bundle.model, bundle.standardizer, sp.val, bundle.window)
        tp = ex._predict_sessions(bundle.model, bundle.standardizer, test, bundle.window)
        res["heldout"] = study_split("held-out", sp.val, vp, test, tp, cfg.monitor, grids)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(res, indent=1, default=float) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
