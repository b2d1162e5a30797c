"""``trifinger-hrl export-actor``: a SAC model's actor as ``.npz``, to run without torch."""

from __future__ import annotations

import argparse
from pathlib import Path

from trifinger_hrl.commands.common import CliInputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", help="SB3 SAC model (.zip), e.g. a train output's best_model.zip")
    parser.add_argument("--out", help="actor file (default: the model's path with .npz)")


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.planner.learned import load_sac_model
    from trifinger_hrl.training.actor_export import export_actor

    out = Path(args.out) if args.out else Path(args.model).with_suffix(".npz")
    if out.suffix != ".npz":
        raise CliInputError(f"--out must end in .npz, got {out}")
    if not out.parent.is_dir():
        raise CliInputError(f"folder for the actor does not exist: {out.parent}")
    actor = export_actor(load_sac_model(args.model))
    actor.save(out)
    widths = [weight.shape[0] for weight, _ in actor.hidden_layers]
    print(f"actor: {actor.observation_dim} → {widths} ({actor.activation}) → {actor.action_dim}")
    print(f"written: {out} ({out.stat().st_size / 1000:.1f} kB)")
    return 0
