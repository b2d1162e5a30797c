"""robot.py writes the platform's constants out; they must equal trifinger_simulation's."""

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.official import mct, move_cube, trifingerpro_limits


def test_limits_match_trifingerpro_limits():
    assert robot.TORQUE_LIMIT_NM == trifingerpro_limits.max_torque_Nm
    assert robot.VELOCITY_LIMIT_RADPS == trifingerpro_limits.max_velocity_radps
    np.testing.assert_array_equal(robot.JOINT_POS_LOW_RAD, trifingerpro_limits.robot_position.low)
    np.testing.assert_array_equal(robot.JOINT_POS_HIGH_RAD, trifingerpro_limits.robot_position.high)
    np.testing.assert_array_equal(
        robot.JOINT_POS_DEFAULT_RAD, trifingerpro_limits.robot_position.default
    )


def test_task_constants_match_move_cube_on_trajectory():
    assert robot.CUBE_WIDTH_M == move_cube._CUBE_WIDTH
    assert robot.ARENA_RADIUS_M == move_cube._ARENA_RADIUS
    assert robot.GOAL_MAX_XY_RADIUS_M == move_cube._max_cube_com_distance_to_center
    assert robot.GOAL_MIN_HEIGHT_M == move_cube._min_height
    assert robot.GOAL_MAX_HEIGHT_M == move_cube._max_height
    np.testing.assert_array_equal(robot.INITIAL_CUBE_POS_WORLD, mct.INITIAL_CUBE_POSITION)
    assert robot.EPISODE_STEPS == mct.EPISODE_LENGTH
    assert robot.FIRST_GOAL_STEPS == mct.FIRST_GOAL_DURATION
    assert robot.GOAL_STEPS == mct.GOAL_DURATION


def test_cube_mass_matches_the_simulated_cube():
    import pybullet

    from trifinger_hrl.platform import make_platform

    platform = make_platform("pybullet")
    info = pybullet.getDynamicsInfo(
        platform.cube._object_id, -1, physicsClientId=platform.simfinger._pybullet_client_id
    )
    assert info[0] == robot.CUBE_MASS_KG
