"""``BatchedMujocoPlatform``: N MuJoCo episodes stepped in lockstep, with array I/O; the
project's one MuJoCo physics (``MujocoTriFingerPlatform`` is its one-row facade with the
official interface).

Episode ``i`` is what ``make_platform("mujoco", dynamics=samples[i])``
(``make_platform("mujoco")`` where the sample is ``None``) gives when driven with
``Action(torque_Nm[i], position_rad[i])`` every tick:

- the torque law of ``SimFinger`` (its PD gains, the 0.396 N·m clip, safety damping,
  the clip again), computed on (N, 9) arrays from the state before the step; NaN in a
  joint target means no PD for that joint, as the official ``Action``'s default;
- the command latency of ``RandomizedPlatform`` (``latency_noise.CommandLatency``, the
  same code): each episode applies the action appended ``latency_steps`` ticks
  earlier, holds (zero torque, joints at ``robot.JOINT_POS_DEFAULT_RAD``) first;
- the camera of ``TriFingerPlatform``: a frame every 100 steps, published
  ``camera_delay_steps`` later (each episode its own delay, hence its own schedule);
- the position noise of ``RandomizedPlatform`` (``latency_noise.FrameNoise``): one
  ``N(0, σ²)`` draw per axis from the episode's own ``np.random.default_rng(noise_seed)``,
  made by the first ``camera_observation`` call that sees a new frame timestamp.

Each episode has its own ``MjData``; episodes with equal physics share one
``MjModel``. The datas are stepped with ``mujoco.mj_step`` in a loop
(``mujoco.rollout`` resets ``qacc_warmstart`` on every call and does not return it, so
it cannot continue an episode bit-identically, and the bindings' ``mj_step`` keeps the
GIL, so threads do not help). The joint states and touch sensors of all episodes are
gathered in one ``np.concatenate`` of views into the datas (``_DataViews``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.platform.arrays import CameraFrames, RobotObservations
from trifinger_hrl.platform.latency_noise import CommandLatency, FrameNoise
from trifinger_hrl.platform.mujoco_model import MujocoPhysics, build_model, physics_of
from trifinger_hrl.platform.randomized import DynamicsSample

#: ``SimFinger``'s position gains and torque safety, and its push sensor model
PD_KP = np.array([15.0, 15.0, 9.0] * robot.N_FINGERS)
PD_KD = np.array([0.5, 1.0, 0.5] * robot.N_FINGERS)
SAFETY_KD = np.array([0.08, 0.08, 0.04] * robot.N_FINGERS)
MAX_MOTOR_TORQUE_NM = 0.396  # SimFinger.max_motor_torque
PUSH_SENSOR_SATURATION_N = 5.0
PUSH_SENSOR_NO_CONTACT = 0.05


def push_force_N(reading: np.ndarray) -> np.ndarray:
    """The contact force [N] a push sensor reading stands for (the inverse of its model:
    ``PUSH_SENSOR_NO_CONTACT`` at no contact, 1 at ``PUSH_SENSOR_SATURATION_N``)."""
    return (reading - PUSH_SENSOR_NO_CONTACT) * PUSH_SENSOR_SATURATION_N


_NO_FRAME = np.iinfo(np.int64).max  # "no frame in flight" in the publication times
# 0-d arrays: a ufunc converts a Python float on every call (0.2–0.4 µs)
_MAX_TORQUE_NM = np.array(MAX_MOTOR_TORQUE_NM)
_MIN_TORQUE_NM = np.array(-MAX_MOTOR_TORQUE_NM)
_TOUCH_SATURATION_N = np.array(PUSH_SENSOR_SATURATION_N)
_TOUCH_NO_CONTACT = np.array(PUSH_SENSOR_NO_CONTACT)
_ONE = np.array(1.0)
_XYZW = np.array([4, 5, 6, 3])  # x y z w of a free joint's (x y z qw qx qy qz)
_N_JOINTS = robot.N_JOINTS
_N_TIPS = robot.N_FINGERS


class _DataViews:
    """Views into every data's arrays: what the platform reads after and writes before
    each step. ``state()`` gathers all joint positions, then all velocities, then all
    touch sensors, (N·9 + N·9 + N·3,), in one call."""

    def __init__(self, datas: Sequence, joints: slice, touch: slice, cube_qpos: int) -> None:
        self._state = (
            [d.qpos[joints] for d in datas]
            + [d.qvel[joints] for d in datas]
            + [d.sensordata[touch] for d in datas]
        )
        self._torque = [d.qfrc_applied[joints] for d in datas]
        self._cube = [d.qpos[cube_qpos : cube_qpos + 7] for d in datas]

    def state(self) -> np.ndarray:
        return np.concatenate(self._state)

    def set_torque(self, torque_Nm: np.ndarray) -> None:
        for view, row in zip(self._torque, torque_Nm, strict=True):
            view[:] = row

    def cube_pose(self, episodes: np.ndarray) -> np.ndarray:
        """(B, 7) free-joint pose (x y z qw qx qy qz) of ``episodes``."""
        return np.array([self._cube[i] for i in episodes])


def _read_only(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


class BatchedMujocoPlatform:
    """N TriFinger episodes on MuJoCo, one 1 ms step of all of them per ``step``.

    Args:
        samples: one ``DynamicsSample`` per episode (physics, latency, camera delay,
            noise), or ``None`` for the simulator as it is; N = ``len(samples)``.

    Time indices follow ``TriFingerPlatform``: ``step`` returns ``t`` (0 first);
    ``robot_observation(t)`` is the state before action ``t`` was applied,
    ``robot_observation(t + 1)`` the state after it; only ``t`` and ``t + 1`` may be
    asked for. Returned observations are never changed afterwards (their arrays are
    read-only). The input arrays are copied where they are kept (the latency ring).
    """

    def __init__(
        self,
        samples: Sequence[DynamicsSample | None],
        *,
        physics: Sequence[MujocoPhysics] | None = None,
        initial_joint_pos_rad: np.ndarray | None = None,
        initial_object_pose=None,
    ) -> None:
        import mujoco

        samples = tuple(samples)
        if not samples:
            raise ValueError("BatchedMujocoPlatform needs at least one episode")
        n = len(samples)
        self.n = n
        self.samples = samples
        self._mj_step = mujoco.mj_step

        self._physics = tuple(physics_of(s) for s in samples) if physics is None else tuple(physics)
        if len(self._physics) != n:
            raise ValueError(f"{len(self._physics)} physics for {n} episodes")
        built: dict[MujocoPhysics, tuple] = {}
        for p in self._physics:
            if p not in built:
                built[p] = build_model(p)
        self.models = tuple(built[p][0] for p in self._physics)
        layouts = {
            (idx.joints.start, idx.joints.stop, idx.cube_qpos, idx.touch.start, idx.touch.stop)
            for _, idx in built.values()
        }
        timesteps = {p.timestep_s for p in built}
        if len(layouts) != 1 or len(timesteps) != 1:
            raise RuntimeError("the episodes' models differ in layout or time step")
        idx = next(iter(built.values()))[1]
        self.time_step_s = timesteps.pop()
        self._camera_interval_steps = round((1.0 / robot.CAMERA_RATE_FPS) / self.time_step_s)

        # the initial state: robot at the default position (or the one given), cube at
        # the start pose (or the one given, quaternion x y z w), mj_forward
        if initial_joint_pos_rad is None:
            initial_joint_pos_rad = robot.JOINT_POS_DEFAULT_RAD
        if initial_object_pose is None:
            cube_position = np.array(robot.INITIAL_CUBE_POS_WORLD)
            cube_orientation_xyzw = np.array([0.0, 0.0, 0.0, 1.0])
        else:
            cube_position = np.asarray(initial_object_pose.position, dtype=float)
            cube_orientation_xyzw = np.asarray(initial_object_pose.orientation, dtype=float)
        self.indices = idx
        self.datas = tuple(mujoco.MjData(m) for m in self.models)
        c = idx.cube_qpos
        for model, data in zip(self.models, self.datas, strict=True):
            data.qpos[idx.joints] = np.array(initial_joint_pos_rad, dtype=float)
            data.qpos[c : c + 3] = cube_position
            data.qpos[c + 3 : c + 7] = np.roll(cube_orientation_xyzw, 1)  # → w x y z
            mujoco.mj_forward(model, data)
        self._pairs = tuple(zip(self.models, self.datas, strict=True))

        self._views = _DataViews(self.datas, idx.joints, idx.touch, idx.cube_qpos)
        self._split = (n * _N_JOINTS, 2 * n * _N_JOINTS)
        self._shape = (n, _N_JOINTS)

        # latency and position noise: latency_noise, one row per episode
        self._latency = CommandLatency([0 if s is None else int(s.latency_steps) for s in samples])
        self._noise = FrameNoise(
            [None if s is None else s.noise_seed for s in samples],
            [0.0 if s is None else s.position_noise_std_m for s in samples],
        )

        # camera: per episode, when the next frame may be taken and when the frame in
        # flight is published (_NO_FRAME: none in flight)
        delays = [
            robot.CAMERA_DELAY_STEPS if s is None else int(s.camera_delay_steps) for s in samples
        ]
        self._camera_delay_steps = np.array(delays, dtype=np.int64)
        if np.any(self._camera_delay_steps < 0):
            raise ValueError(f"camera_delay_steps must be ≥ 0, got {delays}")
        self._next_trigger_t = np.zeros(n, dtype=np.int64)
        self._publish_t = np.full(n, _NO_FRAME, dtype=np.int64)
        # the step at which an episode's camera acts next: its publication time while a
        # frame is in flight, else its trigger time; nothing is done before the earliest
        self._camera_event_t = np.zeros(n, dtype=np.int64)
        self._next_camera_event_t = 0
        pose = self._views.cube_pose(np.arange(n))  # (N, 7): x y z qw qx qy qz
        self._frame_position = pose[:, :3].copy()  # the frames in flight
        self._frame_orientation = pose[:, _XYZW]
        self._frame_timestamp = np.zeros(n)
        self._camera_position = _read_only(pose[:, :3].copy())  # the published frames
        self._camera_orientation = _read_only(pose[:, _XYZW])
        self._camera_timestamp = _read_only(np.zeros(n))
        self._confidence = _read_only(np.ones(n))
        self._true_camera: CameraFrames | None = None
        self._noisy_camera: CameraFrames | None = None

        # robot state: as gathered after the last step, and before it
        self._t = -1
        self._set_state(self._views.state())
        self._before = self._after
        self._torque = _read_only(np.zeros(self._shape))
        self._observation_before: RobotObservations | None = None
        self._observation_after: RobotObservations | None = None

    # --- stepping ---------------------------------------------------------------

    @property
    def camera_delay_steps(self) -> np.ndarray:
        """(N,) steps from each episode's frame trigger to its publication (read-only)."""
        return _read_only(self._camera_delay_steps.copy())

    @property
    def t(self) -> int:
        """The time index of the last step (−1 before the first)."""
        return self._t

    def step(
        self,
        torque_Nm: np.ndarray,
        position_rad: np.ndarray,
        kp: np.ndarray | None = None,
        kd: np.ndarray | None = None,
    ) -> int:
        """Append one action per episode and advance all episodes one step.

        Args:
            torque_Nm: (N, 9) feed-forward joint torques [N·m], finite.
            position_rad: (N, 9) joint targets of the platform PD [rad]; NaN: no target
                for that joint (a row of NaN: pure torque control).
            kp, kd: (N, 9) PD gains of the official ``Action`` (NaN: ``SimFinger``'s
                default for that joint); ``None``: the defaults everywhere. Not delayed
                by latency (the official facade has none).

        Returns:
            The new time index ``t``.
        """
        torque_Nm = np.asarray(torque_Nm, dtype=float)
        position_rad = np.asarray(position_rad, dtype=float)
        self._check_action(torque_Nm, position_rad)
        next_t = self._t + 1
        torque_Nm, position_rad = self._latency.push(next_t, torque_Nm, position_rad)
        if next_t >= self._next_camera_event_t:
            self._camera_update(next_t)

        torque = self._apply(torque_Nm, position_rad, kp, kd)
        self._views.set_torque(torque)
        self._torque = torque
        self._before = self._after
        self._observation_before = None
        self._observation_after = None

        mj_step = self._mj_step
        for model, data in self._pairs:
            mj_step(model, data)

        self._t = next_t
        self._set_state(self._views.state())
        return next_t

    # --- observations -----------------------------------------------------------

    def robot_observation(self, t: int) -> RobotObservations:
        """``get_robot_observation(t)``: before action ``t`` (t = ``self.t``) or after it."""
        self._check_t(t)
        if t == self._t:
            observation = self._observation_before
            if observation is None:
                observation = self._observation_before = self._robot_observation(self._before)
        else:
            observation = self._observation_after
            if observation is None:
                observation = self._observation_after = self._robot_observation(self._after)
        return observation

    def camera_observation(self, t: int) -> CameraFrames:
        """The published object pose with each episode's position noise (what the policy sees)."""
        self._check_t(t)
        observation = self._noisy_camera
        if observation is None:
            if self._noise.active:
                noisy = self._noise.observe(self._camera_position, self._camera_timestamp)
                position = _read_only(noisy)
            else:
                position = self._camera_position
            observation = self._noisy_camera = CameraFrames(
                position, self._camera_orientation, self._camera_timestamp, self._confidence
            )
        return observation

    def true_camera_observation(self, t: int) -> CameraFrames:
        """The published object pose without noise (what an episode is scored on)."""
        self._check_t(t)
        observation = self._true_camera
        if observation is None:
            observation = self._true_camera = CameraFrames(
                self._camera_position,
                self._camera_orientation,
                self._camera_timestamp,
                self._confidence,
            )
        return observation

    def get_timestamp_ms(self, t: int) -> float:
        """``TriFingerPlatform.get_timestamp_ms``: the time of step ``t`` [ms]."""
        self._check_t(t)
        return self.time_step_s * 1000 * t

    # --- internals --------------------------------------------------------------

    def _check_action(self, torque_Nm: np.ndarray, position_rad: np.ndarray) -> None:
        if torque_Nm.shape != self._shape or position_rad.shape != self._shape:
            raise ValueError(
                f"torque_Nm and position_rad must have shape ({self.n}, {_N_JOINTS}) "
                f"(one row per episode), got {torque_Nm.shape} and {position_rad.shape}"
            )
        if np.count_nonzero(np.isfinite(torque_Nm)) != torque_Nm.size:
            rows = np.flatnonzero(~np.isfinite(torque_Nm).all(axis=1)).tolist()
            raise ValueError(f"torque_Nm must be finite; NaN or inf in episode(s) {rows}")
        if np.count_nonzero(np.isinf(position_rad)):
            rows = np.flatnonzero(np.isinf(position_rad).any(axis=1)).tolist()
            raise ValueError(
                f"position_rad must be finite or NaN (no target); inf in episode(s) {rows}"
            )

    def _check_t(self, t: int) -> None:
        if t < 0:
            raise ValueError("Cannot access time index less than zero.")
        if t != self._t and t != self._t + 1:
            raise ValueError(
                "Given time index t has to match with index of the current step or the next one."
            )

    def _set_state(self, state: np.ndarray) -> None:
        """Keep a gathered (q, q̇, touch) as the current state, in read-only (N, ·) views."""
        state.setflags(write=False)
        a, b = self._split
        n = self.n
        self._after = (
            state[:a].reshape(n, _N_JOINTS),
            state[a:b].reshape(n, _N_JOINTS),
            state[b:].reshape(n, _N_TIPS),
        )

    def _apply(self, torque_Nm, position_rad, kp=None, kd=None) -> np.ndarray:
        """``SimFinger``'s torque law on (N, 9) arrays, from the state before the step:
        ``clip(clip(τ + kp·(q* − q) − kd·q̇) − kd_safety·q̇)``, no PD where q* is NaN."""
        q, qd, _ = self._after
        pd = position_rad - q
        pd *= PD_KP if kp is None else np.where(np.isnan(kp), PD_KP, kp)
        pd -= (PD_KD if kd is None else np.where(np.isnan(kd), PD_KD, kd)) * qd
        no_target = np.isnan(position_rad)
        if np.count_nonzero(no_target):
            # no PD where the target is NaN: SimFinger adds 0.0 there, and leaves the
            # torque untouched where a whole row has no target (the signs of zeros too)
            pd[no_target] = 0.0
            torque = pd
            torque += torque_Nm
            rows = no_target.all(axis=1)
            if np.count_nonzero(rows):
                torque[rows] = torque_Nm[rows]
        else:
            torque = pd
            torque += torque_Nm
        np.minimum(torque, _MAX_TORQUE_NM, out=torque)
        np.maximum(torque, _MIN_TORQUE_NM, out=torque)
        torque -= SAFETY_KD * qd
        np.minimum(torque, _MAX_TORQUE_NM, out=torque)
        np.maximum(torque, _MIN_TORQUE_NM, out=torque)
        return _read_only(torque)

    def _robot_observation(self, state) -> RobotObservations:
        q, qd, touch_N = state
        tip_force = touch_N / _TOUCH_SATURATION_N
        tip_force += _TOUCH_NO_CONTACT
        np.minimum(tip_force, _ONE, out=tip_force)
        return RobotObservations(q, qd, self._torque, _read_only(tip_force))

    def _camera_update(self, next_t: int) -> None:
        """``TriFingerPlatform._camera_update`` for every episode, before step ``next_t``.

        A frame is taken when none is in flight and its trigger time has come, and
        published once ``next_t`` reaches its publication time; the frame's timestamp is
        that of step ``next_t``, as the scalar platform sets it after the step.
        """
        publish_t = self._publish_t
        due = np.flatnonzero(self._camera_event_t <= next_t)
        take = due[publish_t[due] == _NO_FRAME]  # no frame in flight and the trigger is due
        if take.size:
            pose = self._views.cube_pose(take)
            self._frame_position[take] = pose[:, :3]
            self._frame_orientation[take] = pose[:, _XYZW]
            self._frame_timestamp[take] = self.time_step_s * 1000 * next_t / 1000
            self._next_trigger_t[take] += self._camera_interval_steps
            publish_t[take] = next_t + self._camera_delay_steps[take]
        publish = due[publish_t[due] <= next_t]  # in flight and due (a delay of 0 included)
        if publish.size:
            position = self._camera_position.copy()
            orientation = self._camera_orientation.copy()
            timestamp = self._camera_timestamp.copy()
            position[publish] = self._frame_position[publish]
            orientation[publish] = self._frame_orientation[publish]
            timestamp[publish] = self._frame_timestamp[publish]
            self._camera_position = _read_only(position)
            self._camera_orientation = _read_only(orientation)
            self._camera_timestamp = _read_only(timestamp)
            publish_t[publish] = _NO_FRAME
            self._true_camera = None
            self._noisy_camera = None
        in_flight = publish_t[due]
        self._camera_event_t[due] = np.where(
            in_flight != _NO_FRAME, in_flight, self._next_trigger_t[due]
        )
        self._next_camera_event_t = int(self._camera_event_t.min())
