"""Stand-in for the robot-side ``robot_fingers`` package, for tests only.

``TriFingerPlatformWithObjectFrontend`` has the real frontend's interface. By
default it runs the PyBullet platform underneath so that the cube really moves;
with ``TRIFINGER_STANDIN_STATIC=1`` it has no physics at all (observations stay
constant), so a test can prove that the real path loads no simulator code.
Every command is checked against the TriFingerPro limits and counted.
"""

import os

import numpy as np

TORQUE_LIMIT_NM = 0.397
JOINT_LOW = np.array([-0.33, 0.0, -2.7] * 3)
JOINT_HIGH = np.array([1.0, 1.57, 0.0] * 3)


class _Pose:
    def __init__(self):
        self.position = np.array([0.0, 0.0, 0.0325])
        self.orientation = np.array([0.0, 0.0, 0.0, 1.0])
        self.confidence = 1.0


class _Camera:
    def __init__(self):
        self.timestamp = 0.0


class _CameraObservation:
    def __init__(self):
        self.cameras = [_Camera() for _ in range(3)]
        self.object_pose = _Pose()
        self.filtered_object_pose = _Pose()


class _RobotObservation:
    def __init__(self):
        self.position = np.array([0.0, 0.9, -1.7] * 3)
        self.velocity = np.zeros(9)
        self.torque = np.zeros(9)


class TriFingerPlatformWithObjectFrontend:
    def __init__(self):
        self.n_actions = 0
        self.n_unsafe = 0
        self._static = os.environ.get("TRIFINGER_STANDIN_STATIC") == "1"
        self._t = -1
        if not self._static:
            from trifinger_simulation import TriFingerPlatform
            from trifinger_simulation.tasks import move_cube

            pose = move_cube.Pose(position=[0.0, 0.0, 0.0325])
            self._sim = TriFingerPlatform(visualization=False, initial_object_pose=pose)

    def append_desired_action(self, action):
        torque = np.asarray(action.torque, dtype=float)
        position = np.asarray(action.position, dtype=float)
        targets = position[np.isfinite(position)]
        self.n_actions += 1
        unsafe = np.any(np.abs(torque) > TORQUE_LIMIT_NM) or not np.all(np.isfinite(torque))
        limits_ok = np.all(
            (position >= JOINT_LOW) & (position <= JOINT_HIGH) | ~np.isfinite(position)
        )
        self.n_unsafe += int(unsafe or not limits_ok or targets.size not in (0, 9))
        if self._static:
            self._t += 1
            return self._t
        return self._sim.append_desired_action(self._sim.Action(torque=torque, position=position))

    def get_robot_observation(self, t):
        return _RobotObservation() if self._static else self._sim.get_robot_observation(t)

    def get_camera_observation(self, t):
        if not self._static:
            return self._sim.get_camera_observation(t)
        observation = _CameraObservation()
        for camera in observation.cameras:
            camera.timestamp = (t // 100) * 0.1  # a 10 Hz frame [s]
        return observation

    def get_timestamp_ms(self, t):
        return float(t) if self._static else self._sim.get_timestamp_ms(t)

    def get_current_timeindex(self):
        return self._t if self._static else self._sim.get_current_timeindex()

    def __del__(self):
        print(f"stand-in frontend: {self.n_actions} actions, {self.n_unsafe} unsafe")
