"""The one evaluation of a planner in training: its official score on fixed episodes.

Both training paths call it: PyBullet training on its ``--eval-seeds`` after every
``--eval-every`` decisions, batched MuJoCo training for the final model (the rounds'
evaluation rows run the same decision process beside the training rows). Every
decision is the planner's answer to the observation (the deterministic actor), and the
episodes are those ``HighLevelEnv.reset(seed=s)`` draws for each seed ``s``. MuJoCo runs
the episodes in lockstep, one ``BatchedMujocoPlatform``; PyBullet one at a time.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from trifinger_hrl.planner.learned import ContactPlannerPolicy
from trifinger_hrl.platform.factory import make_platform
from trifinger_hrl.platform.frontend import FrontendBatch
from trifinger_hrl.platform.randomized import cube_mass_and_mu
from trifinger_hrl.training.decisions import DecisionProcess
from trifinger_hrl.training.env import EpisodeDraw, PlannerEnvConfig
from trifinger_hrl.training.training_log import EpisodeSummary

Planner = Callable[[np.ndarray], np.ndarray]  # observation (float32) → action in [−1, 1]⁶


def evaluate_planner(
    planner: Planner,
    config: PlannerEnvConfig,
    draws: Sequence[EpisodeDraw],
    kinematics=None,
) -> tuple[EpisodeSummary, ...]:
    """One summary per episode of ``draws`` (their order), ``planner`` deciding."""
    episodes = [draw.draw(config) for draw in draws]
    if not episodes:
        return ()
    if config.backend == "mujoco":
        from trifinger_hrl.platform.mujoco_batch import BatchedMujocoPlatform

        platform = BatchedMujocoPlatform([dynamics for _, dynamics in episodes])
        return _run(planner, config, episodes, platform, kinematics)
    return tuple(
        summary
        for episode in episodes
        for summary in _run(
            planner,
            config,
            [episode],
            FrontendBatch(make_platform(config.backend, episode[1], keep_action_log=False)),
            kinematics,
        )
    )


def _run(planner, config, episodes, platform, kinematics) -> tuple[EpisodeSummary, ...]:
    n = len(episodes)
    policy = ContactPlannerPolicy(None, config.skill, n=n, kinematics=kinematics)
    trajectories = [trajectory for trajectory, _ in episodes]
    process = DecisionProcess(policy, trajectories, platform, config.n_steps, 0.0)
    while not process.done:
        camera = process.camera
        for i in map(int, process.due):
            process.decide(i, planner(process.observation(i, camera)))
        process.run_to_decision()
    return tuple(
        EpisodeSummary(result.score, result.drops, 0.0, 0.0, *cube_mass_and_mu(dynamics))
        for result, (_, dynamics) in zip(process.loop.results(), episodes, strict=True)
    )
