"""One official episode on a platform with the official interface: the loop of
``runtime.batch`` with one row.

``run_episode`` wraps the platform (PyBullet, ``RandomizedPlatform``, the MuJoCo facade
or the real robot's frontend) in a ``FrontendBatch`` and the policy, where it answers
only the official observation objects (``Policy.act``), in an ``ObservationPolicy``;
then ``BatchLoop`` runs it as it runs N MuJoCo episodes.
"""

from __future__ import annotations

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.platform.arrays import CameraFrames, JointCommands, RobotStates
from trifinger_hrl.platform.frontend import FrontendBatch
from trifinger_hrl.platform.safety import SafetyConfig, answer_as_batch
from trifinger_hrl.runtime.batch import BatchLoop, TickHook, TickTimer
from trifinger_hrl.runtime.policy import Policy
from trifinger_hrl.runtime.results import EpisodeResult
from trifinger_hrl.task import Trajectory


class ObservationPolicy:
    """A one-episode ``Policy`` as a batch policy of one: ``act_batch`` hands it the
    frontend's official observation objects of the step."""

    n = 1

    def __init__(self, policy: Policy, frontend: FrontendBatch) -> None:
        self.policy, self.frontend = policy, frontend

    def reset_batch(self, trajectories) -> None:
        self.policy.reset(trajectories[0])

    def act_batch(self, t: int, robots: RobotStates, camera: CameraFrames) -> JointCommands:
        frontend = self.frontend
        answer = self.policy.act(
            t, frontend.robot_observation_obj, frontend.camera_observation_obj
        )  # not through ``one_episode_act``: a closure per tick costs ~0.5 µs
        return answer_as_batch(answer)

    @property
    def drops_per_episode(self) -> np.ndarray:
        return np.array([self.policy.drops])

    def phase_changes_of(self, episode: int) -> list[tuple[float, str]]:
        return self.policy.phase_changes


def episode_loop(
    policy: Policy,
    trajectory: Trajectory,
    platform,
    n_steps: int = robot.EPISODE_STEPS,
    on_tick: TickHook | None = None,
    *,
    safety_config: SafetyConfig,
    timer: TickTimer | None = None,
    score: bool = True,
) -> BatchLoop:
    """The loop of one episode of ``policy`` on ``platform`` (official interface), to be
    advanced in chunks (``HighLevelEnv`` stops at planner decisions)."""
    frontend = FrontendBatch(platform)
    has_batch = hasattr(policy, "act_batch") and getattr(policy, "n", 1) == 1
    return BatchLoop(
        policy,
        [trajectory],
        frontend,
        n_steps,
        safety_config=safety_config,
        timer=timer,
        on_tick=on_tick,
        batch_policy=None if has_batch else ObservationPolicy(policy, frontend),
        score=score,
    )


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
    """Run ``n_steps`` steps of ``policy`` on ``platform``; score them officially if ``score``.

    ``safety_config`` has no default on purpose: the real robot needs ``SafetyConfig()``
    (watchdog enforced), the simulator ``SIMULATION_SAFETY`` (deterministic results).
    A platform with ``get_true_camera_observation`` (``RandomizedPlatform``) is scored
    on the true cube pose, not on the noisy one the policy sees.
    """
    loop = episode_loop(
        policy, trajectory, platform, n_steps, on_tick, safety_config=safety_config, score=score
    )
    loop.run(progress=progress)
    return loop.results()[0]
