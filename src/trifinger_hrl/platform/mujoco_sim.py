"""``MujocoTriFingerPlatform``: ``trifinger_simulation.TriFingerPlatform`` on MuJoCo.

A policy written for the platform runs on it unchanged. It is the official interface
over the batched physics with one row (``mujoco_batch.BatchedMujocoPlatform``, where the
torque law, the camera schedule and the push sensors are written once), and keeps the
simulator's contract, step by step:

- ``append_desired_action(action)`` takes a ``trifinger_simulation.Action`` (its PD
  gains included); the applied torque is ``SimFinger``'s law computed from the state
  before the step; then the world advances one 1 ms step and the new time index ``t``
  is returned.
- ``get_robot_observation(t)`` is the state before action ``t`` was applied,
  ``get_robot_observation(t + 1)`` the state after it.
- the object pose is taken at 10 Hz and published ``camera_delay_steps`` (90)
  steps later, with the trigger and timestamp rules of ``TriFingerPlatform``.

It returns the official ``Action``, ``Observation`` and camera observation
classes. ``store_action_log`` writes the same pickle layout as the PyBullet
platform (the official replay re-simulates on PyBullet, so it cannot score it).
Latency and tracking noise are not here: ``make_platform`` wraps it in
``RandomizedPlatform`` for those.
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.flags import all_true
from trifinger_hrl.platform.mujoco_batch import PD_KD, PD_KP, BatchedMujocoPlatform
from trifinger_hrl.platform.mujoco_model import NOMINAL_PHYSICS, MujocoPhysics
from trifinger_hrl.platform.randomized import DynamicsSample


@dataclass(frozen=True)
class _ActionArrays:
    """An action's four arrays; made into an official ``Action`` only when asked for."""

    torque: np.ndarray
    position: np.ndarray
    kp: np.ndarray
    kd: np.ndarray

    def to_action(self, action_class):
        return action_class(self.torque.copy(), self.position.copy(), self.kp, self.kd)


def _with_defaults(gains: np.ndarray, defaults: np.ndarray) -> np.ndarray:
    """``gains`` with each NaN replaced by the default gain."""
    return np.where(np.isnan(gains), defaults, gains)


