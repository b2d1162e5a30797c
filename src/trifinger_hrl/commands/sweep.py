"""``trifinger-hrl sweep``: variants × training seeds on MuJoCo, with bootstrap intervals."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from trifinger_hrl.commands.common import (
    CliInputError,
    add_dataclass_options,
    add_parallel,
    given_options,
)
from trifinger_hrl.experiments.sweep_plan import SweepPlan

#: flags that take comma-separated lists
LIST_FLAGS = ("variants", "seeds")
#: ``SweepPlan.envs`` is the flag of ``train --backend mujoco`` that means the same
FLAGS = {"envs": "--episodes-per-round"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    for name in LIST_FLAGS:  # comma-separated lists, parsed by ``sweep_plan``
        f = next(f for f in dataclasses.fields(SweepPlan) if f.name == name)
        default = ",".join(map(str, f.default))
        parser.add_argument(
            f"--{name}",
            default=None,
            metavar="LIST",
            help=f"{f.metadata['help']} (default: {default})",
        )
    add_dataclass_options(parser, SweepPlan, skip=LIST_FLAGS, flags=FLAGS)
    add_parallel(parser)
    parser.add_argument(
        "--out",
        default="results/sweep/paper-ablation",
        help="records folder (default results/sweep/paper-ablation); runs only missing trials",
    )
    parser.add_argument(
        "--work",
        default=None,
        metavar="DIR",
        help="checkpoints and logs of trials in progress (default runs/sweep/<out's name>)",
    )
    parser.add_argument(
        "--commit", action="store_true", help="git-commit the plan and each record as it lands"
    )
    parser.add_argument(
        "--report", action="store_true", help="write the table from the records; run nothing"
    )
    parser.add_argument(
        "--finalist",
        nargs=2,
        metavar="REPORT",
        help="the default's evaluate report.json on the plan's sets, nominal and perturbed: "
        "kept as incumbent.json, then the table with the rule's candidates; runs nothing",
    )


def sweep_plan(args: argparse.Namespace) -> SweepPlan:
    """The plan from the flags; flags left out take the dataclass defaults."""
    given = given_options(args, SweepPlan, skip=LIST_FLAGS)
    if given.get("envs", 1) < 1:
        raise CliInputError(f"--episodes-per-round must be ≥ 1, got {given['envs']}")
    if args.variants is not None:
        given["variants"] = tuple(v.strip() for v in args.variants.split(",") if v.strip())
    if args.seeds is not None:
        try:
            given["seeds"] = tuple(int(s) for s in args.seeds.split(",") if s.strip())
        except ValueError:
            raise CliInputError(
                f"--seeds must be comma-separated integers, got {args.seeds!r}"
            ) from None
    return SweepPlan(**given)


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.experiments.sweep_report import build_report, write_report

    out = Path(args.out)
    command = "trifinger-hrl " + " ".join(sys.argv[1:])
    if args.finalist:
        from trifinger_hrl.experiments.sweep_default import incumbent_from_reports, write_incumbent
        from trifinger_hrl.experiments.sweep_records import read_plan

        plan, _ = read_plan(out)
        print(f"written: {write_incumbent(out, incumbent_from_reports(args.finalist, plan))}")
    if args.report or args.finalist:  # the table from the records alone: nothing runs
        report = build_report(out, command)
        write_report(report, out)
    else:
        from trifinger_hrl.experiments.sweep import run_sweep

        report = run_sweep(
            sweep_plan(args), out, command, work_dir=args.work, workers=args.workers,
            address=args.address, commit=args.commit,
        )  # fmt: skip
    print((out / "sweep.md").read_text())
    print(f"recorded: {len(report.recorded)}  missing: {len(report.missing)}  "
          f"wall: {report.wall_s:.0f} s")  # fmt: skip
    print(f"written: {out / 'sweep.md'}, sweep.json" + (", sweep.png" if report.rows else ""))
    return 0
