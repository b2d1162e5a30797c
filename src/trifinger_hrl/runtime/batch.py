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
    """Run ``len(trajectories)`` episodes of ``n_steps`` ticks together; one result each.

    Each result's ``wall_s`` is its share of the batch's wall time (the batch time ÷ N).
    ``timer`` records each tick's platform and control time (``bench --batch``);
    ``after_tick(k)`` is called after tick ``k``, outside both.
    """
    n = len(trajectories)
    if getattr(platform, "n", n) != n or getattr(policy, "n", n) != n:
        raise ValueError(
            f"{n} trajectories for a platform of {platform.n} and a policy of {policy.n} episodes"
        )
    policy.reset_batch(trajectories)
    safety = SafetyLayer(safety_config, n)
    cube_pos_world_m = np.empty((n_steps, n, 3))  # the scored (true) camera position
    saturated_ticks = np.zeros((n, robot.N_FINGERS), dtype=int)
    torque = np.zeros((n, robot.N_JOINTS))  # the first action: a hold
    position = np.tile(clip_joint_targets(robot.JOINT_POS_DEFAULT_RAD), (n, 1))
    bar = tqdm(total=n_steps * n, unit="step", unit_scale=True, disable=not progress)
    clock = time.perf_counter
    start = clock()
    for k in range(n_steps):
        tick_start = clock()
        t = platform.step(torque, position)
        robots = platform.robot_observation(t)
        camera = platform.camera_observation(t)
        control_start = clock()
        cube_pos_world_m[k] = platform.true_camera_observation(t).position_m
        saturated = np.abs(robots.torque_Nm) >= SATURATED_TORQUE_NM
        saturated_ticks += saturated.reshape(n, robot.N_FINGERS, 3).any(axis=2)
        if t + 1 < n_steps:
            safe = safety.command_batch(t, robots, camera, policy.act_batch)
            torque = clip_torque(safe.torque_Nm)
            position = clip_joint_targets(safe.position_rad)
        if timer is not None:
            timer.add(control_start - tick_start, clock() - control_start)
        if after_tick is not None:
            after_tick(k)
        if k % 1000 == 999:
            bar.update(1000 * n)
    wall_s = time.perf_counter() - start
    bar.update(n_steps * n - bar.n)
    bar.close()
    return [
        _result(
            policy,
            safety,
            i,
            trajectories[i],
            cube_pos_world_m[:, i],
            saturated_ticks[i],
            n_steps,
            wall_s / n,
        )
        for i in range(n)
    ]


def _result(policy, safety, i, trajectory, cube_pos_world_m, saturated_ticks, n_steps, wall_s):
    index = np.searchsorted(trajectory.start_steps, np.arange(n_steps), side="right")
    goal_world_m = trajectory.goals_world_m[index - 1]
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
