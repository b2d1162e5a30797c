"""``trifinger-hrl plan-cost``: what the carry plan alone costs, with perfect tracking
(no simulator): the bound that the timing and the start set on the score."""

from __future__ import annotations

import argparse

from trifinger_hrl.commands.common import CliInputError, add_policy, add_seed
from trifinger_hrl.planner.policies import load_policy


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_policy(parser)
    parser.add_argument("--n", type=int, default=64, help="trajectories (default 64)")
    add_seed(parser)
    parser.add_argument(
        "--carry-start-s",
        type=float,
        default=0.7,
        metavar="S",
        help="when the first carry starts [s] (default 0.7: the default start on a "
        "centred cube, as `startup` measures it)",
    )
    parser.add_argument(
        "--on-table",
        action="store_true",
        help="the cube's height held at rest: a carry along the table, the floor of a cube "
        "that cannot be lifted",
    )


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl import robot
    from trifinger_hrl.diagnostics.plan_cost import plan_cost, plan_cost_table

    if args.n < 1:
        raise CliInputError(f"--n must be ≥ 1, got {args.n}")
    if not 0.0 <= args.carry_start_s < robot.FIRST_GOAL_STEPS * robot.CONTROL_DT_S:
        raise CliInputError(f"--carry-start-s must be in [0, 30) s, got {args.carry_start_s}")
    timing = load_policy(args.policy, tuple(args.set)).skills.config.timing
    seeds = list(range(args.seed, args.seed + args.n))
    title = " ".join(
        [
            f"Plan-only cost: {args.policy}",
            *args.set,
            *(["along the table"] if args.on_table else []),
            f"(carry from {args.carry_start_s} s, seeds {seeds[0]}–{seeds[-1]})",
        ]
    )
    breakdowns = plan_cost(seeds, timing, args.carry_start_s, on_table=args.on_table)
    print(plan_cost_table(breakdowns, title), end="")
    return 0
