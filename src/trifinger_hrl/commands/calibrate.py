"""``trifinger-hrl calibrate``: MuJoCo against PyBullet on the same commands."""

from __future__ import annotations

import argparse

from trifinger_hrl import robot
from trifinger_hrl.commands.common import CliInputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="calibration", help="output folder (default calibration/)")
    parser.add_argument(
        "--steps",
        type=int,
        metavar="N",
        default=40_000,
        help="ticks of the grasp-and-carry run (default 40000)",
    )


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.experiments.calibration import calibrate, write_calibration

    if not 20_000 < args.steps <= robot.EPISODE_STEPS:
        raise CliInputError(f"--steps must be in (20000, {robot.EPISODE_STEPS}], got {args.steps}")
    calibration = calibrate(carry_ticks=args.steps)
    print(calibration.markdown())
    for path in write_calibration(calibration, args.out):
        print(f"wrote {path}")
    return 0
