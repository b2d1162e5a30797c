"""The episode loop: N official episodes in lockstep, one policy, one safety layer.

Every run goes through ``BatchLoop``: N MuJoCo episodes on a ``BatchedMujocoPlatform``,
and one episode on PyBullet or on the real robot as a batch of one
(``platform.frontend.FrontendBatch``, see ``runtime.episode.run_episode``).

Tick ``k`` applies the command computed from the observations of step ``k − 1`` (the
first is a hold at the default joint positions), as on the real robot where an
observation for step ``t`` exists only once the action for ``t`` is queued. Every
command passes the ``SafetyLayer`` (one row per episode). The score uses the camera
pose at the step ``t`` the platform returns (the true pose, not the noisy one the
policy sees), with the official per-step cost (``task.step_costs``), computed over
arrays once the episodes end.

The loop follows the time index the platform returns, not its own tick count. The
real robot does not wait: when a command comes late it repeats the previous one and
the next index jumps. Such ticks are counted (``late_ticks``, ``skipped_steps``), the
skipped rows take the pose seen at the jump, and the episode ends at its last time
index however few ticks that took. In simulation time waits, so every tick is one step.

The platform has ``step(torque (N, 9), position (N, 9)) -> t``, ``robot_observation(t)``
(``RobotObservations``), ``camera_observation(t)`` and ``true_camera_observation(t)``
(``CameraFrames``); the policy has ``n``, ``reset_batch``, ``act_batch``,
``drops_per_episode`` and ``phase_changes_of`` (``planner.learned.ContactPlannerPolicy``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from trifinger_hrl import robot
from trifinger_hrl.flags import any_true
from trifinger_hrl.platform.arrays import CameraFrames, JointCommands, RobotObservations
from trifinger_hrl.platform.command import clip_joint_targets
from trifinger_hrl.platform.safety import SafetyConfig, SafetyLayer
from trifinger_hrl.runtime.results import EpisodeResult, EpisodeTrace, fractions
from trifinger_hrl.task import Trajectory, step_costs

#: an applied joint torque at least this large counts as saturated [N·m]
SATURATED_TORQUE_NM = 0.99 * robot.TORQUE_LIMIT_NM


@dataclass(frozen=True)
class Tick:
    """What a tick hook sees after a tick: the observations of time step ``t`` and the
    commands they gave (row ``i``: episode ``i``; one episode is row 0)."""

    t: int
    robots: RobotObservations
    camera: CameraFrames  # what the policy saw
    commands: JointCommands | None  # None on the episode's last step (nothing is sent)
    loop: BatchLoop

    @property
    def platform(self):
        return self.loop.platform

    @property
    def policy(self):
        return self.loop.policy

    @property
    def safety(self) -> SafetyLayer:
        return self.loop.safety

    @property
    def cost(self) -> np.ndarray:
        """(steps, N) official cost per step; rows up to ``t`` are filled (on first read)."""
        return self.loop.cost_through(min(self.t, self.loop.n_steps - 1))


TickHook = Callable[[Tick], None]


class TickTimer:
    """Per-tick ``perf_counter`` times of the loop's two halves (``bench`` reads them).

    ``platform_s``: the platform's step and observations (for a ``FrontendBatch``, only
    the official platform's own calls); ``control_s``: the rest of the tick, the safety
    layer around the policy included.
    """

    def __init__(self, n_ticks: int) -> None:
        self.platform_s = np.zeros(n_ticks)
        self.control_s = np.zeros(n_ticks)
        self.n = 0

    def add(self, platform_s: float, control_s: float) -> None:
        self.platform_s[self.n], self.control_s[self.n] = platform_s, control_s
        self.n += 1


class BatchLoop:
    """N official episodes in lockstep that can be advanced in chunks (training stops at
    planner decisions and at its synchronisation points). ``run_batch`` runs one to the end.

    ``timer`` records each tick's platform and control time (``bench``); ``on_tick`` is
    called after each tick with a ``Tick``, outside both.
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
        on_tick: TickHook | None = None,
        batch_policy=None,
        score: bool = True,
    ) -> None:
        """``batch_policy`` answers for ``policy`` when that has no ``act_batch`` (a
        one-episode policy behind ``runtime.episode.ObservationPolicy``). Without
        ``score`` the results' costs are zero (the real robot's core install has not the
        official scoring code)."""
        n = len(trajectories)
        self.batch_policy = policy if batch_policy is None else batch_policy
        if getattr(platform, "n", n) != n or getattr(self.batch_policy, "n", n) != n:
            raise ValueError(
                f"{n} trajectories for a platform of {platform.n} and a policy of "
                f"{self.batch_policy.n} episodes"
            )
        self.n, self.n_steps = n, n_steps
        self.policy, self.platform, self.trajectories = policy, platform, list(trajectories)
        self.timer, self.on_tick, self.score = timer, on_tick, score
        self.batch_policy.reset_batch(self.trajectories)
        self.safety = SafetyLayer(safety_config, n)
        self.cube_pos_world_m = np.empty((n_steps, n, 3))  # the scored (true) camera position
        self.saturated_ticks = np.zeros((n, robot.N_FINGERS), dtype=int)
        self.camera: CameraFrames | None = None  # what the policy saw on the last tick
        self.k = 0  # time steps done: the next time index expected
        self.ticks = 0  # ticks of this loop (fewer than time steps when it was late)
        self.late_ticks = 0  # ticks whose time index jumped: the robot did not wait for us
        self.skipped_steps = 0  # time steps the robot ran on a repeated action
        self.wall_s = 0.0
        self._cost = np.zeros((n_steps, n))
        self._scored_k = 0  # rows of ``_cost`` filled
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
        """Advance to time step ``stop_k`` (default: the end), or until ``stop_after_tick()``."""
        stop_k = self.n_steps if stop_k is None else min(stop_k, self.n_steps)
        n, n_steps = self.n, self.n_steps
        platform, safety, act = self.platform, self.safety, self.batch_policy.act_batch
        timer, on_tick = self.timer, self.on_tick
        official_s = hasattr(platform, "official_s")  # the frontend times its own calls
        bar = tqdm(
            total=(stop_k - self.k) * n,
            unit="step",
            unit_scale=True,
            disable=not progress,
            mininterval=1.0,
        )
        clock = time.perf_counter
        start, k0 = clock(), self.k
        while self.k < stop_k:
            k = self.k
            tick_start = clock()
            t = platform.step(self._torque, self._position)
            robots = platform.robot_observation(t)
            camera = platform.camera_observation(t)
            platform_s = platform.official_s if official_s else clock() - tick_start
            last = min(t, n_steps - 1)
            if t > k:  # late: the robot ran steps k … t − 1 on our previous action
                self.late_ticks += 1
                self.skipped_steps += t - k
            self.cube_pos_world_m[k : last + 1] = platform.true_camera_observation(t).position_m
            saturated = np.abs(robots.torque_Nm) >= SATURATED_TORQUE_NM
            if any_true(saturated):
                self.saturated_ticks += saturated.reshape(n, robot.N_FINGERS, 3).any(axis=2)
            self.ticks += 1
            safe = None
            if t + 1 < n_steps:
                # within the limits: the safety layer clips every command it gives
                safe = safety.command_batch(t, robots, camera, act)
                self._torque, self._position = safe.arrays()
                if timer is not None:
                    timer.add(platform_s, clock() - tick_start - platform_s)
            self.camera, self.k = camera, last + 1
            if on_tick is not None:
                on_tick(Tick(t, robots, camera, safe, self))
            if self.k // 1000 > k // 1000:
                bar.update(1000 * n * (self.k // 1000 - k // 1000))
            if stop_after_tick is not None and stop_after_tick():
                break
        self.wall_s += clock() - start
        bar.update((self.k - k0) * n - bar.n)
        bar.close()

    def cost_through(self, t: int) -> np.ndarray:
        """(steps, N) official cost per step, rows ``0 … t`` filled (each row once)."""
        if t >= self._scored_k:
            rows = slice(self._scored_k, t + 1)
            for i, trajectory in enumerate(self.trajectories):
                goals = trajectory.goals_of_steps(rows.start, rows.stop)
                self._cost[rows, i] = step_costs(goals, self.cube_pos_world_m[rows, i])
            self._scored_k = t + 1
        return self._cost

    def results(self) -> list[EpisodeResult]:
        """One result per episode over the steps done so far; each one's ``wall_s`` is
        its share of the batch's wall time (the batch time ÷ N)."""
        k, ticks = self.k, max(self.ticks, 1)
        policy, safety = self.batch_policy, self.safety
        results = []
        for i, trajectory in enumerate(self.trajectories):
            goal_world_m = trajectory.goals_of_steps(0, k)
            cube_pos_world_m = self.cube_pos_world_m[:k, i]
            cost = step_costs(goal_world_m, cube_pos_world_m) if self.score else np.zeros(k)
            counts = safety.counts_of(i)
            results.append(
                EpisodeResult(
                    score=-sum(cost.tolist()),  # sequential sum, as the official replay adds
                    steps=k,
                    wall_s=self.wall_s / self.n,
                    commands_over_limits=counts.command_over_limits,
                    drops=int(policy.drops_per_episode[i]),
                    interventions=counts,
                    trace=EpisodeTrace(cube_pos_world_m.copy(), goal_world_m, cost),
                    phase_changes=tuple(policy.phase_changes_of(i)),
                    saturated_fraction_per_finger=fractions(self.saturated_ticks[i], ticks),
                    clipped_fraction_per_finger=fractions(safety.clipped_ticks[i], ticks),
                    late_ticks=self.late_ticks,
                    skipped_steps=self.skipped_steps,
                )
            )
        return results


def run_batch(
    policy,
    trajectories: Sequence[Trajectory],
    platform,
    n_steps: int = robot.EPISODE_STEPS,
    progress: bool = False,
    *,
    safety_config: SafetyConfig,
    timer: TickTimer | None = None,
    on_tick: TickHook | None = None,
) -> list[EpisodeResult]:
    """Run ``len(trajectories)`` episodes of ``n_steps`` steps together; one result each
    (see ``BatchLoop``)."""
    loop = BatchLoop(
        policy,
        trajectories,
        platform,
        n_steps,
        safety_config=safety_config,
        timer=timer,
        on_tick=on_tick,
    )
    loop.run(progress=progress)
    return loop.results()
