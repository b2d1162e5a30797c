"""``make_platform``: one call for either simulator or the real robot, one name per backend.

Every platform has the interface of ``robot_fingers.TriFingerPlatformWithObjectFrontend``
(the ``Platform`` protocol below); ``tests/test_platform.py`` checks it for each backend.
"""

from __future__ import annotations

import importlib
from typing import Protocol, runtime_checkable

from trifinger_hrl import robot
from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.platform.randomized import DynamicsSample, RandomizedPlatform, apply_physics

BACKENDS = ("pybullet", "mujoco", "real")
SIMULATORS = ("pybullet", "mujoco")
#: names used before; they get an error naming the new one
RENAMED = {"sim": "pybullet"}


@runtime_checkable
class Platform(Protocol):
    """What the episode loop calls (the real robot's frontend has these too)."""

    def append_desired_action(self, action) -> int: ...
    def get_robot_observation(self, t: int): ...
    def get_camera_observation(self, t: int): ...
    def get_timestamp_ms(self, t: int) -> float: ...
    def get_current_timeindex(self) -> int: ...


class UnknownBackendError(TrifingerHrlError, ValueError):
    """A backend name that ``make_platform`` does not know (or an old one)."""


class PlatformUnavailableError(TrifingerHrlError, RuntimeError):
    """The requested platform cannot be created on this machine."""


def check_backend(backend: str, simulators_only: bool = False) -> str:
    """``backend`` if it is known (a simulator, if ``simulators_only``), else a one-line error."""
    known = SIMULATORS if simulators_only else BACKENDS
    if backend in RENAMED:
        raise UnknownBackendError(f"backend {backend!r} is now called {RENAMED[backend]!r}")
    if backend not in known:
        raise UnknownBackendError(f"unknown backend {backend!r}; known: {', '.join(known)}")
    return backend


def make_platform(
    backend: str = "pybullet",
    dynamics: DynamicsSample | None = None,
    keep_action_log: bool = True,
) -> Platform:
    """A platform with the cube at the official start pose.

    Args:
        backend: ``"pybullet"`` for ``trifinger_simulation.TriFingerPlatform`` (no window,
            the official simulator), ``"mujoco"`` for ``MujocoTriFingerPlatform`` (the
            same interface on MuJoCo) or ``"real"`` for
            ``robot_fingers.TriFingerPlatformWithObjectFrontend``.
        dynamics: a simulator with these physics, camera delay, latency and tracking noise
            (a ``RandomizedPlatform``); ``None`` for the simulator as it is.
        keep_action_log: MuJoCo only (PyBullet always keeps one): keep the action log.
    """
    check_backend(backend, simulators_only=dynamics is not None)
    if backend == "real":
        try:
            robot_fingers = importlib.import_module("robot_fingers")
        except ImportError as err:
            raise PlatformUnavailableError(
                "the real backend needs the 'robot_fingers' package, which only exists on "
                f"the TriFinger robot (inside its Apptainer image); import failed: {err}"
            ) from None
        return robot_fingers.TriFingerPlatformWithObjectFrontend()
    delay = robot.CAMERA_DELAY_STEPS if dynamics is None else dynamics.camera_delay_steps
    if backend == "mujoco":
        from trifinger_hrl.platform.mujoco_model import physics_of
        from trifinger_hrl.platform.mujoco_sim import MujocoTriFingerPlatform

        platform = MujocoTriFingerPlatform(
            camera_delay_steps=delay, physics=physics_of(dynamics), keep_action_log=keep_action_log
        )
    else:
        from trifinger_hrl.official import TriFingerPlatform, move_cube

        start_pose = move_cube.Pose(position=robot.INITIAL_CUBE_POS_WORLD)
        platform = TriFingerPlatform(
            visualization=False, initial_object_pose=start_pose, camera_delay_steps=delay
        )
        if dynamics is not None:
            apply_physics(platform, dynamics)
    return platform if dynamics is None else RandomizedPlatform(platform, dynamics)
