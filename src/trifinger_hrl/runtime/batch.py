"""N official episodes in lockstep: a batched platform, one batched policy, one safety layer.

Each tick steps every episode once, as ``EpisodeLoop`` steps one: tick ``k`` applies the
command computed from the observations of step ``k − 1`` (the first is a hold at the
default joint positions), every command passes the ``SafetyLayer`` (one row per
episode), and the score uses the camera pose at the step ``t`` the platform returns
(the true pose, not the noisy one the policy sees). The per-step costs are computed
once the episodes end, over arrays, with the official formula.

The platform is anything with ``step(torque (N, 9), position (N, 9)) -> t`` and
``robot_observation(t)``, ``camera_observation(t)``, ``true_camera_observation(t)``
returning ``RobotStates`` (with ``torque_Nm``) and ``CameraFrames``
(``platform.mujoco_batch.BatchedMujocoPlatform``); the policy has ``reset_batch``,
``act_batch``, ``drops_per_episode`` and ``phase_changes_of`` (``planner.learned.
ContactPlannerPolicy``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np
from tqdm import tqdm

from trifinger_hrl import robot
from trifinger_hrl.platform.arrays import CameraFrames
from trifinger_hrl.platform.command import clip_joint_targets, clip_torque
from trifinger_hrl.platform.safety import SafetyConfig, SafetyLayer
from trifinger_hrl.runtime.episode import (
    SATURATED_TORQUE_NM,
    EpisodeResult,
    EpisodeTrace,
    TickTimer,
    fractions,
)
from trifinger_hrl.task import Trajectory, step_costs


class BatchLoop:
    """N official episodes in lockstep that can be advanced in chunks (batched training
    stops at planner decisions and at its synchronisation points), as ``EpisodeLoop``
    advances one. ``run_batch`` runs one to the end.

    ``timer`` records each tick's platform and control time (``bench --batch``);
    ``after_tick(k)`` is called after tick ``k``, outside both.
    """

    def __init__(
        self,
        policy,
        trajectories: Sequence[Trajectory],
        platform,
        n_steps: int = robot.EPISODE_STEPS,
        *,
        safety_config: SafetyConfig,
        timer: TickTimer | None = None,
        after_tick: Callable[[int], None] | None = None,
    ) -> None:
        n = len(trajectories)
        if getattr(platform, "n", n) != n or getattr(policy, "n", n) != n:
            raise ValueError(
                f"{n} trajectories for a platform of {platform.n} and a policy of "
                f"{policy.n} episodes"
            )
        self.n, self.n_steps = n, n_steps
        self.policy, self.platform, self.trajectories = policy, platform, list(trajectories)
        self.timer, self.after_tick = timer, after_tick
        policy.reset_batch(self.trajectories)
        self.safety = SafetyLayer(safety_config, n)
        self.cube_pos_world_m = np.empty((n_steps, n, 3))  # the scored (true) camera position
        self.saturated_ticks = np.zeros((n, robot.N_FINGERS), dtype=int)
        self.camera: CameraFrames | None = None  # what the policy saw on the last tick
        self.k = 0  # ticks done
        self.wall_s = 0.0
        self._torque = np.zeros((n, robot.N_JOINTS))  # the first action: a hold
        self._position = np.tile(clip_joint_targets(robot.JOINT_POS_DEFAULT_RAD), (n, 1))

    @property
    def done(self) -> bool:
        return self.k >= self.n_steps

    def run(
        self,
        stop_k: int | None = None,
        stop_after_tick: Callable[[], bool] | None = None,
        progress: bool = False,
    ) -> None:
        """Advance to tick ``stop_k`` (default: the end), or until ``stop_after_tick()``."""
        stop_k = self.n_steps if stop_k is None else min(stop_k, self.n_steps)
        n, n_steps = self.n, self.n_steps
        platform, policy, safety = self.platform, self.policy, self.safety
        timer, after_tick = self.timer, self.after_tick
        bar = tqdm(total=(stop_k - self.k) * n, unit="step", unit_scale=True, disable=not progress)
        clock = time.perf_counter
        start, k0 = clock(), self.k
        while self.k < stop_k:
            k = self.k
            tick_start = clock()
            t = platform.step(self._torque, self._position)
            robots = platform.robot_observation(t)
            camera = platform.camera_observation(t)
            control_start = clock()
            self.cube_pos_world_m[k] = platform.true_camera_observation(t).position_m
            saturated = np.abs(robots.torque_Nm) >= SATURATED_TORQUE_NM
            self.saturated_ticks += saturated.reshape(n, robot.N_FINGERS, 3).any(axis=2)
            if t + 1 < n_steps:
                safe = safety.command_batch(t, robots, camera, policy.act_batch)
                self._torque = clip_torque(safe.torque_Nm)
                self._position = clip_joint_targets(safe.position_rad)
            if timer is not None:
                timer.add(control_start - tick_start, clock() - control_start)
            if after_tick is not None:
                after_tick(k)
            self.camera, self.k = camera, k + 1
            if k % 1000 == 999:
                bar.update(1000 * n)
            if stop_after_tick is not None and stop_after_tick():
                break
        self.wall_s += clock() - start
        bar.update((self.k - k0) * n - bar.n)
        bar.close()

    def results(self) -> list[EpisodeResult]:
        """One result per episode; each one's ``wall_s`` is its share of the batch's wall
        time (the batch time ÷ N)."""
        return [
            _result(
                self.policy,
                self.safety,
                i,
                self.trajectories[i],
                self.cube_pos_world_m[: self.k, i],
                self.saturated_ticks[i],
                self.k,
                self.wall_s / self.n,
            )
            for i in range(self.n)
        ]


def run_batch(
    policy,
    trajectories: Sequence[Trajectory],
    platform,
    n_steps: int = robot.EPISODE_STEPS,
    progress: bool = False,
    *,
    safety_config: SafetyConfig,
    timer: TickTimer | None = None,
    after_tick: Callable[[int], None] | None = None,
) -> list[EpisodeResult]:
    """Run ``len(trajectories)`` episodes of ``n_steps`` ticks together; one result each
    (see ``BatchLoop``)."""
    loop = BatchLoop(
        policy,
        trajectories,
        platform,
        n_steps,
        safety_config=safety_config,
        timer=timer,
        after_tick=after_tick,
    )
    loop.run(progress=progress)
    return loop.results()


def _result(policy, safety, i, trajectory, cube_pos_world_m, saturated_ticks, n_steps, wall_s):
    goal_world_m = trajectory.goals_of_steps(0, n_steps)
    cost = step_costs(goal_world_m, cube_pos_world_m)
    counts = safety.counts_of(i)
    return EpisodeResult(
        score=-sum(cost.tolist()),  # sequential sum, as the official replay adds
        steps=n_steps,
        wall_s=wall_s,
        commands_over_limits=counts.command_over_limits,
        drops=int(policy.drops_per_episode[i]),
        interventions=counts,
        trace=EpisodeTrace(cube_pos_world_m.copy(), goal_world_m, cost),
        phase_changes=tuple(policy.phase_changes_of(i)),
        saturated_fraction_per_finger=fractions(saturated_ticks, n_steps),
        clipped_fraction_per_finger=fractions(safety.clipped_ticks[i], n_steps),
    )
