"""Constants of the TriFingerPro platform and the task, with units.

They are written out here, not imported, so that the real-robot path does not
load the simulator; ``tests/test_robot_constants.py`` checks every value against
``trifinger_simulation`` (``trifingerpro_limits``, ``move_cube``,
``move_cube_on_trajectory``).
"""

import math

import numpy as np

N_FINGERS = 3
N_JOINTS = 9
CONTROL_DT_S = 0.001  # one platform step [s]

TORQUE_LIMIT_NM = 0.397  # |tau| bound of trifingerpro_limits [N·m]
VELOCITY_LIMIT_RADPS = 10.0  # [rad/s]
JOINT_POS_LOW_RAD = np.array([-0.33, 0.0, -2.7] * N_FINGERS, dtype=np.float32).astype(float)
JOINT_POS_HIGH_RAD = np.array([1.0, 1.57, 0.0] * N_FINGERS, dtype=np.float32).astype(float)
JOINT_POS_DEFAULT_RAD = np.array([0.0, 0.9, -1.7] * N_FINGERS, dtype=np.float32).astype(float)
for _limits in (JOINT_POS_LOW_RAD, JOINT_POS_HIGH_RAD, JOINT_POS_DEFAULT_RAD):
    _limits.setflags(write=False)

CUBE_WIDTH_M = 0.065  # edge length [m]
CUBE_MASS_KG = 0.094  # ColoredCubeV2 mass [kg]
ARENA_RADIUS_M = 0.195  # [m]
GOAL_MAX_XY_RADIUS_M = ARENA_RADIUS_M - CUBE_WIDTH_M * math.sqrt(3) / 2  # [m]
GOAL_MIN_HEIGHT_M = CUBE_WIDTH_M / 2  # [m]
GOAL_MAX_HEIGHT_M = 0.1  # [m]
INITIAL_CUBE_POS_WORLD = np.array([0.0, 0.0, CUBE_WIDTH_M / 2])  # [m]
INITIAL_CUBE_POS_WORLD.setflags(write=False)

EPISODE_STEPS = 120_000  # 2 min
FIRST_GOAL_STEPS = 30_000
GOAL_STEPS = 10_000
CAMERA_DELAY_STEPS = 90  # pose arrives this many steps late
CAMERA_RATE_FPS = 10  # the tracker's frames per second
