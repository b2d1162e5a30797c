"""Run one official episode: the runner owns the loop, the policy only answers.

Tick ``k`` appends the action computed from the observations of step ``k − 1``
(the first is a hold at the default joint positions), as on the real robot where
an observation for step ``t`` exists only once the action for ``t`` is queued.
Every command passes the ``SafetyLayer``. The per-step cost (``task.step_costs``)
uses the camera's ``filtered_object_pose`` at the ``t`` that ``append_desired_action``
returns, exactly as the official replay does.

The loop follows the time index the platform returns, not its own tick count. The
real robot does not wait: when a command comes late it repeats the previous one and
the next index jumps. Such ticks are counted (``late_ticks``, ``skipped_steps``), the
skipped rows of the trace take the pose seen at the jump, and the episode ends at
its last time index however few ticks that took. In simulation time waits, so
every tick is one step.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from trifinger_hrl import robot
from trifinger_hrl.platform.command import JointCommand, to_platform_action
from trifinger_hrl.platform.safety import InterventionCounts, SafetyConfig, SafetyLayer
from trifinger_hrl.runtime.policy import Policy
from trifinger_hrl.task import Trajectory, step_costs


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
    cost: np.ndarray  # the loop's official cost per step; rows up to ``t`` are filled


TickHook = Callable[[Tick], None]
#: an applied joint torque at least this large counts as saturated [N·m]
SATURATED_TORQUE_NM = 0.99 * robot.TORQUE_LIMIT_NM


class TickTimer:
    """Per-tick ``perf_counter`` times of the loop's two halves (``bench`` reads them).

    ``platform_s``: ``append_desired_action`` plus reading the observations;
    ``control_s``: the safety layer around ``policy.act`` plus ``to_platform_action``.
    """

    def __init__(self, n_ticks: int) -> None:
        self.platform_s = np.zeros(n_ticks)
        self.control_s = np.zeros(n_ticks)
        self.n = 0

    def add(self, platform_s: float, control_s: float) -> None:
        self.platform_s[self.n], self.control_s[self.n] = platform_s, control_s
        self.n += 1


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
    drops: int  # cube drops or lost contacts
    interventions: InterventionCounts
    trace: EpisodeTrace
    #: ``(time [s], phase)`` at each change of what the policy did (``Policy.phase_changes``)
    phase_changes: tuple[tuple[float, str], ...]
    #: fraction of ticks on which finger i's applied torque (the observation's) saturated
    saturated_fraction_per_finger: tuple[float, float, float]
    #: fraction of ticks on which the safety layer clipped finger i's commanded torque
    clipped_fraction_per_finger: tuple[float, float, float]
    late_ticks: int = 0  # ticks whose time index jumped (real time only)
    skipped_steps: int = 0  # time steps the robot ran on a repeated command


class EpisodeLoop:
    """An official episode that can be advanced in chunks (the planner env stops at decisions).

    ``run_episode`` runs one to the end; ``HighLevelEnv`` advances it from one
    planner decision to the next. Both therefore step, command and score alike.
    """

    def __init__(
        self,
        policy: Policy,
        trajectory: Trajectory,
        platform,
        n_steps: int = robot.EPISODE_STEPS,
        on_tick: TickHook | None = None,
        *,
        safety_config: SafetyConfig,
        score: bool = True,
        timer: TickTimer | None = None,
    ) -> None:
        self.policy = policy
        self.timer = timer
        self.trajectory = trajectory
        self.platform = platform
        self.n_steps = n_steps
        self.on_tick = on_tick
        self.score = score
        policy.reset(trajectory)
        self.safety = SafetyLayer(safety_config)
        self.cube_pos_world_m = np.empty((n_steps, 3))
        self.cost = np.zeros(n_steps)
        self.goal_world_m = trajectory.goals_of_steps(0, n_steps)  # active goal per step
        self.k = 0  # time steps done: the next time index expected
        self.last_t = -1  # time index of the last tick
        self.ticks = 0  # ticks of this loop (fewer than time steps when it was late)
        self.late_ticks = 0  # ticks whose time index jumped: the robot did not wait for us
        self.skipped_steps = 0  # time steps the robot ran on a repeated action
        self.wall_s = 0.0
        self.saturated_ticks_per_finger = np.zeros(robot.N_FINGERS, dtype=int)
        self._action = to_platform_action(platform, JointCommand.hold())

    @property
    def done(self) -> bool:
        return self.k >= self.n_steps

    def run(
        self,
        stop_k: int | None = None,
        stop_after_tick: Callable[[], bool] | None = None,
        progress: bool = False,
    ) -> None:
        """Advance to time step ``stop_k`` (default: the end), or until ``stop_after_tick()``."""
        stop_k = self.n_steps if stop_k is None else min(stop_k, self.n_steps)
        platform, policy, safety = self.platform, self.policy, self.safety
        true_camera = getattr(platform, "get_true_camera_observation", None)
        act_batch = getattr(policy, "act_batch", None)  # a policy that answers arrays
        bar = tqdm(
            total=stop_k - self.k,
            unit="step",
            unit_scale=True,
            disable=not progress,
            mininterval=1.0,
        )
        timer, clock = self.timer, time.perf_counter
        start, k0 = clock(), self.k
        while self.k < stop_k:
            if timer is not None:
                tick_start = clock()
            t = platform.append_desired_action(self._action)
            robot_obs = platform.get_robot_observation(t)
            camera_obs = platform.get_camera_observation(t)
            if timer is not None:
                platform_s = clock() - tick_start
            scored_obs = camera_obs if true_camera is None else true_camera(t)
            last = min(t, self.n_steps - 1)
            if t > self.k:  # late: the robot ran steps k … t − 1 on our previous action
                self.late_ticks += 1
                self.skipped_steps += t - self.k
            rows = slice(self.k, last + 1)  # those rows get the pose seen now
            self.cube_pos_world_m[rows] = scored_obs.filtered_object_pose.position
            if self.score:
                self.cost[rows] = step_costs(self.goal_world_m[rows], self.cube_pos_world_m[rows])
            saturated = np.abs(robot_obs.torque) >= SATURATED_TORQUE_NM
            self.saturated_ticks_per_finger += saturated.reshape(robot.N_FINGERS, 3).any(axis=1)
            self.ticks += 1
            command = None
            if t + 1 < self.n_steps:
                if timer is not None:
                    control_start = clock()
                if act_batch is None:
                    command = safety.command(t, robot_obs, camera_obs, policy.act)
                else:
                    command = safety.command_one(t, robot_obs, camera_obs, act_batch)
                self._action = to_platform_action(platform, command)
                if timer is not None:
                    timer.add(platform_s, clock() - control_start)
            if self.on_tick is not None:
                self.on_tick(
                    Tick(t, platform, robot_obs, camera_obs, command, policy, safety, self.cost)
                )
            previous, self.k, self.last_t = self.k, last + 1, t
            if self.k // 1000 > previous // 1000:
                bar.update(1000 * (self.k // 1000 - previous // 1000))
            if stop_after_tick is not None and stop_after_tick():
                break
        self.wall_s += clock() - start
        bar.update(self.k - k0 - bar.n)
        bar.close()

    def result(self) -> EpisodeResult:
        """The episode's result over the ticks done so far."""
        k = self.k
        trace = EpisodeTrace(
            cube_pos_world_m=self.cube_pos_world_m[:k],
            goal_world_m=self.goal_world_m[:k],
            cost=self.cost[:k],
        )
        ticks = max(self.ticks, 1)
        return EpisodeResult(
            score=-sum(self.cost[:k].tolist()),  # sequential sum, as the official replay adds
            steps=k,
            wall_s=self.wall_s,
            commands_over_limits=self.safety.counts.command_over_limits,
            drops=self.policy.drops,
            interventions=self.safety.counts,
            trace=trace,
            phase_changes=tuple(self.policy.phase_changes),
            saturated_fraction_per_finger=fractions(self.saturated_ticks_per_finger, ticks),
            clipped_fraction_per_finger=fractions(
                self.safety.torque_clipped_ticks_per_finger, ticks
            ),
            late_ticks=self.late_ticks,
            skipped_steps=self.skipped_steps,
        )


def fractions(counts: np.ndarray, ticks: int) -> tuple[float, float, float]:
    return tuple(float(c) / ticks for c in counts)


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
    A platform with ``get_true_camera_observation`` (``RandomizedPlatform``) is scored
    on the true cube pose, not on the noisy one the policy sees.
    """
    loop = EpisodeLoop(
        policy, trajectory, platform, n_steps, on_tick, safety_config=safety_config, score=score
    )
    loop.run(progress=progress)
    return loop.result()
