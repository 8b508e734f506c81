"""``gaitstab experiments --data DIR --table {architectures,windows,baselines,all}``: the paper's tables."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

from gaitstab_ros.cli import CliError


DEFAULT_DATA = Path("data/default")  # the benchmark dataset (seed 0), managed by the project: made if missing or stale


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", type=Path, default=DEFAULT_DATA,
                   help="simulated dataset folder (default data/default; made by `gaitstab simulate` if missing)")
    p.add_argument("--table", choices=("architectures", "windows", "baselines", "all"), default="all")
    p.add_argument("--quick", action="store_true",
                   help="reduced run for CI: 2 epochs, three subjects, small models (minutes; not comparable)")
    p.add_argument("--epochs", type=int, default=None, help="training epochs (default 40; quick 2)")
    p.add_argument("--json", type=Path, default=None, help="write all results as JSON here")
    p.add_argument("--roc", type=Path, default=None, help="write the ROC figure (PNG) here")
    p.add_argument("--reliability", type=Path, default=None,
                   help="write the reliability diagram (PNG) of the networks here")
    p.add_argument("--threads", type=int, default=2, help="torch threads for training (default 2)")
    p.add_argument("--save-probs", type=Path, default=None, metavar="DIR",
                   help="write every network fold's per-frame P(Fall Risk) on its validation and test sessions here "
                        "(one .npz per method, window and test subject), for alarm studies without retraining")


def ensure_dataset(path: Path, seed: int = 0, remake_stale: bool = False, profile: str | None = None,
                   subjects: int = 3) -> None:
    """Simulate the default five-subject cohort (or ``subjects`` walkers of ``profile``) with ``seed`` into
    ``path`` unless a dataset is there.

    A dataset whose manifest names another simulator version (``simulator_sha256``) is stale: with
    ``remake_stale`` (the folders this project manages) it is simulated again, otherwise a warning says so.
    """
    import json
    import shutil
    import sys

    from gaitstab_ros.sim.dataset import default_dataset
    from gaitstab_ros.sim.fingerprint import simulator_fingerprint

    manifest = path / "manifest.json"
    if manifest.is_file():
        try:
            made_by = json.loads(manifest.read_text()).get("simulator_sha256")
        except (ValueError, OSError):
            made_by = None
        if made_by == simulator_fingerprint():
            return
        if not remake_stale:
            print(f"warning: {path} was made by another version of the simulator (or one that did not record it): "
                  "its walks and labels may not follow from this code; simulate it again for current results",
                  file=sys.stderr, flush=True)
            return
        print(f"{path} was made by another version of the simulator: simulating it again (seed {seed}) ...",
              flush=True)
        shutil.rmtree(path)
    else:
        what = "the default benchmark (five subjects)" if profile is None else f"{subjects} {profile} walkers"
        print(f"no dataset at {path}: simulating {what}, seed {seed} ...", flush=True)
    if profile is None:
        default_dataset(path, seed=seed)
    else:
        from gaitstab_ros.sim.dataset import DEFAULT_DURATION, random_subjects, simulate_dataset

        simulate_dataset(random_subjects(subjects, [profile], seed), DEFAULT_DURATION, seed, path)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from gaitstab_ros.lab.stability import experiments as ex
    from gaitstab_ros.lab.stability.dataset import load_dataset
    from gaitstab_ros.lab.stability.report import (PAPER_TABLE_III_MEAN, PAPER_TABLE_IV_MEAN, baselines_table,
                                               per_subject_table, reliability_figure, roc_figure)

    ensure_dataset(args.data, remake_stale=args.data == DEFAULT_DATA)
    try:
        sessions = load_dataset(args.data)
    except (FileNotFoundError, ValueError) as exc:
        raise CliError(str(exc)) from None
    base = ex.ExperimentConfig()
    epochs = args.epochs if args.epochs is not None else (2 if args.quick else base.train.epochs)
    cfg = replace(base, train=replace(base.train, epochs=epochs, threads=args.threads))
    if args.quick:
        # three subjects, smaller networks: checks the whole path end to end, not the paper's numbers
        keep = sorted({s.subject for s in sessions})[:3]
        sessions = [s for s in sessions if s.subject in keep]
        cfg = replace(cfg, stride=50, svm_max_train=3000)
        ex.ARCHITECTURES = {k: replace(v, hidden=min(v.hidden, 32)) for k, v in ex.ARCHITECTURES.items()}
    tables = ["architectures", "windows", "baselines"] if args.table == "all" else [args.table]
    print(f"experiments on {len(sessions)} sessions ({', '.join(sorted({s.subject for s in sessions}))}), "
          f"tables {tables}, {epochs} epochs{' (QUICK)' if args.quick else ''}", flush=True)
    res = ex.run_experiments(sessions, tables, cfg, save_probs=args.save_probs)
    res["quick"] = bool(args.quick)
    subjects = res["subjects"]
    t = res["tables"]
    if "architectures" in t:
        print("\nTable III (architectures, T = 100), %:\n" + per_subject_table(t["architectures"], subjects,
                                                                               PAPER_TABLE_III_MEAN))
    if "windows" in t:
        print("\nTable IV (window size, FC1+FC2+LSTM l=2 N=128), %:\n" + per_subject_table(t["windows"], subjects,
                                                                                            PAPER_TABLE_IV_MEAN))
    if "baselines" in t:
        print("\nTable V (baselines, mean over subjects), %:\n" + baselines_table(t["baselines"]))
        if args.roc is not None:
            rows = {k: v for k, v in t["baselines"].items() if k != "Rule-based"}
            roc_figure(rows, subjects, args.roc)
            print(f"\nROC figure: {args.roc}")
        if args.reliability is not None:
            reliability_figure({k: v for k, v in t["baselines"].items() if k in ("LSTM", "FC1+FC2+LSTM")},
                               subjects, args.reliability)
            print(f"reliability diagram: {args.reliability}")
    print(f"\nwall time {res['wall_s']:.0f} s")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(res, indent=1, default=lambda o: o.tolist() if isinstance(o, np.ndarray) else str(o)) + "\n")
    return 0
