"""Constants of the TriFingerPro platform and the task, with units.

Values are read from ``trifinger_simulation`` where it defines them, so there is a
single source of truth for limits shared with the official evaluation.
"""

import numpy as np

from trifinger_hrl.official import mct, move_cube, trifingerpro_limits

N_FINGERS = 3
N_JOINTS = 9
CONTROL_DT_S = 0.001  # one platform step [s]

TORQUE_LIMIT_NM = float(trifingerpro_limits.max_torque_Nm)  # |tau| bound [N·m]
VELOCITY_LIMIT_RADPS = float(trifingerpro_limits.max_velocity_radps)  # [rad/s]
JOINT_POS_LOW_RAD = np.asarray(trifingerpro_limits.robot_position.low, dtype=float)
JOINT_POS_HIGH_RAD = np.asarray(trifingerpro_limits.robot_position.high, dtype=float)
JOINT_POS_DEFAULT_RAD = np.asarray(trifingerpro_limits.robot_position.default, dtype=float)

CUBE_WIDTH_M = float(move_cube._CUBE_WIDTH)  # edge length [m]
CUBE_MASS_KG = 0.094  # ColoredCubeV2 mass [kg]
ARENA_RADIUS_M = float(move_cube._ARENA_RADIUS)  # [m]
GOAL_MAX_XY_RADIUS_M = float(move_cube._max_cube_com_distance_to_center)  # [m]
GOAL_MIN_HEIGHT_M = float(move_cube._min_height)  # [m]
GOAL_MAX_HEIGHT_M = float(move_cube._max_height)  # [m]
INITIAL_CUBE_POS_WORLD = np.asarray(mct.INITIAL_CUBE_POSITION, dtype=float)  # [m]

EPISODE_STEPS = int(mct.EPISODE_LENGTH)  # 120 000 steps = 2 min
FIRST_GOAL_STEPS = int(mct.FIRST_GOAL_DURATION)
GOAL_STEPS = int(mct.GOAL_DURATION)
CAMERA_PERIOD_STEPS = 100  # 10 Hz object pose
CAMERA_DELAY_STEPS = 90  # pose arrives this many steps late
