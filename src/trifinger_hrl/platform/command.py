"""Joint commands and their conversion to a platform's ``Action``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trifinger_hrl import robot


@dataclass(frozen=True)
class JointCommand:
    """What a policy asks of the robot for one 1 kHz tick.

    Attributes:
        torque: 9 joint torques [N·m], added to the platform's position PD output.
        position: None, or 9 joint position targets [rad] tracked by the
            platform's own PD controller.
    """

    torque: np.ndarray
    position: np.ndarray | None = None

    def __post_init__(self) -> None:
        torque = np.asarray(self.torque, dtype=float)
        if torque.shape != (robot.N_JOINTS,):
            raise ValueError(f"torque must have shape (9,), got {torque.shape}")
        object.__setattr__(self, "torque", torque)
        if self.position is not None:
            position = np.asarray(self.position, dtype=float)
            if position.shape != (robot.N_JOINTS,):
                raise ValueError(f"position must have shape (9,), got {position.shape}")
            object.__setattr__(self, "position", position)

    @classmethod
    def trusted(cls, torque: np.ndarray, position: np.ndarray | None = None) -> JointCommand:
        """A command from arrays already known to be float (9,): skips the checks.

        For the safety layer's own output, built every tick from validated arrays.
        """
        command = object.__new__(cls)
        object.__setattr__(command, "torque", torque)
        object.__setattr__(command, "position", position)
        return command

    @classmethod
    def hold(cls, position_rad: np.ndarray = robot.JOINT_POS_DEFAULT_RAD) -> JointCommand:
        """Zero feed-forward torque, joints held at ``position_rad`` by the platform PD."""
        return cls(torque=np.zeros(robot.N_JOINTS), position=np.array(position_rad, dtype=float))


_TORQUE_HIGH_NM = np.full(robot.N_JOINTS, robot.TORQUE_LIMIT_NM)
_TORQUE_LOW_NM = -_TORQUE_HIGH_NM


def clip_torque(torque_Nm: np.ndarray) -> np.ndarray:
    """Torques into ±``TORQUE_LIMIT_NM`` (``np.clip`` is slower for 9 values)."""
    return np.minimum(np.maximum(torque_Nm, _TORQUE_LOW_NM), _TORQUE_HIGH_NM)


def clip_joint_targets(
    position_rad: np.ndarray,
    low_rad: np.ndarray = robot.JOINT_POS_LOW_RAD,
    high_rad: np.ndarray = robot.JOINT_POS_HIGH_RAD,
) -> np.ndarray:
    """Joint positions into ``[low_rad, high_rad]`` (default: the joint limits)."""
    return np.minimum(np.maximum(position_rad, low_rad), high_rad)


def _action_factory(platform):
    factory = getattr(platform, "Action", None)
    if factory is not None:
        return factory
    from robot_interfaces.trifinger import Action  # real robot, imported only here

    return Action


def to_platform_action(platform, command: JointCommand):
    """Build ``platform.Action`` from a command, clipped to ``trifingerpro_limits``.

    Works with ``trifinger_simulation.TriFingerPlatform`` and with
    ``robot_fingers.TriFingerPlatformWithObjectFrontend`` (through
    ``robot_interfaces.trifinger.Action`` when the frontend has no ``Action``).
    """
    make_action = _action_factory(platform)
    torque = clip_torque(command.torque)
    if command.position is None:
        return make_action(torque=torque)
    return make_action(torque=torque, position=clip_joint_targets(command.position))
