"""``MujocoTriFingerPlatform``: ``trifinger_simulation.TriFingerPlatform`` on MuJoCo.

A policy written for the platform runs on it unchanged. It keeps the simulator's
contract, step by step:

- ``append_desired_action(action)`` takes a ``trifinger_simulation.Action``; the
  applied torque is ``clip(clip(τ + kp·(q* − q) − kd·q̇) − kd_safety·q̇)`` with
  ``SimFinger``'s gains (kp 15/15/9, kd 0.5/1.0/0.5, kd_safety 0.08/0.08/0.04) and
  its 0.396 N·m bound, computed from the state before the step; then the world
  advances one 1 ms step and the new time index ``t`` is returned.
- ``get_robot_observation(t)`` is the state before action ``t`` was applied,
  ``get_robot_observation(t + 1)`` the state after it.
- the object pose is taken at 10 Hz and published ``camera_delay_steps`` (90)
  steps later, with the trigger and timestamp rules of ``TriFingerPlatform``.

It returns the official ``Action``, ``Observation`` and camera observation
classes. ``store_action_log`` writes the same pickle layout as the PyBullet
platform (the official replay re-simulates on PyBullet, so it cannot score it).
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.flags import all_true, any_true
from trifinger_hrl.platform.mujoco_model import NOMINAL_PHYSICS, MujocoPhysics, build_model

PD_KP = np.array([15.0, 15.0, 9.0] * robot.N_FINGERS)
PD_KD = np.array([0.5, 1.0, 0.5] * robot.N_FINGERS)
SAFETY_KD = np.array([0.08, 0.08, 0.04] * robot.N_FINGERS)
MAX_MOTOR_TORQUE_NM = 0.396  # SimFinger.max_motor_torque
CAMERA_RATE_FPS = 10
PUSH_SENSOR_SATURATION_N = 5.0  # SimFinger's model of the push sensor
PUSH_SENSOR_NO_CONTACT = 0.05


def _clip_in_place(values: np.ndarray, bound: float) -> None:
    """``values`` ← clip(values, −bound, bound) (``np.clip`` costs 3 µs a call)."""
    np.minimum(values, bound, out=values)
    np.maximum(values, -bound, out=values)


def _with_defaults(gains: np.ndarray, defaults: np.ndarray) -> np.ndarray:
    """``gains`` with each NaN replaced by the default gain."""
    nan = np.isnan(gains)
    if all_true(nan):
        return defaults
    return np.where(nan, defaults, gains)


@dataclass(frozen=True)
class _ActionArrays:
    """An action's four arrays; made into an official ``Action`` only when asked for."""

    torque: np.ndarray
    position: np.ndarray
    kp: np.ndarray
    kd: np.ndarray

    def to_action(self, action_class):
        return action_class(self.torque.copy(), self.position.copy(), self.kp, self.kd)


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
        import mujoco

        from trifinger_hrl.official import trifinger_simulation

        self._mujoco = mujoco
        self._official = trifinger_simulation
        self._action_class = trifinger_simulation.Action
        self.physics = physics
        self.model, self._idx = build_model(physics)
        self.data = mujoco.MjData(self.model)
        self._time_step_s = physics.timestep_s
        self._camera_delay_steps = int(camera_delay_steps)
        self._camera_interval_steps = round((1.0 / CAMERA_RATE_FPS) / self._time_step_s)

        if initial_robot_position is None:
            initial_robot_position = robot.JOINT_POS_DEFAULT_RAD
        position = np.array(initial_robot_position, dtype=float)
        if initial_object_pose is None:
            cube_position = np.array(robot.INITIAL_CUBE_POS_WORLD)
            cube_orientation_xyzw = np.array([0.0, 0.0, 0.0, 1.0])
        else:
            cube_position = np.asarray(initial_object_pose.position, dtype=float)
            cube_orientation_xyzw = np.asarray(initial_object_pose.orientation, dtype=float)
        self.data.qpos[self._idx.joints] = position
        c = self._idx.cube_qpos
        self.data.qpos[c : c + 3] = cube_position
        self.data.qpos[c + 3 : c + 7] = np.roll(cube_orientation_xyzw, 1)  # → w x y z
        mujoco.mj_forward(self.model, self.data)

        self._t = -1
        self._applied_torque = np.zeros(robot.N_JOINTS)
        self._desired_action = None
        self._applied_action = None
        self._observation_t = None
        self._next_camera_trigger_t = 0
        self._next_camera_observation_ready_t = None
        self._delayed_camera_observation = self._current_camera_observation(timestamp=0.0)
        self._camera_observation_t = self._delayed_camera_observation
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

    def append_desired_action(self, action) -> int:
        """Apply ``action`` for one step (PD and torque safety as ``SimFinger``); returns ``t``."""
        camera_triggered = self._camera_update()
        desired = _ActionArrays(
            np.array(action.torque, dtype=float),
            np.array(action.position, dtype=float),
            np.array(action.position_kp, dtype=float),
            np.array(action.position_kd, dtype=float),
        )
        self._desired_action = desired
        self._applied_action = self._apply(desired)
        self._observation_t = self._current_robot_observation()
        self._mujoco.mj_step(self.model, self.data)
        self._t += 1
        t = self._t
        if camera_triggered:
            timestamp_s = self.get_timestamp_ms(t) / 1000
            for camera in self._delayed_camera_observation.cameras:
                camera.timestamp = timestamp_s
        if self._keep_action_log:
            self._log_entries.append(
                (t, desired, self._observation_t, self._camera_observation_t.object_pose)
            )
        return t

    def get_robot_observation(self, t: int):
        self._check_t(t)
        if t == self._t:
            return self._observation_t
        return self._current_robot_observation()

    def get_camera_observation(self, t: int):
        self._check_t(t)
        return self._camera_observation_t

    def get_timestamp_ms(self, t: int) -> float:
        self._check_t(t)
        return self._time_step_s * 1000 * t

    def get_current_timeindex(self) -> int:
        if self._t < 0:
            raise ValueError("Time index is only available after sending the first action.")
        return self._t

    def get_desired_action(self, t: int):
        self._check_current(t)
        return self._desired_action.to_action(self._action_class)

    def get_applied_action(self, t: int):
        self._check_current(t)
        return self._applied_action.to_action(self._action_class)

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
        from trifinger_simulation.trifinger_platform import ObjectPose

        c = self._idx.cube_qpos
        pose = ObjectPose()
        pose.position = self.data.qpos[c : c + 3].copy()
        pose.orientation = np.roll(self.data.qpos[c + 3 : c + 7], -1)
        pose.confidence = 1.0
        return pose

    def tip_positions_world_m(self) -> np.ndarray:
        """(3, 3) fingertip frame origins in the world frame [m]."""
        return self.data.site_xpos[self._idx.tip_sites].copy()

    # --- internals ---------------------------------------------------------------

    def _check_t(self, t: int) -> None:
        if t < 0:
            raise ValueError("Cannot access time index less than zero.")
        if t not in (self._t, self._t + 1):
            raise ValueError(
                "Given time index t has to match with index of the current step or the next one."
            )

    def _check_current(self, t: int) -> None:
        if t < 0:
            raise ValueError("Cannot access time index less than zero.")
        if t != self._t:
            raise ValueError(f"Given time index {t} does not match with current index {self._t}")

    def _apply(self, action: _ActionArrays) -> _ActionArrays:
        """Set the joint torques of ``action`` (PD, then ``SimFinger``'s torque safety)."""
        joints = self._idx.joints
        q = self.data.qpos[joints]
        qd = self.data.qvel[joints]
        kp = _with_defaults(action.kp, PD_KP)
        kd = _with_defaults(action.kd, PD_KD)
        torque = action.torque.copy()
        target = action.position
        target_nan = np.isnan(target)
        if not all_true(target_nan):
            pd = kp * (target - q) - kd * qd
            if any_true(target_nan):
                pd[target_nan] = 0.0
            torque += pd
        _clip_in_place(torque, MAX_MOTOR_TORQUE_NM)
        torque -= SAFETY_KD * qd
        _clip_in_place(torque, MAX_MOTOR_TORQUE_NM)
        self.data.qfrc_applied[joints] = torque
        self._applied_torque = torque
        return _ActionArrays(torque, target, kp, kd)

    def _current_robot_observation(self):
        observation = self._official.observation.Observation()
        joints = self._idx.joints
        observation.position = self.data.qpos[joints].copy()
        observation.velocity = self.data.qvel[joints].copy()
        observation.torque = self._applied_torque
        # the push sensor model of SimFinger: force / 5 N + 0.05, clipped to [0, 1]
        force_N = self.data.sensordata[self._idx.touch]
        tip_force = force_N / PUSH_SENSOR_SATURATION_N + PUSH_SENSOR_NO_CONTACT
        observation.tip_force = np.minimum(tip_force, 1.0, out=tip_force)
        return observation

    def _current_camera_observation(self, timestamp):
        from trifinger_simulation.trifinger_platform import TriCameraObjectObservation

        observation = TriCameraObjectObservation()
        for camera in observation.cameras:
            camera.timestamp = timestamp
        observation.object_pose = self.true_object_pose()
        observation.filtered_object_pose = self.true_object_pose()
        return observation

    def _camera_update(self) -> bool:
        """``TriFingerPlatform._camera_update``: trigger at 10 Hz, publish after the delay."""
        next_t = self._t + 1
        trigger = self._next_camera_observation_ready_t is None and (
            next_t >= self._next_camera_trigger_t
        )
        if trigger:
            self._delayed_camera_observation = self._current_camera_observation(timestamp=None)
            self._next_camera_trigger_t += self._camera_interval_steps
            self._next_camera_observation_ready_t = next_t + self._camera_delay_steps
        ready = self._next_camera_observation_ready_t
        if ready is not None and next_t >= ready:
            self._camera_observation_t = self._delayed_camera_observation
            self._next_camera_observation_ready_t = None
        return trigger
