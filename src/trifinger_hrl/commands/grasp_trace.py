"""``trifinger-hrl grasp-trace``: MuJoCo episodes sampled (the cube's turn, the moves,
the lone finger's touch)."""

from __future__ import annotations

import argparse
from pathlib import Path

from trifinger_hrl.commands.common import (
    CliInputError,
    add_dynamics,
    add_policy,
    add_seed,
    add_steps,
)
from trifinger_hrl.planner.policies import load_policy


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_policy(parser)
    parser.add_argument("--n", type=int, default=64, help="episodes, run as one batch (default 64)")
    add_seed(parser)
    add_steps(parser)
    add_dynamics(parser)
    parser.add_argument("--out", default="grasp_trace", help="output folder (default grasp_trace)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.diagnostics.grasp_trace import record_grasp_trace, write_trace

    if min(args.n, args.steps) < 1:
        raise CliInputError(f"--n and --steps must be ≥ 1, got {args.n} and {args.steps}")
    settings = tuple(args.set)
    load_policy(args.policy, settings)  # a bad name or setting fails before any set-up
    seeds = list(range(args.seed, args.seed + args.n))
    trace = record_grasp_trace(
        seeds, args.dynamics, args.policy, settings, args.steps, progress=not args.no_progress
    )
    title = (
        f"Grasp trace: {args.policy}, {args.dynamics} dynamics, trajectories "
        f"{seeds[0]}–{seeds[-1]}, {args.steps} steps"
    )
    print(write_trace(trace, Path(args.out), title), end="")
    print(f"written: {Path(args.out) / 'grasp_trace.md'}")
    return 0
