"""``trifinger-hrl demo``: one seeded episode with a tracking plot and a video."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from trifinger_hrl.commands.common import add_policy, add_seed, add_steps, check_steps
from trifinger_hrl.planner.policies import load_policy
from trifinger_hrl.platform.safety import SIMULATION_SAFETY


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_policy(parser, settings=False)
    add_seed(parser, "trajectory seed")
    parser.add_argument("--out", default="demo", help="output folder (default demo/)")
    add_steps(parser)
    parser.add_argument("--no-video", action="store_true", help="skip the MP4")


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.platform.factory import make_platform
    from trifinger_hrl.plots.tracking import plot_tracking
    from trifinger_hrl.plots.video import VideoRecorder
    from trifinger_hrl.runtime.episode import run_episode
    from trifinger_hrl.task import sample_trajectory

    check_steps(args)
    policy = load_policy(args.policy)
    trajectory = sample_trajectory(args.seed)
    out = Path(args.out)
    recorder = None if args.no_video else VideoRecorder(trajectory)
    print(f"demo: policy '{args.policy}', trajectory seed {args.seed}, {args.steps} steps")
    start = time.perf_counter()
    result = run_episode(
        policy,
        trajectory,
        make_platform("pybullet"),
        n_steps=args.steps,
        on_tick=recorder,
        progress=True,
        safety_config=SIMULATION_SAFETY,
    )
    out.mkdir(parents=True, exist_ok=True)
    plot = plot_tracking(result.trace, out / "tracking.png", title=f"demo: {args.policy}")
    print(f"plot:  {plot}")
    if recorder is not None:
        print(f"video: {recorder.save(out / 'episode.mp4')}")
    print(f"wall time: {time.perf_counter() - start:.0f} s")
    print(f"score: {result.score:.1f}")
    return 0
