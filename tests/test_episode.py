"""Short episodes through the public interface, and the replay check."""

import pickle

import numpy as np
import pytest

import trifinger_hrl
from trifinger_hrl import robot
from trifinger_hrl.evaluation.replay import replay_log
from trifinger_hrl.official import mct
from trifinger_hrl.planner.policies import UnknownPolicyError
from trifinger_hrl.platform.safety import SIMULATION_SAFETY
from trifinger_hrl.runtime.episode import run_episode

STEPS = 2000


def test_unknown_policy_lists_known_names():
    message = "known policies: default, heuristic, heuristic-force, heuristic-position, hold, sac"
    with pytest.raises(UnknownPolicyError, match=message):
        trifinger_hrl.load_policy("magic")


def test_default_is_the_shipped_dr_planner_and_heuristic_uses_position_mode():
    policy = trifinger_hrl.load_policy("default")
    assert type(policy).__name__ == "ContactPlannerPolicy" and policy.name == "sac-mujoco-300"
    assert policy.skills.config.carry_mode == "position"
    heuristic = trifinger_hrl.load_policy("heuristic")
    assert heuristic.skills.config.carry_mode == "position"
    assert type(trifinger_hrl.load_policy("hold")).__name__ == "HoldPolicy"


def test_public_interface_loop(trajectory):
    """The loop of DESIGN.md, written as a user would, with the hold policy."""
    platform = trifinger_hrl.make_platform("pybullet")
    policy = trifinger_hrl.load_policy("hold")
    policy.reset(trajectory.to_official())
    action = trifinger_hrl.to_platform_action(platform, trifinger_hrl.JointCommand.hold())
    for _ in range(STEPS):
        t = platform.append_desired_action(action)
        command = policy.act(
            t, platform.get_robot_observation(t), platform.get_camera_observation(t)
        )
        assert isinstance(command, trifinger_hrl.JointCommand)
        action = trifinger_hrl.to_platform_action(platform, command)
    final = platform.get_robot_observation(t).position
    np.testing.assert_allclose(final, robot.JOINT_POS_DEFAULT_RAD, atol=0.02)


@pytest.mark.slow
def test_episode_score_is_official_and_replay_verifies_it(trajectory, tmp_path, monkeypatch):
    platform = trifinger_hrl.make_platform("pybullet")
    result = run_episode(
        trifinger_hrl.load_policy("hold"),
        trajectory,
        platform,
        n_steps=STEPS,
        safety_config=SIMULATION_SAFETY,
    )
    log_path = tmp_path / "log.p"
    platform.store_action_log(str(log_path))

    official = trajectory.to_official()
    expected = -sum(
        mct.evaluate_state(official, t, p) for t, p in enumerate(result.trace.cube_pos_world_m)
    )
    assert result.score == pytest.approx(expected, rel=1e-12)
    assert result.steps == STEPS and result.commands_over_limits == 0
    # the cube stays where it started: holding does nothing
    np.testing.assert_allclose(
        result.trace.cube_pos_world_m[-1], robot.INITIAL_CUBE_POS_WORLD, atol=3e-3
    )

    # The official replay demands a full episode; shorten it for the test only.
    monkeypatch.setattr(mct, "EPISODE_LENGTH", STEPS)
    replay = replay_log(log_path, trajectory)
    assert replay.verified, replay.message
    assert replay.score == result.score  # bit-for-bit the same simulation

    with open(log_path, "rb") as fh:
        log = pickle.load(fh)
    log["actions"][STEPS // 2]["action"].torque[0] = 0.3  # tamper with one step
    tampered = tmp_path / "tampered.p"
    with open(tampered, "wb") as fh:
        pickle.dump(log, fh)
    rejected = replay_log(tampered, trajectory)
    assert not rejected.verified and rejected.score is None
    assert "does not match" in rejected.message


def test_replay_rejects_short_log_without_patch(trajectory, tmp_path):
    platform = trifinger_hrl.make_platform("pybullet")
    hold = trifinger_hrl.load_policy("hold")
    run_episode(hold, trajectory, platform, n_steps=50, safety_config=SIMULATION_SAFETY)
    platform.store_action_log(str(tmp_path / "short.p"))
    result = replay_log(tmp_path / "short.p", trajectory)
    assert not result.verified
    assert "episode length" in result.message


def test_saturation_and_clipping_are_counted_per_finger(trajectory):
    """Finger 1 asks for twice the torque limit: the safety layer clips it on every tick and
    the platform applies the limit; fingers 0 and 2 ask for a tenth of it and are neither."""
    from trifinger_hrl.platform.command import JointCommand
    from trifinger_hrl.runtime.policy import Policy

    class PushFingerOne(Policy):
        def act(self, t, robot_observation, camera_observation):
            torque = np.full(robot.N_JOINTS, 0.1 * robot.TORQUE_LIMIT_NM)
            torque[3:6] = 2.0 * robot.TORQUE_LIMIT_NM
            return JointCommand(torque)

    applied = []
    platform = trifinger_hrl.make_platform("mujoco", keep_action_log=False)
    result = run_episode(
        PushFingerOne(),
        trajectory,
        platform,
        200,
        on_tick=lambda tick: applied.append(tick.robots.torque_Nm[0]),
        safety_config=SIMULATION_SAFETY,
    )
    # 200 ticks, 199 commands: the first tick applies the loop's initial hold
    assert result.clipped_fraction_per_finger == pytest.approx((0.0, 199 / 200, 0.0))
    # the applied torque is at the limit while finger 1 is slow; the platform's velocity
    # damping takes it under the limit while the finger swings
    at_limit = np.abs(np.array(applied)) >= 0.99 * robot.TORQUE_LIMIT_NM
    expected = at_limit.reshape(200, robot.N_FINGERS, 3).any(axis=2).mean(axis=0)
    assert result.saturated_fraction_per_finger == pytest.approx(tuple(expected))
    assert expected[0] == expected[2] == 0.0 and expected[1] > 0.3
