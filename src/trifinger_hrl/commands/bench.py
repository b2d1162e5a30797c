"""``trifinger-hrl bench tick|api|backends|batch|engine``: where the time goes."""

from __future__ import annotations

import argparse
import os

from trifinger_hrl.commands.common import (
    CliInputError,
    add_dynamics,
    add_parallel,
    add_policy,
    add_seed,
)
from trifinger_hrl.planner.policies import load_policy

MIN_TICKS = 100


def _timed(modes, name: str, help: str) -> argparse.ArgumentParser:
    """A mode that times a policy over ``--ticks`` ticks of trajectory ``--seed``."""
    parser = modes.add_parser(name, help=help, description=help)
    add_policy(parser, settings=False)
    parser.add_argument(
        "--ticks", type=int, metavar="N", default=20000, help="ticks to time (default 20000)"
    )
    add_seed(parser, "trajectory seed")
    return parser


def add_arguments(parser: argparse.ArgumentParser) -> None:
    modes = parser.add_subparsers(dest="mode", required=True, metavar="MODE")
    tick = _timed(modes, "tick", "control time per tick beside the simulator step")
    tick.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a configuration leaf, repeatable (regrasp_candidates=64)",
    )
    add_dynamics(tick, "PyBullet's dynamics: nominal, perturbed (the seed's draw)")
    tick.add_argument(
        "--worker-search",
        action="store_true",
        help="the re-grasp search in a worker process, as ./run does on the robot",
    )
    _timed(modes, "api", "policy.act through the public API beside PyBullet's step (perturbed)")
    _timed(modes, "backends", "steps/s of PyBullet and MuJoCo, controller in the loop, one run")
    batch = _timed(
        modes, "batch", "N MuJoCo episodes in lockstep: cost per env-step, mj_step alone"
    )
    batch.add_argument("--batch", type=int, default=64, metavar="N", help="episodes (default 64)")
    help = "Ray's start, first tasks and stop on this machine, beside a process pool"
    engine = modes.add_parser("engine", help=help, description=help)
    add_parallel(engine, address=False, help="workers (default: all cores)")


def _check_ticks(args: argparse.Namespace, least: int = MIN_TICKS) -> None:
    if args.ticks < least:
        raise CliInputError(f"--ticks must be at least {least}, got {args.ticks}")


def _tick(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.dynamics import check_dynamics, episode_dynamics
    from trifinger_hrl.experiments.bench import bench_policy
    from trifinger_hrl.task import sample_trajectory

    _check_ticks(args)
    policy = load_policy(args.policy, args.set)
    if args.worker_search and getattr(policy, "search", None) is None:
        raise CliInputError("--worker-search needs --set regrasp_candidates=K (K > 0)")
    dynamics = episode_dynamics(check_dynamics(args.dynamics), args.seed)
    result = bench_policy(
        args.policy,
        sample_trajectory(args.seed),
        args.ticks,
        settings=tuple(args.set),
        dynamics=dynamics,
        worker_search=args.worker_search,
    )
    print(result.table())
    return 0


def _api(args: argparse.Namespace) -> int:
    from trifinger_hrl.experiments.bench import bench_api
    from trifinger_hrl.task import sample_trajectory

    _check_ticks(args)
    load_policy(args.policy)
    print(bench_api(args.policy, sample_trajectory(args.seed), args.ticks, args.seed).table())
    return 0


def _backends(args: argparse.Namespace) -> int:
    from trifinger_hrl.experiments.bench import backends_table, bench_backends
    from trifinger_hrl.task import sample_trajectory

    _check_ticks(args)
    load_policy(args.policy)
    results = bench_backends(args.policy, sample_trajectory(args.seed), args.ticks)
    print(backends_table(results, args.policy))
    return 0


def _batch(args: argparse.Namespace) -> int:
    from trifinger_hrl.experiments.bench import TURN_TICKS, bench_batch

    _check_ticks(args)
    load_policy(args.policy)
    if args.batch < 1 or args.ticks < TURN_TICKS:
        raise CliInputError(
            f"--batch must be ≥ 1 and --ticks ≥ {TURN_TICKS}, got {args.batch}, {args.ticks}"
        )
    print(bench_batch(args.policy, args.batch, args.ticks, args.seed).table())
    return 0


def _engine(args: argparse.Namespace) -> int:
    from trifinger_hrl.experiments.engine_bench import bench_engine
    from trifinger_hrl.parallel import local_workers

    print(bench_engine(local_workers(args.workers, os.cpu_count() or 1)).table())
    return 0


MODES = {"tick": _tick, "api": _api, "backends": _backends, "batch": _batch, "engine": _engine}


def run(args: argparse.Namespace) -> int:
    return MODES[args.mode](args)
