"""Batched rollouts: E episodes on MuJoCo, N at a time, in lockstep (``trifinger-hrl rollout``).

Each batch is one ``BatchedMujocoPlatform`` of N episodes (trajectory ``seed + k`` and,
with ``dynamics="perturbed"``, the perturbation ``evaluate`` draws for that seed) driven
by one policy of N episodes with ``ClosedFormKinematics``, through ``run_batch``. An
episode scores the same in any batch (MuJoCo steps deterministically and the
controller's rows never mix), so the batch size only changes the speed.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.control.finger_chain import ClosedFormKinematics
from trifinger_hrl.evaluation.dynamics import check_dynamics, episode_dynamics
from trifinger_hrl.planner.policies import load_policy, simulation_safety
from trifinger_hrl.platform.mujoco_batch import BatchedMujocoPlatform
from trifinger_hrl.runtime.batch import BatchLoop, TickHook, run_batch
from trifinger_hrl.runtime.results import EpisodeResult
from trifinger_hrl.task import sample_trajectory


@dataclass(frozen=True)
class BatchLine:
    """What one finished batch reports."""

    first_seed: int
    results: tuple[EpisodeResult, ...]
    wall_s: float  # this batch, platform and policy set-up included

    @property
    def env_steps_per_s(self) -> float:
        return sum(r.steps for r in self.results) / self.wall_s


@dataclass(frozen=True)
class RolloutResult:
    seeds: tuple[int, ...]
    results: tuple[EpisodeResult, ...]
    wall_s: float  # the whole rollout, from the first set-up to the last result

    @property
    def mean_score(self) -> float:
        return float(np.mean([r.score for r in self.results]))

    @property
    def env_steps_per_s(self) -> float:
        """Controlled steps of all episodes ÷ wall time."""
        return sum(r.steps for r in self.results) / self.wall_s


def seeded_batch_loop(
    seeds: Sequence[int],
    policy: str,
    settings: tuple[str, ...] = (),
    dynamics: str = "nominal",
    n_steps: int = robot.EPISODE_STEPS,
    on_tick: TickHook | None = None,
) -> BatchLoop:
    """The episodes of ``seeds`` (``sample_trajectory`` of each, with that seed's
    ``dynamics``) as one lockstep MuJoCo batch of ``policy``, not yet run."""
    return BatchLoop(
        load_policy(policy, settings, n=len(seeds), kinematics=ClosedFormKinematics()),
        [sample_trajectory(s) for s in seeds],
        BatchedMujocoPlatform([episode_dynamics(dynamics, s) for s in seeds]),
        n_steps,
        safety_config=simulation_safety(settings),
        on_tick=on_tick,
    )


def rollout(
    policy: str,
    episodes: int,
    batch: int,
    n_steps: int = robot.EPISODE_STEPS,
    seed: int = 0,
    dynamics: str = "nominal",
    settings: tuple[str, ...] = (),
    progress: bool = False,
    on_batch: Callable[[BatchLine], None] | None = None,
) -> RolloutResult:
    """Run ``episodes`` episodes of ``n_steps`` ticks, ``batch`` at a time."""
    if episodes < 1 or batch < 1 or n_steps < 1:
        raise ValueError(
            f"episodes, batch and steps must be ≥ 1, got {episodes}, {batch}, {n_steps}"
        )
    check_dynamics(dynamics)
    start = time.perf_counter()
    kinematics = ClosedFormKinematics()
    policies = {}  # one per batch size, reused (reset_batch starts its episodes afresh)
    results: list[EpisodeResult] = []
    seeds = list(range(seed, seed + episodes))
    for first in range(0, episodes, batch):
        batch_start = time.perf_counter()
        batch_seeds = seeds[first : first + batch]
        n = len(batch_seeds)
        if n not in policies:
            policies[n] = load_policy(policy, settings, n=n, kinematics=kinematics)
        platform = BatchedMujocoPlatform([episode_dynamics(dynamics, s) for s in batch_seeds])
        trajectories = [sample_trajectory(s) for s in batch_seeds]
        batch_results = run_batch(
            policies[n],
            trajectories,
            platform,
            n_steps,
            progress=progress,
            safety_config=simulation_safety(settings),
        )
        results.extend(batch_results)
        if on_batch is not None:
            on_batch(
                BatchLine(batch_seeds[0], tuple(batch_results), time.perf_counter() - batch_start)
            )
    return RolloutResult(tuple(seeds), tuple(results), time.perf_counter() - start)
