"""``trifinger-hrl run``: one episode on the real robot (or a simulator), the job of
``./run``. The robot's core install runs it: nothing here needs an extra."""

from __future__ import annotations

import argparse
from pathlib import Path

from trifinger_hrl.commands.common import CliInputError, add_policy, add_steps, check_steps
from trifinger_hrl.planner.policies import load_policy
from trifinger_hrl.platform.factory import BACKENDS, check_backend
from trifinger_hrl.platform.safety import SIMULATION_SAFETY, SafetyConfig
from trifinger_hrl.task import load_trajectory


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("trajectory", nargs="?", help="JSON string or file (default: ./goal.json)")
    parser.add_argument(
        "--backend",
        default="real",
        metavar="{" + ",".join(BACKENDS) + "}",
        help="real (default), pybullet or mujoco",
    )
    add_policy(parser, settings=False)
    parser.add_argument("--log", default="run_log.npz", help="tick log (default run_log.npz)")
    parser.add_argument("--action-log", help="sim only: also store the platform's action log")
    add_steps(parser)


def _trajectory(argument: str | None):
    if argument is not None:
        return load_trajectory(argument)
    goal_file = Path.cwd() / "goal.json"
    if not goal_file.is_file():
        raise CliInputError(f"no trajectory given and no goal.json in {Path.cwd()}")
    return load_trajectory(goal_file)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from trifinger_hrl.platform.factory import make_platform
    from trifinger_hrl.runtime.episode import run_episode
    from trifinger_hrl.runtime.tick_log import TickLogger

    check_steps(args)
    check_backend(args.backend)
    trajectory = _trajectory(args.trajectory)
    policy = load_policy(args.policy)
    log_path = Path(args.log)
    if not log_path.parent.is_dir():
        raise CliInputError(f"folder for the log does not exist: {log_path.parent}")
    simulated = args.backend != "real"
    if not simulated and hasattr(policy, "search_in_worker"):
        policy.search_in_worker()  # the robot does not wait: a slow search runs beside it
    if args.action_log and not simulated:
        raise CliInputError("--action-log is only for the simulators (the robot logs by itself)")
    platform = make_platform(args.backend)
    logger = TickLogger(args.steps)
    print(f"run: backend '{args.backend}', policy '{args.policy}', {args.steps} ticks")
    result = run_episode(
        policy,
        trajectory,
        platform,
        n_steps=args.steps,
        on_tick=logger,
        progress=True,
        safety_config=SIMULATION_SAFETY if simulated else SafetyConfig(),
        score=simulated,
    )
    print(f"log: {logger.save(log_path)}")
    if args.action_log:
        platform.store_action_log(args.action_log)
        print(f"action log: {args.action_log}")
    final_error = np.linalg.norm(result.trace.cube_pos_world_m[-1] - result.trace.goal_world_m[-1])
    print(f"safety interventions: {result.interventions.summary()}")
    print(
        f"late ticks: {result.late_ticks} "
        f"({result.skipped_steps} time steps ran on a repeated command)"
    )
    print(f"drops: {result.drops}")
    print(f"final distance to the last goal: {final_error * 1000:.1f} mm")
    if simulated:
        print(f"score: {result.score:.1f}")
    return 0
