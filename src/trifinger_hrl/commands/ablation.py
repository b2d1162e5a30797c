"""``trifinger-hrl ablation``: TP / TP+CP / TP+CP+DR, nominal and perturbed."""

from __future__ import annotations

import argparse
from pathlib import Path

from trifinger_hrl.commands.common import (
    CliInputError,
    add_parallel,
    add_trajectory_set,
    trajectories_and_replay,
)
from trifinger_hrl.planner.policies import load_policy


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_trajectory_set(parser)
    add_parallel(parser)
    parser.add_argument("--out", default="ablation", help="output folder (default ablation/)")
    parser.add_argument("--tp-cp", metavar="DIR", help="train output to use instead of sac-nodr")
    parser.add_argument("--tp-cp-dr", metavar="DIR", help="train output to use instead of default")


def _train_run_variant(label: str, folder: str):
    from trifinger_hrl.experiments.ablation import Variant

    folder_path = Path(folder)
    model = folder_path / "best_model.zip"
    if not model.is_file():
        raise CliInputError(f"{folder} is not a train output folder: no best_model.zip")
    return Variant(label, f"sac:{model}", folder_path / "episodes.csv")


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.experiments.ablation import ablation_markdown, run_ablation, shipped_variants

    trajectories, replay = trajectories_and_replay(args)
    variants = shipped_variants()
    if args.tp_cp:
        variants[1] = _train_run_variant("TP+CP", args.tp_cp)
    if args.tp_cp_dr:
        variants[2] = _train_run_variant("TP+CP+DR", args.tp_cp_dr)
    for variant in variants:
        load_policy(variant.policy)  # fail fast on a bad model
    rows = run_ablation(
        trajectories,
        Path(args.out),
        variants,
        args.workers,
        replay,
        n_steps=args.steps,
        address=args.address,
    )
    print(ablation_markdown(rows))
    print(f"written: {Path(args.out) / 'ablation.md'}, ablation.json, ablation.png")
    return 0 if all(r.replay_verified in (True, None) for r in rows) else 1
