"""``gaitstab train``: rebuild the shipped stability model from scratch (simulated benchmark → models/)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gaitstab_ros.cli import CliError
from gaitstab_ros.paths import models_dir


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", type=Path, default=Path("data/default"),
                   help="simulated dataset (default data/default; simulated with the documented defaults if missing)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: the project's models/)")
    p.add_argument("--epochs", type=int, default=None, help="training epochs (default: the experiments' 40)")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from gaitstab_ros.cli.experiments_cmd import ensure_dataset
    from gaitstab_ros.stability.dataset import load_dataset
    from gaitstab_ros.stability.experiments import ExperimentConfig
    from gaitstab_ros.stability.shipping import train_shipped
    from gaitstab_ros.stability.train import TrainConfig

    ensure_dataset(args.data)
    try:
        sessions = load_dataset(args.data)
    except (FileNotFoundError, ValueError) as exc:
        raise CliError(str(exc)) from None
    manifest = json.loads((args.data / "manifest.json").read_text())
    info = {"dataset": str(args.data), "generator": manifest.get("generator"), "seed": manifest.get("seed"),
            "totals": manifest.get("totals")}
    base = ExperimentConfig()
    epochs = args.epochs if args.epochs is not None else base.train.epochs
    cfg = replace(base, train=replace(base.train, epochs=epochs, threads=args.threads, seed=args.seed),
                  seed=args.seed)
    out = args.out or models_dir()
    res = train_shipped(sessions, out, cfg, data_info=info)
    print(f"wrote {res['weights']} and {res['card']} (best epoch {res['training']['best_epoch']}, "
          f"{res['training']['train_clips']} training clips, {res['training']['wall_s']} s)")
    return 0
