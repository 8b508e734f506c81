"""``gaitstab train``: rebuild the shipped stability model from scratch (simulated benchmark → models/)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gaitstab_ros.cli import CliError
from gaitstab_ros.paths import models_dir

# The shipped model trains on three simulated cohorts (15 sessions): one cohort gives only ~300 clips, and a
# model trained on so few varied by retraining more than the changes it was retrained for. The benchmark's
# leave-one-subject-out experiments keep to data/default (seed 0), as the paper's protocol.
DEFAULT_SEEDS = (0, 100, 200)
# ... and healthy walkers (issue 14): the benchmark cohorts are all pathological, and a model that has never seen
# healthy gait alarmed on real healthy walking (the shared motion-capture trials replayed through the graph)
HEALTHY_SEED, HEALTHY_SUBJECTS = 400, 3


def default_folder(seed: int) -> Path:
    from gaitstab_ros.cli.experiments_cmd import DEFAULT_DATA

    return DEFAULT_DATA if seed == 0 else DEFAULT_DATA.parent / f"cohort-seed{seed}"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", type=Path, nargs="+", default=None,
                   help="simulated dataset folder(s) to train on (default: the default cohort at seeds "
                        f"{', '.join(map(str, DEFAULT_SEEDS))}: data/default and data/cohort-seed<N>, and three healthy "
                        f"walkers at seed {HEALTHY_SEED}: data/healthy-seed{HEALTHY_SEED}; simulated if missing)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: the project's models/)")
    p.add_argument("--epochs", type=int, default=None, help="training epochs (default: the experiments' 40)")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--alarm-only", action="store_true",
                   help="keep the trained weights in --out and only choose the alarm again on the same validation "
                        "split (after a change to the tuning rule)")
    p.add_argument("--export-arrays", action="store_true",
                   help="keep the trained weights in --out and only write their array file (stability_fc_lstm.npz, "
                        "what the nodes load without torch) and name it in the card; no data, no training")


def _print_alarm(a: dict) -> None:
    print(f"alarm chosen on validation: on {a['on_threshold']}, off {a['off_threshold']}, min_off_frames "
          f"{a['min_off_frames']}, min_on_frames {a['min_on_frames']}, evidence_level {a['evidence_level']}, "
          f"evidence_threshold {a['evidence_threshold']} (put them in config/stability_predictor.yaml)")


def _export_arrays(out: Path) -> int:
    from gaitstab_ros.stability.artifact import ModelFileError
    from gaitstab_ros.lab.stability.shipping import MODEL_NAME, export_arrays

    try:
        path = export_arrays(out, MODEL_NAME)
    except (ModelFileError, OSError) as exc:
        raise CliError(str(exc)) from None
    print(f"wrote {path} from the trained weights in {out}; its sha256 is in {MODEL_NAME}.json and SHA256SUMS")
    return 0


def run(args: argparse.Namespace) -> int:
    if args.export_arrays:
        return _export_arrays(args.out or models_dir())
    from dataclasses import replace

    from gaitstab_ros.cli.experiments_cmd import ensure_dataset
    from gaitstab_ros.lab.stability.dataset import load_dataset
    from gaitstab_ros.lab.stability.experiments import ExperimentConfig
    from gaitstab_ros.lab.stability.shipping import train_shipped

    folders = args.data
    if folders is None:
        folders = [default_folder(seed) for seed in DEFAULT_SEEDS]
        for seed, folder in zip(DEFAULT_SEEDS, folders):
            ensure_dataset(folder, seed, remake_stale=True)
        healthy = default_folder(0).parent / f"healthy-seed{HEALTHY_SEED}"
        ensure_dataset(healthy, HEALTHY_SEED, remake_stale=True, profile="healthy", subjects=HEALTHY_SUBJECTS)
        folders.append(healthy)
    else:
        for folder in folders:
            if (folder / "manifest.json").is_file():
                ensure_dataset(folder, remake_stale=False)  # warns if another simulator made it
    sessions, info = [], {"datasets": []}
    for folder in folders:
        try:
            sessions += load_dataset(folder)
            manifest = json.loads((folder / "manifest.json").read_text())
        except (FileNotFoundError, ValueError, OSError) as exc:
            raise CliError(f"{folder}: {exc}") from None
        info["datasets"].append({"dataset": str(folder), "generator": manifest.get("generator"),
                                 "simulator_sha256": manifest.get("simulator_sha256"),
                                 "seed": manifest.get("seed"), "totals": manifest.get("totals")})
    base = ExperimentConfig()
    epochs = args.epochs if args.epochs is not None else base.train.epochs
    cfg = replace(base, train=replace(base.train, epochs=epochs, threads=args.threads, seed=args.seed),
                  seed=args.seed)
    out = args.out or models_dir()
    if args.alarm_only:
        from gaitstab_ros.lab.stability.shipping import retune_alarm

        try:
            a = retune_alarm(sessions, out, cfg)
        except (ValueError, OSError) as exc:
            raise CliError(str(exc)) from None
        _print_alarm(a)
        return 0
    res = train_shipped(sessions, out, cfg, data_info=info)
    _print_alarm(res["alarm"])
    print(f"wrote {res['weights']} and {res['card']} (best epoch {res['training']['best_epoch']}, "
          f"{res['training']['train_clips']} training clips, {res['training']['wall_s']} s)")
    return 0
