"""What the commands share: the input error, argument groups and their checks.

One flag name means one thing in every command: ``--steps`` an episode's length in
ticks, ``--n`` the number of seeded trajectories, ``--batch`` episodes in lockstep,
``--workers`` parallel workers on this machine (≥ 1; left out: the command's default),
``--address`` a Ray cluster. Nothing here imports a simulator or an optional extra.
"""

from __future__ import annotations

import argparse
import dataclasses

from trifinger_hrl import robot
from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.planner.policies import known_policies
from trifinger_hrl.task import load_trajectory_set


class CliInputError(TrifingerHrlError, ValueError):
    """A command-line argument that cannot be used."""


def add_policy(parser: argparse.ArgumentParser, settings: bool = True) -> None:
    """``--policy`` and, with ``settings``, the repeatable ``--set NAME=VALUE``."""
    parser.add_argument(
        "--policy", default="default", help=f"one of: {', '.join(known_policies())}"
    )
    if settings:
        parser.add_argument(
            "--set",
            action="append",
            default=[],
            metavar="NAME=VALUE",
            help="a configuration leaf, repeatable: grasp_s=0.2, safety.max_pose_age_s=0.3",
        )


def add_steps(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--steps",
        type=int,
        metavar="N",
        default=robot.EPISODE_STEPS,
        help=f"episode length [ticks] (default {robot.EPISODE_STEPS})",
    )


def check_steps(args: argparse.Namespace) -> None:
    if not 1 <= args.steps <= robot.EPISODE_STEPS:
        raise CliInputError(f"--steps must be in [1, {robot.EPISODE_STEPS}], got {args.steps}")


def add_seed(parser: argparse.ArgumentParser, help: str = "first trajectory seed") -> None:
    parser.add_argument("--seed", type=int, metavar="N", default=0, help=f"{help} (default 0)")


def add_dynamics(parser: argparse.ArgumentParser, help: str = "as evaluate's") -> None:
    parser.add_argument(
        "--dynamics",
        default="nominal",
        metavar="{nominal,perturbed,FILE.json}",
        help=help + "; FILE.json: each seed's draw from those ranges (identify's dr.json)",
    )


def add_parallel(
    parser: argparse.ArgumentParser,
    address: bool = True,
    help: str = "parallel episodes on this machine (default: all cores; 1: in this process)",
) -> None:
    """Where the work runs: ``--workers`` on this machine, ``--address`` a Ray cluster.
    ``--workers`` must be ≥ 1 wherever it is given (``check_shared``)."""
    parser.add_argument("--workers", type=int, default=None, metavar="N", help=help)
    if address:
        parser.add_argument(
            "--address",
            default=None,
            metavar="HOST:PORT",
            help="run on this Ray cluster (default: $RAY_ADDRESS, else Ray on this machine)",
        )


def check_shared(args: argparse.Namespace) -> None:
    """The rules of the shared flags, the same in every command (run before any)."""
    workers = getattr(args, "workers", None)
    if workers is not None and workers < 1:
        raise CliInputError(f"--workers must be at least 1, got {workers}")


def add_trajectory_set(parser: argparse.ArgumentParser) -> None:
    """The episodes of ``evaluate`` and ``ablation``: ``--trajectories`` or ``--n/--seed``,
    their length and the replay check (read by ``trajectories_and_replay``)."""
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--trajectories", metavar="FILE", help="JSON: one trajectory or a list")
    source.add_argument("--n", type=int, default=10, help="number of seeded trajectories")
    add_seed(parser)
    add_steps(parser)
    parser.add_argument("--no-replay", action="store_true", help="skip the official replay check")


def trajectories_and_replay(args: argparse.Namespace):
    """The trajectories of ``--trajectories`` or ``--n/--seed``, and whether to replay."""
    from trifinger_hrl.evaluation.evaluate import replay_applies, seeded_trajectories

    check_steps(args)
    if args.trajectories is not None:
        trajectories = [(None, t) for t in load_trajectory_set(args.trajectories)]
    else:
        if args.n < 1:
            raise CliInputError(f"--n must be at least 1, got {args.n}")
        trajectories = seeded_trajectories(args.n, args.seed)
    replayable = replay_applies(
        getattr(args, "dynamics", "nominal"), getattr(args, "backend", "pybullet")
    )
    replay = replayable and not args.no_replay
    if replay and args.steps != robot.EPISODE_STEPS:
        raise CliInputError(
            f"the official replay only accepts full {robot.EPISODE_STEPS}-step episodes; "
            "add --no-replay to run shorter ones"
        )
    return trajectories, replay


def add_dataclass_options(
    parser: argparse.ArgumentParser,
    options_class,
    skip: tuple[str, ...] = (),
    flags: dict[str, str] | None = None,
) -> None:
    """One flag per dataclass field but those in ``skip``: ``--name`` (``--x/--no-x`` for
    booleans), or ``flags[name]``, with the field's help. Its
    value lands under the field's name; a flag left out parses as None, so that a command
    can tell it from one given as the default."""
    flags = flags or {}
    for f in dataclasses.fields(options_class):
        if f.name in skip:
            continue
        flag = flags.get(f.name, "--" + f.name.replace("_", "-"))
        help_text = f"{f.metadata.get('help', '')} (default: {f.default})"
        if isinstance(f.default, bool):
            action = argparse.BooleanOptionalAction
            parser.add_argument(flag, dest=f.name, default=None, action=action, help=help_text)
        else:
            kind = type(f.default)
            metavar = {int: "N", float: "X"}.get(kind, f.name.split("_")[-1].upper())
            parser.add_argument(
                flag, dest=f.name, type=kind, default=None, metavar=metavar, help=help_text
            )


def given_options(args: argparse.Namespace, options_class, skip: tuple[str, ...] = ()) -> dict:
    """The flags of ``add_dataclass_options`` that were given, by field name."""
    names = [f.name for f in dataclasses.fields(options_class) if f.name not in skip]
    return {name: getattr(args, name) for name in names if getattr(args, name, None) is not None}
