#!/usr/bin/env python3
"""The alarm's ablation (leave-one-subject-out, FC1+FC2+LSTM) and the fresh held-out seed (issue 14).

``ablation``: the issue-13 pipeline (CoM older than 0.2 s breaks the window, no CoM-age feature, plain
cross-entropy, fixed alarm 0.5 / 0.4 / 8); camera gaps kept with the CoM age as a feature (horizon 0.5 s, then
1.0 s, same models); balanced class weights as a variant. The remaining rows (sqrt class weights + prior
correction, then the alarm tuned on validation, and the legs-only answer beyond the horizon) are the shipped
configuration, whose figures ``gaitstab experiments --table baselines`` reports (``events_untuned``,
``events``, ``events_alarm_beyond_horizon``); pass its JSON with ``--final`` to put all rows in one table.

``heldout``: every method trained on the training cohorts (the shipped model's data: seeds 0, 100, 200 and
the three healthy walkers at seed 400, made by ``gaitstab train``)
with the shipped configuration, and scored on a cohort at a seed never used for anything (default 300).

Usage:
  .venv/bin/python scripts/alarm_experiments.py ablation --json out/alarm_ablation.json [--final out/experiments_baselines.json]
  .venv/bin/python scripts/alarm_experiments.py heldout --json out/alarm_heldout.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gaitstab_ros.lab.stability.dataset import load_dataset  # noqa: E402
from gaitstab_ros.lab.stability.experiments import (ALARM_KEYS, ARCHITECTURES, CHOSEN, PLAIN_LSTM,  # noqa: E402
                                                    ExperimentConfig, Fold, _summarise, make_folds, run_nn_fold,
                                                    run_rule_fold, run_svm_fold, split_for_training, variant)

ISSUE13 = dict(drop_beyond=0.2, use_age=False, calibration="none", tune_alarm=False)
# name -> (experiment settings, class weight, {row name: monitor changes evaluated on the same models})
ROWS = {
    "issue13": (ISSUE13, "none", {"issue-13 pipeline (CoM > 0.2 s dropped, no age feature, plain loss, alarm "
                                  "0.5/0.4/8)": {}}),
    "gaps": (dict(ISSUE13, drop_beyond=None, use_age=True), "none",
             {"+ camera gaps kept in the window, CoM-age feature, horizon 0.5 s": {"max_com_age": 0.5},
              "+ horizon 1.0 s": {}}),
    "balanced": (dict(drop_beyond=None, use_age=True, calibration="prior", tune_alarm=True), "balanced",
                 {"(variant) class weights balanced + prior correction, alarm tuned on validation": {}}),
    "nobos": (dict(use_bos=False), "sqrt",
              {"shipped configuration without the bos_excess input (a constant 0)": {}}),
    "prior": (dict(calibration="prior"), "sqrt",
              {"shipped configuration with the prior-correction formula instead of the offset fitted on "
               "validation (the pipeline of 18 Dec)": {}}),
}
METHODS = ("Rule-based", "SVM", "LSTM", "FC1+FC2+LSTM")
KEYS = ("auc", "f_score")
EVENTS = ("episodes_alarmed", "episodes", "episode_recall", "bouts_alarmed", "bouts", "mean_delay_s", "false_alarms_per_min",
          "nuisance_stops_per_min", "unknown_share_of_safe")


def _row(summary: dict, events: str = "events") -> dict:
    return {**{k: summary["mean"][k] for k in KEYS}, **{k: summary[events][k] for k in EVENTS}}


def _print_rows(rows: dict) -> None:
    print("| pipeline | AUC | F | episodes alarmed | bouts alarmed | delay [s] | false alarms / Safe min "
          "| nuisance stops / Safe min | UNKNOWN of Safe frames |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, r in rows.items():
        print(f"| {name} | {100 * r['auc']:.1f} | {100 * r['f_score']:.1f} | {r['episodes_alarmed']} / {r['episodes']} "
              f"({100 * r['episode_recall']:.0f} %) | {r.get('bouts_alarmed', '–')} / {r.get('bouts', '–')} | "
              f"{r['mean_delay_s']:.2f} | {r['false_alarms_per_min']:.2f} | "
              f"{r['nuisance_stops_per_min']:.2f} | {100 * r['unknown_share_of_safe']:.1f} % |")


def ablation(args) -> dict:
    from gaitstab_ros.lab.stability.experiments import _predict_sessions, _score, tune_alarm

    sessions = load_dataset(args.data)
    rows, full = {}, {}
    for key, (kw, weight, evals) in ROWS.items():
        if args.only and key not in args.only:
            continue
        t0 = time.monotonic()
        base = ExperimentConfig()
        cfg = replace(base, train=replace(base.train, class_weight=weight), **kw)
        folds = make_folds(sessions, cfg)
        per = {name: {} for name in evals}
        for f in folds:
            scores, model = run_nn_fold(f, ARCHITECTURES[CHOSEN], cfg, progress=False)
            for name, change in evals.items():
                if not change:
                    per[name][f.test_subject] = scores
                    continue
                c2 = replace(cfg, monitor=replace(cfg.monitor, **change))
                test = [variant(s, c2) for s in sessions if s.subject == f.test_subject]
                mon = c2.monitor
                if c2.tune_alarm:
                    val = [variant(s, c2) for s in f.val]
                    mon, _ = tune_alarm(val, _predict_sessions(model, f.standardizer, val, cfg.window), mon)
                per[name][f.test_subject] = _score(test, probs=_predict_sessions(model, f.standardizer, test,
                                                                                  cfg.window), monitor=mon)
        for name in evals:
            summary = _summarise(per[name])
            rows[name] = _row(summary)
            full[name] = summary
            print(f"{name}: {rows[name]} ({time.monotonic() - t0:.0f} s)", file=sys.stderr, flush=True)
    if args.final:
        res = json.loads(Path(args.final).read_text())["tables"]["baselines"]["FC1+FC2+LSTM"]
        rows["+ class weights (sqrt) and prior correction"] = _row(res, "events_untuned")
        rows["+ alarm threshold and hysteresis chosen on validation (shipped)"] = _row(res)
        rows["(variant) + FALL_RISK also published beyond the horizon (legs only)"] = _row(
            res, "events_alarm_beyond_horizon")
    _print_rows(rows)
    return {"rows": rows, "full": full}


def heldout(args) -> dict:
    train = [s for d in args.train_data for s in load_dataset(d)]
    test_sessions = load_dataset(args.test_data)
    cfg = ExperimentConfig(use_bos=not args.no_bos)
    sp = split_for_training(train, cfg, np.random.default_rng(cfg.seed))
    fold = Fold("held-out", sp.train, sp.val, [variant(s, cfg) for s in test_sessions], sp.standardizer, sp.train_aug)
    out, rows = {}, {}
    def shipped() -> dict:  # the bundle itself, with its card's alarm: no second training of the same model
        from gaitstab_ros.lab.stability.experiments import _predict_sessions, _score
        from gaitstab_ros.lab.stability.shipping import check_trained_on
        from gaitstab_ros.stability.artifact import load_bundle

        bundle = load_bundle(args.model)
        check_trained_on(bundle, sp, args.model)
        a = json.loads(Path(args.model).read_text())["alarm"]
        mon = replace(cfg.monitor, **{k: a[k] for k in ALARM_KEYS if k in a})
        probs = _predict_sessions(bundle.model, bundle.standardizer, fold.test, bundle.window)
        return {**_score(fold.test, probs=probs, monitor=mon), "model": str(args.model)}

    nn = shipped if args.model else (lambda: run_nn_fold(fold, ARCHITECTURES[CHOSEN], cfg, progress=False)[0])
    for name, fn in (("Rule-based", lambda: run_rule_fold(fold, cfg)), ("SVM", lambda: run_svm_fold(fold, cfg)),
                     ("LSTM", lambda: run_nn_fold(fold, ARCHITECTURES[PLAIN_LSTM], cfg, progress=False)[0]),
                     ("FC1+FC2+LSTM", nn)):
        if name not in args.methods:
            continue
        t0 = time.monotonic()
        summary = _summarise({"held-out": fn()})
        out[name] = summary
        rows[name] = _row(summary)
        print(f"{name}: {rows[name]} ({time.monotonic() - t0:.0f} s)", file=sys.stderr, flush=True)
    print(f"trained on {', '.join(map(str, args.train_data))}; scored on {args.test_data}")
    _print_rows(rows)
    return {"rows": rows, "full": out, "train_data": [str(d) for d in args.train_data], "test_data": str(args.test_data)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    a = sub.add_parser("ablation")
    a.add_argument("--data", type=Path, default=ROOT / "data" / "default")
    a.add_argument("--final", type=Path, default=None)
    a.add_argument("--only", nargs="+", choices=list(ROWS), default=None, help="train only these rows")
    h = sub.add_parser("heldout")
    h.add_argument("--train-data", type=Path, nargs="+",
                   default=[ROOT / "data" / "default", ROOT / "data" / "cohort-seed100", ROOT / "data" / "cohort-seed200",
                            ROOT / "data" / "healthy-seed400"])
    h.add_argument("--test-data", type=Path, default=ROOT / "data" / "cohort-seed300")
    h.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS),
                   help="run only these methods (e.g. two processes side by side)")
    h.add_argument("--no-bos", action="store_true", help="the ablation without the bos_excess input (a constant 0)")
    h.add_argument("--model", type=Path, default=None,
                   help="score this bundle (e.g. models/stability_fc_lstm.json, trained by `gaitstab train` on the "
                        "same training data; checked) as FC1+FC2+LSTM instead of training it again")
    for p in (a, h):
        p.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    res = ablation(args) if args.what == "ablation" else heldout(args)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(res, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
