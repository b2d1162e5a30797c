"""Run one official episode: the runner owns the loop, the policy only answers.

Tick ``k`` appends the action computed from the observations of step ``k − 1``
(the first is a hold at the default joint positions), as on the real robot where
an observation for step ``t`` exists only once the action for ``t`` is queued.
Every command passes the ``SafetyLayer``. The per-step cost uses the camera's
``filtered_object_pose`` at the ``t`` that ``append_desired_action`` returns,
exactly as the official replay does.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from trifinger_hrl import robot
from trifinger_hrl.planner.policies import Policy
from trifinger_hrl.platform.command import JointCommand, to_platform_action
from trifinger_hrl.platform.safety import InterventionCounts, SafetyConfig, SafetyLayer
from trifinger_hrl.task import Trajectory, step_cost


@dataclass(frozen=True)
class Tick:
    """What a tick hook sees: the observations of step ``t`` and the command they gave."""

    t: int
    platform: object
    robot_observation: object
    camera_observation: object
    command: JointCommand | None  # None on the episode's last step (nothing is sent)
    policy: Policy
    safety: SafetyLayer


TickHook = Callable[[Tick], None]


@dataclass(frozen=True)
class EpisodeTrace:
    """Per-step record of an episode (row ``t`` is step ``t``)."""

    cube_pos_world_m: np.ndarray  # camera (filtered) cube position [m], (T, 3)
    goal_world_m: np.ndarray  # active goal [m], (T, 3)
    cost: np.ndarray  # official cost per step, (T,)

    @property
    def time_s(self) -> np.ndarray:
        return np.arange(len(self.cost)) * robot.CONTROL_DT_S


@dataclass(frozen=True)
class EpisodeResult:
    score: float  # −Σ cost, the official figure
    steps: int
    wall_s: float  # wall-clock time of the loop [s]
    commands_over_limits: int  # policy commands outside trifingerpro_limits (then clipped)
    drops: int  # cube drops or lost contacts the policy recovered from
    interventions: InterventionCounts
    trace: EpisodeTrace


def run_episode(
    policy: Policy,
    trajectory: Trajectory,
    platform,
    n_steps: int = robot.EPISODE_STEPS,
    on_tick: TickHook | None = None,
    progress: bool = False,
    *,
    safety_config: SafetyConfig,
    score: bool = True,
) -> EpisodeResult:
    """Run ``n_steps`` ticks of ``policy`` on ``platform``; score them officially if ``score``.

    ``safety_config`` has no default on purpose: the real robot needs ``SafetyConfig()``
    (watchdog enforced), the simulator ``SIMULATION_SAFETY`` (deterministic results).
    """
    official = trajectory.to_official()
    policy.reset(trajectory)
    safety = SafetyLayer(safety_config)
    cube_pos = np.empty((n_steps, 3))
    cost = np.zeros(n_steps)
    action = to_platform_action(platform, JointCommand.hold())
    bar = tqdm(total=n_steps, unit="step", unit_scale=True, disable=not progress, mininterval=1.0)
    start = time.perf_counter()
    for k in range(n_steps):
        t = platform.append_desired_action(action)
        robot_obs = platform.get_robot_observation(t)
        camera_obs = platform.get_camera_observation(t)
        cube_pos[k] = camera_obs.filtered_object_pose.position
        if score:
            cost[k] = step_cost(official, t, cube_pos[k])
        command = None
        if k + 1 < n_steps:
            now_s = platform.get_timestamp_ms(t) / 1000.0
            command = safety.command(t, now_s, robot_obs, camera_obs, policy.act)
            action = to_platform_action(platform, command)
        if on_tick is not None:
            on_tick(Tick(t, platform, robot_obs, camera_obs, command, policy, safety))
        if k % 1000 == 999:
            bar.update(1000)
    bar.update(n_steps - bar.n)
    bar.close()
    wall_s = time.perf_counter() - start
    goals = trajectory.goals_world_m[
        np.searchsorted(trajectory.start_steps, np.arange(n_steps), side="right") - 1
    ]
    trace = EpisodeTrace(cube_pos_world_m=cube_pos, goal_world_m=goals, cost=cost)
    return EpisodeResult(
        score=-sum(cost.tolist()),  # sequential sum, as the official replay adds
        steps=n_steps,
        wall_s=wall_s,
        commands_over_limits=safety.counts.command_over_limits,
        drops=policy.drops,
        interventions=safety.counts,
        trace=trace,
    )
