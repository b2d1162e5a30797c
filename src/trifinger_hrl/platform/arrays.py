"""Observations and commands of N episodes as arrays: what a batched controller reads
and returns. Row ``i`` is episode ``i``; one episode (the real robot) is N = 1.

``from_observations`` turns the platform's observation objects (``trifinger_simulation``
or ``robot_fingers``, the same fields) into one-row arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.platform.command import JointCommand


def row_bound(values: np.ndarray) -> np.ndarray:
    """A bound of one value per column, (k,), as a (1, k) bound of (N, k) arrays:
    broadcasting across ndim costs ~1.5 µs per ufunc on the loop's (1, 9) arrays."""
    return np.array(values, dtype=float).reshape(1, -1)


@dataclass(frozen=True)
class RobotStates:
    """Joint states of N robots."""

    position_rad: np.ndarray  # (N, 9)
    velocity_radps: np.ndarray  # (N, 9)

    @classmethod
    def from_observation(cls, robot_observation) -> RobotStates:
        return cls(
            np.asarray(robot_observation.position, dtype=float)[None],
            np.asarray(robot_observation.velocity, dtype=float)[None],
        )


@dataclass(frozen=True, slots=True)
class RobotObservations(RobotStates):
    """What the robot reports of N episodes (row ``i``: episode ``i``).

    Attributes:
        position_rad: (N, 9) joint positions [rad].
        velocity_radps: (N, 9) joint velocities [rad/s].
        torque_Nm: (N, 9) joint torques applied by the step's action [N·m].
        tip_force: (N, 3) push sensor readings [dimensionless, in [0, 1]].
    """

    torque_Nm: np.ndarray
    tip_force: np.ndarray

    @classmethod
    def from_observation(cls, robot_observation) -> RobotObservations:
        """One row from an official robot observation; torques or push sensors it lacks
        are NaN."""
        torque = getattr(robot_observation, "torque", None)
        tip_force = getattr(robot_observation, "tip_force", None)
        return cls(
            np.asarray(robot_observation.position, dtype=float)[None],
            np.asarray(robot_observation.velocity, dtype=float)[None],
            np.full((1, robot.N_JOINTS), np.nan)
            if torque is None
            else np.asarray(torque, dtype=float)[None],
            np.full((1, robot.N_FINGERS), np.nan)
            if tip_force is None
            else np.asarray(tip_force, dtype=float)[None],
        )

    @classmethod
    def lost(cls, n: int = 1) -> RobotObservations:
        """Observations that carry nothing (NaN): an unreadable robot observation."""
        nan = np.full((n, robot.N_JOINTS), np.nan)
        return cls(nan, nan.copy(), nan.copy(), np.full((n, robot.N_FINGERS), np.nan))


@dataclass(frozen=True)
class CameraFrames:
    """The (delayed, 10 Hz) object pose of N episodes, as the policy sees it."""

    position_m: np.ndarray  # (N, 3) filtered object position, world frame
    orientation_xyzw: np.ndarray  # (N, 4)
    timestamp_s: np.ndarray  # (N,) of the frame (cameras[0].timestamp)
    confidence: np.ndarray  # (N,) tracking confidence in [0, 1]

    @classmethod
    def from_observation(cls, camera_observation) -> CameraFrames:
        pose = camera_observation.filtered_object_pose
        return cls(
            np.asarray(pose.position, dtype=float)[None],
            np.asarray(pose.orientation, dtype=float)[None],
            np.array([float(camera_observation.cameras[0].timestamp)]),
            np.array([float(pose.confidence)]),
        )

    @classmethod
    def read(cls, camera_observation) -> CameraFrames:
        """``from_observation``, or ``lost()`` where the observation cannot be read."""
        try:
            return cls.from_observation(camera_observation)
        except (AttributeError, TypeError, ValueError, IndexError):
            return cls.lost()

    @classmethod
    def lost(cls, n: int = 1) -> CameraFrames:
        """Frames that carry no pose (NaN, confidence 0): an unreadable camera observation."""
        return cls(np.full((n, 3), np.nan), np.full((n, 4), np.nan), np.zeros(n), np.zeros(n))


@dataclass(frozen=True)
class JointCommands:
    """Commands of N episodes: torques, and joint targets where a row is not all NaN.

    A NaN target means "no position target" (the official ``Action``'s default), so a
    row of NaN is ``JointCommand(torque, position=None)``.
    """

    torque_Nm: np.ndarray  # (N, 9)
    position_rad: np.ndarray  # (N, 9), NaN: no target

    def __post_init__(self) -> None:
        for name in ("torque_Nm", "position_rad"):
            value = getattr(self, name)
            if value.ndim != 2 or value.shape[1] != robot.N_JOINTS:
                raise ValueError(f"{name} must have shape (N, 9), got {value.shape}")

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return self.torque_Nm, self.position_rad

    @classmethod
    def trusted(cls, torque_Nm: np.ndarray, position_rad: np.ndarray) -> JointCommands:
        """Commands from arrays already known to be (N, 9): skips the checks (~0.5 µs).

        For the safety layer's own output, built every tick from checked rows.
        """
        commands = object.__new__(cls)
        object.__setattr__(commands, "torque_Nm", torque_Nm)
        object.__setattr__(commands, "position_rad", position_rad)
        return commands

    @classmethod
    def of(cls, command: JointCommand) -> JointCommands:
        """One command as a one-row batch (no target: a row of NaN)."""
        position = np.full(robot.N_JOINTS, np.nan) if command.position is None else command.position
        return cls(command.torque[None], position[None])

    def command(self, episode: int = 0) -> JointCommand:
        """Row ``episode`` as a ``JointCommand`` (position None where the row is NaN)."""
        position = self.position_rad[episode]
        return JointCommand.trusted(
            self.torque_Nm[episode], None if math.isnan(position[0]) else position
        )
