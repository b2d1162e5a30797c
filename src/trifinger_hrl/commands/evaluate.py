"""``trifinger-hrl evaluate``: the official protocol (episodes, logs, replay, report)."""

from __future__ import annotations

import argparse
from pathlib import Path

from trifinger_hrl.commands.common import (
    add_dynamics,
    add_parallel,
    add_policy,
    add_trajectory_set,
    trajectories_and_replay,
)
from trifinger_hrl.planner.policies import load_policy
from trifinger_hrl.platform.factory import SIMULATORS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_policy(parser)
    add_trajectory_set(parser)
    add_parallel(parser)
    parser.add_argument("--out", default="eval", help="output folder (default eval/)")
    add_dynamics(
        parser,
        "perturbed: cube mass ×0.75–1.3, friction ×0.6–1.0, tracking noise σ = 2 mm "
        "unclipped (no replay)",
    )
    parser.add_argument(
        "--backend",
        choices=SIMULATORS,
        default="pybullet",
        help="simulator (default pybullet, the official one; mujoco: no replay)",
    )


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.evaluate import evaluate

    settings = tuple(args.set)
    load_policy(args.policy, settings)
    trajectories, replay = trajectories_and_replay(args)
    report = evaluate(
        args.policy,
        trajectories,
        args.out,
        workers=args.workers,
        replay=replay,
        n_steps=args.steps,
        settings=settings,
        dynamics=args.dynamics,
        backend=args.backend,
        address=args.address,
    )
    s = report.summary
    print(f"episodes: {s.n}  workers: {report.workers}  wall: {report.wall_s:.0f} s")
    print(f"score: mean {s.mean:.1f}  median {s.median:.1f}  std {s.std:.1f}")
    if replay:
        print(f"replay verified: {'all' if report.all_replays_verified else 'NOT ALL'}")
    print(f"report: {Path(args.out) / 'report.md'}")
    return 0 if report.all_replays_verified in (True, None) else 1
