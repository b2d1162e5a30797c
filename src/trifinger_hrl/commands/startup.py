"""``trifinger-hrl startup``: the first seconds of MuJoCo episodes, measured (approach,
touch, grasp, first lift, startup cost; joint and touch speeds, saturation)."""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

from trifinger_hrl.commands.common import (
    CliInputError,
    add_dynamics,
    add_policy,
    add_seed,
    check_steps,
)
from trifinger_hrl.planner.policies import load_policy


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from trifinger_hrl.diagnostics.startup import DEFAULT_STEPS

    add_policy(parser)
    parser.add_argument("--n", type=int, default=64, help="episodes, run as one batch (default 64)")
    add_seed(parser)
    parser.add_argument(
        "--steps",
        type=int,
        metavar="N",
        default=DEFAULT_STEPS,
        help=f"ticks of each episode to run (default {DEFAULT_STEPS})",
    )
    add_dynamics(parser)
    parser.add_argument("--out", default="startup", help="output folder (default startup)")


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.atomic import write_text_atomic
    from trifinger_hrl.diagnostics.startup import measure_startup, startup_table

    check_steps(args)
    if args.n < 1:
        raise CliInputError(f"--n must be ≥ 1, got {args.n}")
    settings = tuple(args.set)
    load_policy(args.policy, settings)  # a bad name or setting fails before any set-up
    seeds = list(range(args.seed, args.seed + args.n))
    startups = measure_startup(seeds, args.policy, settings, args.dynamics, args.steps, True)
    title = " ".join(
        [f"Startup: {args.policy}", *settings, f"({args.dynamics}, seeds {seeds[0]}–{seeds[-1]})"]
    )
    table = startup_table(startups, title)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "startup.md", table)
    write_text_atomic(
        out / "startup.json", json.dumps([asdict(s) for s in startups], indent=2) + "\n"
    )
    print(table, end="")
    print(f"written: {out / 'startup.md'}, startup.json")
    return 0