class MujocoTriFingerPlatform:
    """The TriFingerPro and the cube in MuJoCo, with the simulator platform's interface."""

    def __init__(
        self,
        initial_robot_position=None,
        initial_object_pose=None,
        camera_delay_steps: int = robot.CAMERA_DELAY_STEPS,
        physics: MujocoPhysics = NOMINAL_PHYSICS,
        keep_action_log: bool = True,
    ) -> None:
        from trifinger_hrl.official import trifinger_simulation

        self._official = trifinger_simulation
        self._action_class = trifinger_simulation.Action
        self.physics = physics
        if initial_robot_position is None:
            initial_robot_position = robot.JOINT_POS_DEFAULT_RAD
        position = np.array(initial_robot_position, dtype=float)
        timing = DynamicsSample(
            cube_mass_kg=physics.cube_mass_kg,
            cube_friction=physics.cube_friction,
            tip_friction=physics.tip_friction,
            joint_damping_Nms_per_rad=physics.joint_damping_Nms_per_rad,
            latency_steps=0,
            camera_delay_steps=int(camera_delay_steps),
            position_noise_std_m=0.0,
        )  # only its camera delay is read: physics is given whole, latency and noise are 0
        self._batch = BatchedMujocoPlatform(
            [timing], physics=[physics], initial_joint_pos_rad=position,
            initial_object_pose=initial_object_pose,
        )  # fmt: skip
        self.model, self.data = self._batch.models[0], self._batch.datas[0]
        self._idx = self._batch.indices
        self._time_step_s = self._batch.time_step_s
        self._desired_action: _ActionArrays | None = None
        self._applied_torque = np.zeros(robot.N_JOINTS)
        self._observation_t = None
        self._frames = None  # the batch's last published frames, and their official form
        self._camera_observation = None
        self._keep_action_log = keep_action_log
        self._log_entries: list[tuple] = []
        self._initial_robot_position = position.copy()
        self._initial_object_pose = initial_object_pose

    # --- the frontend interface -------------------------------------------------

    def Action(self, torque=None, position=None):  # noqa: N802 (the platform's name)
        """``SimFinger.Action``: zero torque and no position target by default."""
        if torque is None:
            torque = np.zeros(robot.N_JOINTS)
        if position is None:
            position = np.full(robot.N_JOINTS, np.nan)
        return self._action_class(torque, position)

    def get_time_step(self) -> float:
        return self._time_step_s

    @property
    def camera_delay_steps(self) -> int:
        """Steps from a frame's trigger to its publication."""
        return int(self._batch.camera_delay_steps[0])

    def append_desired_action(self, action) -> int:
        """Apply ``action`` for one step (PD and torque safety as ``SimFinger``); returns ``t``."""
        desired = _ActionArrays(
            np.array(action.torque, dtype=float),
            np.array(action.position, dtype=float),
            np.array(action.position_kp, dtype=float),
            np.array(action.position_kd, dtype=float),
        )
        default_gains = all_true(np.isnan(desired.kp)) and all_true(np.isnan(desired.kd))
        gains = (None, None) if default_gains else (desired.kp[None], desired.kd[None])
        t = self._batch.step(desired.torque[None], desired.position[None], *gains)
        self._desired_action = desired
        self._observation_t = self._robot_observation(t)
        self._applied_torque = self._observation_t.torque  # as SimFinger's observation holds it
        if self._keep_action_log:
            pose = self.get_camera_observation(t).object_pose
            self._log_entries.append((t, desired, self._observation_t, pose))
        return t

    def get_robot_observation(self, t: int):
        self._batch._check_t(t)
        if t == self._batch.t:
            return self._observation_t
        return self._robot_observation(t)

    def get_camera_observation(self, t: int):
        frames = self._batch.true_camera_observation(t)
        if frames is not self._frames:  # a new publication (or the first call)
            self._frames, self._camera_observation = frames, self._official_camera(frames)
        return self._camera_observation

    def get_timestamp_ms(self, t: int) -> float:
        return self._batch.get_timestamp_ms(t)

    def get_current_timeindex(self) -> int:
        if self._batch.t < 0:
            raise ValueError("Time index is only available after sending the first action.")
        return self._batch.t

    def get_desired_action(self, t: int):
        self._check_current(t)
        return self._desired_action.to_action(self._action_class)

    def get_applied_action(self, t: int):
        self._check_current(t)
        desired = self._desired_action
        applied = _ActionArrays(
            self._applied_torque,
            desired.position,
            _with_defaults(desired.kp, PD_KP),
            _with_defaults(desired.kd, PD_KD),
        )
        return applied.to_action(self._action_class)

    def store_action_log(self, filename: str) -> None:
        """Write the action log in ``TriFingerPlatform``'s pickle layout.

        Needs ``keep_action_log=True``.
        """
        if not self._keep_action_log:
            raise RuntimeError("this platform was created with keep_action_log=False")
        t = self.get_current_timeindex()
        log = {
            "initial_robot_position": self._initial_robot_position,
            "initial_object_pose": self._initial_object_pose,
            "actions": [
                {
                    "t": t_i,
                    "action": a.to_action(self._action_class),
                    "robot_observation": o,
                    "object_pose": p,
                }
                for t_i, a, o, p in self._log_entries
            ],
            "final_object_pose": {"t": t, "pose": self.get_camera_observation(t).object_pose},
        }
        with open(filename, "wb") as handle:
            pickle.dump(log, handle)

    # --- state the calibration and the tests read ----------------------------

    def true_object_pose(self):
        """The cube's pose now (an official ``ObjectPose``, quaternion x y z w)."""
        c = self._idx.cube_qpos
        return self._object_pose(
            self.data.qpos[c : c + 3], np.roll(self.data.qpos[c + 3 : c + 7], -1)
        )

    def tip_positions_world_m(self) -> np.ndarray:
        """(3, 3) fingertip frame origins in the world frame [m]."""
        return self.data.site_xpos[self._idx.tip_sites].copy()

    # --- internals ---------------------------------------------------------------

    def _check_current(self, t: int) -> None:
        if t < 0:
            raise ValueError("Cannot access time index less than zero.")
        if t != self._batch.t:
            raise ValueError(
                f"Given time index {t} does not match with current index {self._batch.t}"
            )

    def _robot_observation(self, t: int):
        """The batch's row as an official ``Observation`` (arrays copied)."""
        states = self._batch.robot_observation(t)
        observation = self._official.observation.Observation()
        observation.position = np.array(states.position_rad[0])
        observation.velocity = np.array(states.velocity_radps[0])
        observation.torque = np.array(states.torque_Nm[0])
        observation.tip_force = np.array(states.tip_force[0])
        return observation

    @staticmethod
    def _object_pose(position, orientation_xyzw):
        from trifinger_simulation.trifinger_platform import ObjectPose

        pose = ObjectPose()
        pose.position = np.array(position, dtype=float)
        pose.orientation = np.array(orientation_xyzw, dtype=float)
        pose.confidence = 1.0
        return pose

    def _official_camera(self, frames):
        """The published frame as ``TriCameraObjectObservation``."""
        from trifinger_simulation.trifinger_platform import TriCameraObjectObservation

        observation = TriCameraObjectObservation()
        for camera in observation.cameras:
            camera.timestamp = float(frames.timestamp_s[0])
        observation.object_pose = self._object_pose(
            frames.position_m[0], frames.orientation_xyzw[0]
        )
        observation.filtered_object_pose = self._object_pose(
            frames.position_m[0], frames.orientation_xyzw[0]
        )
        return observation
