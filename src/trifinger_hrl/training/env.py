"""The high level as a gymnasium environment: one step = one contact decision.

``step(action)`` hands the 6-number contact action to a ``ContactPlannerPolicy``
and runs the official 1 kHz episode (safety layer, classical skills, PyBullet or MuJoCo)
until the next decision is due: the goal changes, the cube is dropped, or the episode
ends. It is the decision process of the batched rounds (``decisions.DecisionProcess``)
with one episode, on the platform as a ``FrontendBatch``.

Reward terms (``info["reward_terms"]``, summed into the reward):

- ``tracking``: the paper's ``Σ 0.001·exp(−300‖p_goal − p_cube‖²)`` over the
  step's ticks (true cube pose; at most 10 for a 10 s step);
- ``drop``: ``−drop_penalty`` per drop in the step (0 turns it off).

``info["official_cost"]`` is the official cost of the same ticks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.planner.contact_space import ACTION_DIM
from trifinger_hrl.planner.learned import ContactPlannerPolicy
from trifinger_hrl.planner.observation import OBS_DIM, OBS_HIGH, OBS_LOW
from trifinger_hrl.platform.factory import check_backend, make_platform
from trifinger_hrl.platform.frontend import FrontendBatch
from trifinger_hrl.platform.randomized import (
    NOMINAL,
    DynamicsRanges,
    DynamicsSample,
    cube_mass_and_mu,
)
from trifinger_hrl.skills.grasp_and_carry import SkillConfig
from trifinger_hrl.task import Trajectory, sample_trajectory
from trifinger_hrl.training.decisions import DecisionProcess


@dataclass(frozen=True)
class PlannerEnvConfig:
    dynamics: DynamicsRanges | None = None  # None: the simulator's nominal dynamics
    n_steps: int = robot.EPISODE_STEPS  # ticks per episode
    drop_penalty: float = 1.0  # reward lost per drop (one second of perfect tracking)
    skill: SkillConfig = field(default_factory=SkillConfig)
    backend: str = "pybullet"  # or "mujoco" (see platform/mujoco_sim.py)

    def __post_init__(self) -> None:
        check_backend(self.backend, simulators_only=True)


def draw_episode(
    rng: np.random.Generator, dynamics: DynamicsRanges | None
) -> tuple[Trajectory, DynamicsSample]:
    """A training episode's official trajectory and dynamics (None: nominal), drawn from
    ``rng``; the environment's ``reset(seed=s)`` draws them from ``default_rng(s)``."""
    trajectory = sample_trajectory(int(rng.integers(2**31)))
    return trajectory, (dynamics or NOMINAL).sample(rng)


@dataclass(frozen=True)
class EpisodeDraw:
    """Which episode a row runs: the seed of ``draw_episode``'s generator."""

    seed: tuple[int, ...]  # entropy of ``np.random.default_rng``

    def draw(self, config: PlannerEnvConfig) -> tuple[Trajectory, object]:
        return draw_episode(np.random.default_rng(list(self.seed)), config.dynamics)


class HighLevelEnv(gym.Env):
    """Contact planning over full official episodes (random trajectory per reset)."""

    metadata = {"render_modes": []}

    def __init__(self, config: PlannerEnvConfig = PlannerEnvConfig()) -> None:
        self.config = config
        self.observation_space = gym.spaces.Box(OBS_LOW, OBS_HIGH, (OBS_DIM,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (ACTION_DIM,), np.float32)
        self._process: DecisionProcess | None = None
        self._cube = (0.0, 0.0)  # (mass [kg], tip–cube μ) of the episode's cube
        self.policy = ContactPlannerPolicy(config=config.skill)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        trajectory, dynamics = draw_episode(self.np_random, self.config.dynamics)
        self._cube = cube_mass_and_mu(dynamics)
        platform = make_platform(self.config.backend, dynamics, keep_action_log=False)
        self._process = process = DecisionProcess(
            self.policy,
            [trajectory],
            FrontendBatch(platform),
            self.config.n_steps,
            self.config.drop_penalty,
        )
        return process.observation(0), {"dynamics": dynamics}

    def step(self, action):
        process = self._process
        if process is None or process.done:
            raise RuntimeError("call reset() before step() (the episode is over)")
        loop = process.loop
        k0 = loop.k
        process.decide(0, action)
        process.run_to_decision()
        outcome = process.close(0)
        terms = {"tracking": outcome.tracking, "drop": -self.config.drop_penalty * outcome.drops}
        info = {
            "reward_terms": terms,
            "official_cost": float(np.sum(loop.cost_through(loop.k - 1)[k0 : loop.k, 0])),
            "drops": outcome.drops,
            "ticks": loop.k - k0,
        }
        if process.done:
            result = loop.results()[0]
            info["episode_score"], info["episode_drops"] = result.score, result.drops
            info["cube_mass_kg"], info["tip_cube_mu"] = self._cube
        return process.observation(0), outcome.reward, process.done, False, info
