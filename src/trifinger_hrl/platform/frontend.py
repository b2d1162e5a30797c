"""``FrontendBatch``: a platform with the official interface, as a batch of one.

The episode loop (``runtime.batch.BatchLoop``) drives array platforms: ``step(torque
(N, 9), position (N, 9)) -> t`` and observations as ``RobotObservations`` /
``CameraFrames``. This adapter gives that form to anything with the interface of
``trifinger_simulation.TriFingerPlatform``: the PyBullet platform, ``RandomizedPlatform``,
``MujocoTriFingerPlatform`` and the real robot's
``robot_fingers.TriFingerPlatformWithObjectFrontend``.

On the robot, time does not wait: ``step`` returns the time index the robot is at,
which may be later than the loop's tick (the loop counts such late ticks). A camera
observation and a robot observation that cannot be read become ``CameraFrames.lost()``
and ``RobotObservations.lost()`` (the safety layer holds on them); a missing push sensor
reading is NaN. The official observation objects of the last step stay available
(``robot_observation_obj``, ``camera_observation_obj``) for a policy that reads them.
"""

from __future__ import annotations

import math
import time

import numpy as np

from trifinger_hrl.platform.arrays import CameraFrames, RobotObservations
from trifinger_hrl.platform.command import JointCommand, to_platform_action


class FrontendBatch:
    """``official`` (an official-interface platform) as a batch of N = 1.

    ``official_s`` is the time of the last tick spent inside ``official``'s own calls
    [s] (appending the action, reading the observations), so a timer can tell them from
    the controller's time.
    """

    n = 1

    def __init__(self, official) -> None:
        self.official = official
        self._true_camera = getattr(official, "get_true_camera_observation", None)
        self.robot_observation_obj = None
        self.camera_observation_obj = None
        self._frames = CameraFrames.lost()
        self.official_s = 0.0

    def step(self, torque_Nm: np.ndarray, position_rad: np.ndarray) -> int:
        """Append row 0 as the official ``Action`` (a NaN target row: no position target)."""
        position = position_rad[0]
        command = JointCommand.trusted(torque_Nm[0], None if math.isnan(position[0]) else position)
        action = to_platform_action(self.official, command)
        start = time.perf_counter()
        t = self.official.append_desired_action(action)
        self.official_s = time.perf_counter() - start
        return t

    def robot_observation(self, t: int) -> RobotObservations:
        start = time.perf_counter()
        self.robot_observation_obj = observation = self.official.get_robot_observation(t)
        self.official_s += time.perf_counter() - start
        try:
            return RobotObservations.from_observation(observation)
        except (AttributeError, TypeError, ValueError):
            return RobotObservations.lost()  # the safety layer holds on it

    def camera_observation(self, t: int) -> CameraFrames:
        """What the policy sees (with a ``RandomizedPlatform``'s noise)."""
        start = time.perf_counter()
        self.camera_observation_obj = observation = self.official.get_camera_observation(t)
        self.official_s += time.perf_counter() - start
        self._frames = CameraFrames.read(observation)
        return self._frames

    def true_camera_observation(self, t: int) -> CameraFrames:
        """What an episode is scored on: the pose without a ``RandomizedPlatform``'s noise."""
        if self._true_camera is None:
            return self._frames  # no noise: the frames ``camera_observation`` gave
        start = time.perf_counter()
        observation = self._true_camera(t)
        self.official_s += time.perf_counter() - start
        return CameraFrames.read(observation)
