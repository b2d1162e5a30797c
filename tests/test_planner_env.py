"""The high-level environment, its reward terms and the learned-contacts policy."""

import numpy as np
import pytest
from stable_baselines3.common.env_checker import check_env

from trifinger_hrl import robot
from trifinger_hrl.planner.contact_space import ACTION_DIM, USABLE_FRACTION
from trifinger_hrl.planner.learned import LEARNED_ACTION_SCALE, ContactPlannerPolicy
from trifinger_hrl.planner.observation import OBS_DIM, cube_tilt, planner_observation
from trifinger_hrl.planner.policies import load_policy
from trifinger_hrl.platform.factory import make_platform
from trifinger_hrl.platform.safety import SIMULATION_SAFETY
from trifinger_hrl.runtime.episode import run_episode
from trifinger_hrl.task import Trajectory, paper_reward
from trifinger_hrl.training.env import HighLevelEnv, PlannerEnvConfig

SHORT = PlannerEnvConfig(n_steps=1500)


@pytest.mark.slow
def test_check_env_passes():
    check_env(HighLevelEnv(SHORT))


def test_paper_reward_values():
    goal = np.zeros((4, 3))
    assert paper_reward(goal, goal) == pytest.approx(0.004)
    cube = np.tile([0.01, 0.0, 0.0], (4, 1))
    assert paper_reward(goal, cube) == pytest.approx(0.004 * np.exp(-300 * 1e-4))
    assert paper_reward(goal, goal + 1.0) < 1e-10


def test_step_reports_named_terms_and_the_official_cost():
    env = HighLevelEnv(PlannerEnvConfig(n_steps=3000, drop_penalty=2.0))
    observation, _ = env.reset(seed=3)
    assert observation.shape == (OBS_DIM,) and env.observation_space.contains(observation)
    observation, reward, terminated, truncated, info = env.step(np.zeros(ACTION_DIM))
    assert terminated and not truncated  # 3000 ticks end before the first switch (30 s)
    terms = info["reward_terms"]
    assert set(terms) == {"tracking", "drop"}
    assert reward == pytest.approx(sum(terms.values()))
    assert terms["drop"] == -2.0 * info["drops"]
    trace = env._process.loop.results()[0].trace
    assert terms["tracking"] == pytest.approx(
        paper_reward(trace.goal_world_m[:3000], trace.cube_pos_world_m[:3000])
    )
    assert 0.0 < terms["tracking"] <= 3.0
    assert info["official_cost"] == pytest.approx(-info["episode_score"])
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(ACTION_DIM))


@pytest.mark.slow
def test_steps_end_at_goal_switches():
    """The first goal lasts 30 s, the next ones 10 s: decisions fall on the switches."""
    env = HighLevelEnv(PlannerEnvConfig(n_steps=42_000, drop_penalty=0.0))
    env.reset(seed=0)
    ends = []
    done = False
    while not done:
        _, _, done, _, info = env.step(np.zeros(ACTION_DIM))
        ends.append(env._process.loop.k)
        if info["drops"] == 0:
            assert env._process.loop.k in (30_000, 40_000, 42_000)
    assert ends[-1] == 42_000 and 30_000 in ends and 40_000 in ends


def test_observation_layout():
    trajectory = Trajectory(np.array([0, 100]), np.array([[0.05, 0.0, 0.05], [0.0, 0.0, 0.08]]))
    level = np.array([0.0, 0.0, 0.0, 1.0])
    obs = planner_observation(50, np.array([0.0, 0.0, 0.0325]), level, trajectory, True, 200)
    np.testing.assert_allclose(obs[6:9], [0.05, 0.0, 0.05])
    np.testing.assert_allclose(obs[9:12], [0.05, 0.0, 0.0175], atol=1e-7)
    assert obs[13] == 1.0
    assert obs[14] == pytest.approx(0.05 / 10)  # 50 ticks to the switch, per 10 s
    assert obs[15] == pytest.approx(0.75)
    # a 30° roll about x tilts the up face by 30°
    quat = np.array([np.sin(np.pi / 12), 0.0, 0.0, np.cos(np.pi / 12)])
    assert cube_tilt(quat)[0] == pytest.approx(np.pi / 6)
    # a lost track (NaN pose) still gives a finite observation inside the bounds
    nan_obs = planner_observation(150, np.full(3, np.nan), np.full(4, np.nan), trajectory, False)
    assert np.all(np.isfinite(nan_obs))


def test_planner_policy_uses_its_action_at_the_grasp(trajectory):
    """A planner callable drives the contacts: the fingertips end on the chosen faces."""
    calls = []

    def planner(observation):
        calls.append(observation)
        return np.array([0.0, 1.0, 0.0, 1.0, 0.0, 1.0])  # as high as allowed on each home face

    policy = ContactPlannerPolicy(planner)
    run_episode(
        policy, trajectory, make_platform("pybullet"), 1500, safety_config=SIMULATION_SAFETY
    )
    assert len(calls) == 1 and calls[0].shape == (OBS_DIM,)
    offsets = policy.skills._tip_offsets[0]
    height_m = LEARNED_ACTION_SCALE * USABLE_FRACTION * robot.CUBE_WIDTH_M / 2  # 9.75 mm
    np.testing.assert_allclose(offsets[:, 2], height_m, atol=5e-4)


def test_planner_policy_rejects_non_finite_actions():
    policy = ContactPlannerPolicy()
    with pytest.raises(ValueError, match="finite"):
        policy.set_action(np.full(ACTION_DIM, np.nan))


@pytest.mark.slow
@pytest.mark.parametrize("name, kind", [("sac", "pybullet"), ("sac-mujoco", "mujoco")])
def test_shipped_sac_policy_acts_in_an_episode(trajectory, name, kind):
    policy = load_policy(name)
    result = run_episode(
        policy, trajectory, make_platform(kind), 4000, safety_config=SIMULATION_SAFETY
    )
    assert result.drops == 0
    assert policy.status in ("grasp", "carry")
    # the shipped model chose these contacts, not the heuristic face centres
    assert np.any(policy.actions[0] != 0.0)
    assert np.all(np.abs(policy.actions[0]) <= 1.0)
