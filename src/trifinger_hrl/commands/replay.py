"""``trifinger-hrl replay``: re-score an action log with the official replay."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from trifinger_hrl.commands.common import CliInputError
from trifinger_hrl.task import load_trajectory


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", help="action log written by store_action_log")
    parser.add_argument("trajectory", help="trajectory: JSON string or file")


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.replay import replay_log

    trajectory = load_trajectory(args.trajectory)
    if not Path(args.log).is_file():
        raise CliInputError(f"action log not found: {args.log}")
    result = replay_log(args.log, trajectory)
    if not result.verified:
        print(f"replay rejected: {result.message}", file=sys.stderr)
        return 1
    print(f"replay verified ({result.wall_s:.0f} s)")
    print(f"score: {result.score:.1f}")
    return 0
