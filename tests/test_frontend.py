"""``FrontendBatch``: an official-interface platform as a batch of one, fault-tolerant."""

import types

import numpy as np

import trifinger_hrl
from trifinger_hrl.platform.frontend import FrontendBatch
from trifinger_hrl.platform.safety import SafetyConfig
from trifinger_hrl.runtime.episode import run_episode
from trifinger_hrl.runtime.policy import HoldPolicy
from trifinger_hrl.task import sample_trajectory


class BrokenReadings:
    """A platform whose robot observation lacks fields at some steps."""

    def __init__(self, platform, broken_steps, drop_tip_force=False):
        self.platform, self.broken, self.drop_tip_force = (
            platform,
            set(broken_steps),
            drop_tip_force,
        )
        self.Action = platform.Action

    def append_desired_action(self, action):
        return self.platform.append_desired_action(action)

    def get_camera_observation(self, t):
        return self.platform.get_camera_observation(t)

    def get_robot_observation(self, t):
        observation = self.platform.get_robot_observation(t)
        if t in self.broken:
            return types.SimpleNamespace(velocity=observation.velocity)  # no position
        if self.drop_tip_force:
            return types.SimpleNamespace(
                position=observation.position,
                velocity=observation.velocity,
                torque=observation.torque,
            )
        return observation


def test_an_unreadable_robot_observation_is_a_hold_not_an_exception():
    platform = BrokenReadings(trifinger_hrl.make_platform("mujoco"), broken_steps=[5, 6])
    result = run_episode(
        HoldPolicy(), sample_trajectory(0), platform, 20, safety_config=SafetyConfig()
    )
    assert result.interventions.bad_robot_observation == 2 and result.steps == 20


def test_a_missing_push_sensor_reads_nan_and_changes_nothing_else():
    frontend = FrontendBatch(BrokenReadings(trifinger_hrl.make_platform("mujoco"), (), True))
    t = frontend.step(np.zeros((1, 9)), np.full((1, 9), np.nan))
    robots = frontend.robot_observation(t)
    assert np.isnan(robots.tip_force).all() and np.isfinite(robots.position_rad).all()
