"""``trifinger-hrl train``: train the SAC contact planner (resumable).

The flags are ``TrainOptions``' fields, but for the budget and the parallelism:
``--decisions`` (the field ``steps``: contact decisions, where ``--steps`` elsewhere
counts ticks), and ``envs`` split by backend into ``--processes`` (PyBullet:
environment processes) and ``--episodes-per-round`` (MuJoCo: lockstep episodes per
round, as in ``sweep``). ``--workers`` and ``--address`` are the shared group's.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from trifinger_hrl.commands.common import (
    CliInputError,
    add_dataclass_options,
    add_parallel,
    given_options,
)
from trifinger_hrl.training.train_options import ENVS_FLAGS, TrainOptions, flag_of

FLAGS = {"steps": flag_of("steps")}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    skip = ("envs", "workers", "address")
    add_dataclass_options(parser, TrainOptions, skip=skip, flags=FLAGS)
    envs = parser.add_mutually_exclusive_group()
    envs.add_argument(
        "--processes", type=int, metavar="N", help="PyBullet: environment processes (default 1)"
    )
    envs.add_argument(
        "--episodes-per-round",
        type=int,
        metavar="N",
        help="MuJoCo: episodes in lockstep per round, split over --workers (default 1)",
    )
    add_parallel(parser, help="MuJoCo: Ray workers (default: one per core, at most 2)")


def _run_backend(args: argparse.Namespace) -> str | None:
    """The backend the run trains on: a resumed run's own (None where unreadable)."""
    if not args.resume:
        return args.backend or TrainOptions.backend
    out = Path(args.out) if args.out is not None else TrainOptions.out
    try:
        return json.loads((out / "options.json").read_text())["backend"]
    except (OSError, ValueError, KeyError, TypeError):
        return None  # train says what is missing


def _envs(args: argparse.Namespace) -> int | None:
    """``envs`` from ``--processes`` or ``--episodes-per-round``, each on its backend."""
    values = (args.processes, args.episodes_per_round)
    given = [
        (flag, v) for flag, v in zip(ENVS_FLAGS.values(), values, strict=True) if v is not None
    ]
    if not given:
        return None
    ((flag, value),) = given  # the two exclude each other
    backend = _run_backend(args)
    if backend in ENVS_FLAGS and ENVS_FLAGS[backend] != flag:
        raise CliInputError(f"{flag} is not for --backend {backend}: use {ENVS_FLAGS[backend]}")
    if value < 1:
        raise CliInputError(f"{flag} must be ≥ 1, got {value}")
    return value


def run(args: argparse.Namespace) -> int:
    given = given_options(args, TrainOptions)
    if args.steps is not None and args.steps < 1:
        raise CliInputError(f"--decisions must be ≥ 1, got {args.steps}")
    envs = _envs(args)
    if envs is not None:
        given["envs"] = envs
    options = TrainOptions(**given)  # flags left out take the dataclass defaults

    from trifinger_hrl.training.train import train

    best = train(options, given_flags=frozenset(given))
    print(f"best model: {best}")
    if (options.out / "episodes.csv").is_file():
        from trifinger_hrl.plots.training_curve import plot_training_run

        print(f"training curve: {plot_training_run(options.out)}")
    return 0
