"""``trifinger-hrl rollout``: episodes on MuJoCo in batches run in lockstep."""

from __future__ import annotations

import argparse

from trifinger_hrl.commands.common import (
    CliInputError,
    add_dynamics,
    add_policy,
    add_seed,
    add_steps,
)
from trifinger_hrl.planner.policies import load_policy
from trifinger_hrl.platform.factory import SIMULATORS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_policy(parser)
    parser.add_argument("--backend", choices=SIMULATORS, default="mujoco", help="mujoco only")
    parser.add_argument(
        "--batch", type=int, metavar="N", default=64, help="episodes per batch (default 64)"
    )
    parser.add_argument(
        "--episodes", type=int, metavar="N", default=64, help="episodes in all (default 64)"
    )
    add_steps(parser)
    add_seed(parser)
    add_dynamics(parser, "perturbed: as evaluate's, drawn per trajectory seed")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.rollout import BatchLine, rollout

    if args.backend != "mujoco":
        raise CliInputError(f"rollout steps batches on mujoco only, not {args.backend!r}")
    if min(args.batch, args.episodes, args.steps) < 1:
        raise CliInputError(
            f"--batch, --episodes and --steps must be ≥ 1, got "
            f"{args.batch}, {args.episodes}, {args.steps}"
        )
    settings = tuple(args.set)
    load_policy(args.policy, settings)  # a bad name or setting fails before any set-up
    batches = -(-args.episodes // args.batch)
    done = [0]

    def report(line: BatchLine) -> None:
        done[0] += 1
        scores = [r.score for r in line.results]
        drops = sum(r.drops for r in line.results)
        last = line.first_seed + len(scores) - 1
        print(
            f"batch {done[0]}/{batches}: seeds {line.first_seed}–{last}"
            f"  mean score {sum(scores) / len(scores):.1f}  drops {drops}  {line.wall_s:.1f} s"
            f"  {line.env_steps_per_s:.0f} env-steps/s",
            flush=True,
        )

    result = rollout(
        args.policy,
        args.episodes,
        args.batch,
        n_steps=args.steps,
        seed=args.seed,
        dynamics=args.dynamics,
        settings=settings,
        progress=not args.no_progress,
        on_batch=report,
    )
    print(f"episodes: {len(result.results)}")
    print(f"mean score: {result.mean_score:.1f}")
    print(f"env-steps/s: {result.env_steps_per_s:.0f}")
    return 0
