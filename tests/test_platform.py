import sys
import types
from pathlib import Path

import numpy as np
import pytest

from trifinger_hrl import JointCommand, make_platform, robot, to_platform_action
from trifinger_hrl.official import TriFingerPlatform
from trifinger_hrl.platform import BACKENDS, Platform, PlatformUnavailableError

STANDIN = Path(__file__).resolve().parent / "standin"


def test_sim_platform_starts_with_cube_at_centre():
    platform = make_platform("pybullet")
    assert isinstance(platform, TriFingerPlatform)
    camera = platform.get_camera_observation(0)
    np.testing.assert_allclose(camera.object_pose.position, robot.INITIAL_CUBE_POS_WORLD, atol=1e-9)
    np.testing.assert_allclose(
        platform.get_robot_observation(0).position, robot.JOINT_POS_DEFAULT_RAD, atol=1e-6
    )


def test_real_platform_without_robot_fingers_fails_clearly(monkeypatch):
    monkeypatch.setitem(sys.modules, "robot_fingers", None)  # makes the import fail
    with pytest.raises(PlatformUnavailableError, match="robot_fingers"):
        make_platform("real")


def test_real_platform_uses_robot_fingers_frontend(monkeypatch):
    class StandInFrontend:
        pass

    module = types.SimpleNamespace(TriFingerPlatformWithObjectFrontend=StandInFrontend)
    monkeypatch.setitem(sys.modules, "robot_fingers", module)
    assert isinstance(make_platform("real"), StandInFrontend)


def test_unknown_backend_lists_the_known_ones_and_an_old_name_the_new_one():
    with pytest.raises(ValueError, match="known: pybullet, mujoco, real"):
        make_platform("gazebo")
    with pytest.raises(ValueError, match="backend 'sim' is now called 'pybullet'"):
        make_platform("sim")


def _standin_frontend(monkeypatch):
    monkeypatch.syspath_prepend(str(STANDIN))
    monkeypatch.setenv("TRIFINGER_STANDIN_STATIC", "1")
    monkeypatch.delitem(sys.modules, "robot_fingers", raising=False)
    return make_platform("real")


@pytest.mark.parametrize("backend", BACKENDS)
def test_every_backend_keeps_the_frontends_contract(backend, monkeypatch):
    """What the episode loop relies on, for each backend (the real one: the stand-in)."""
    platform = _standin_frontend(monkeypatch) if backend == "real" else make_platform(backend)
    assert isinstance(platform, Platform)
    action = to_platform_action(platform, JointCommand.hold())
    times = [platform.append_desired_action(action)]
    first_ms = platform.get_timestamp_ms(times[0])
    times += [platform.append_desired_action(action) for _ in range(149)]
    assert times == list(range(150)) and platform.get_current_timeindex() == 149
    t = times[-1]
    robot_obs = platform.get_robot_observation(t)
    for name in ("position", "velocity", "torque"):
        assert np.asarray(getattr(robot_obs, name)).shape == (robot.N_JOINTS,)
    camera = platform.get_camera_observation(t)
    pose = camera.filtered_object_pose
    assert np.asarray(pose.position).shape == (3,) and np.asarray(pose.orientation).shape == (4,)
    assert 0.0 <= float(pose.confidence) <= 1.0
    assert np.isfinite(float(camera.cameras[0].timestamp))
    assert platform.get_timestamp_ms(t) > first_ms


def test_joint_command_validates_shapes():
    with pytest.raises(ValueError, match=r"shape \(9,\)"):
        JointCommand(torque=np.zeros(8))
    with pytest.raises(ValueError, match=r"shape \(9,\)"):
        JointCommand(torque=np.zeros(9), position=np.zeros(3))


def test_platform_action_is_clipped_to_limits():
    platform = make_platform("pybullet")
    command = JointCommand(torque=np.full(9, 5.0), position=np.full(9, 9.0))
    action = to_platform_action(platform, command)
    np.testing.assert_array_equal(action.torque, np.full(9, robot.TORQUE_LIMIT_NM))
    np.testing.assert_array_equal(action.position, robot.JOINT_POS_HIGH_RAD)
    torque_only = to_platform_action(platform, JointCommand(torque=-np.ones(9)))
    assert np.all(np.isnan(torque_only.position))
    np.testing.assert_array_equal(torque_only.torque, -np.full(9, robot.TORQUE_LIMIT_NM))


def test_frontend_without_action_uses_robot_interfaces(monkeypatch):
    made = []

    def stand_in_action(torque, position=None):
        made.append((torque, position))
        return "action"

    trifinger = types.SimpleNamespace(Action=stand_in_action)
    monkeypatch.setitem(sys.modules, "robot_interfaces", types.SimpleNamespace(trifinger=trifinger))
    monkeypatch.setitem(sys.modules, "robot_interfaces.trifinger", trifinger)
    assert to_platform_action(object(), JointCommand.hold()) == "action"
    np.testing.assert_array_equal(made[0][1], robot.JOINT_POS_DEFAULT_RAD)
