"""``make_platform``: one call for the simulator or the real robot."""

from __future__ import annotations

import importlib

from trifinger_hrl import robot

PLATFORM_KINDS = ("sim", "mujoco", "real")
#: The simulator backends by name (``--backend``) → their ``make_platform`` kind.
SIM_BACKENDS = {"pybullet": "sim", "mujoco": "mujoco"}


def check_backend(backend: str) -> str:
    """``backend`` if it names a simulator backend, else a ValueError that lists them."""
    if backend not in SIM_BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; known: {', '.join(SIM_BACKENDS)}")
    return backend


class PlatformUnavailableError(RuntimeError):
    """The requested platform cannot be created on this machine."""


def make_platform(kind: str = "sim"):
    """Create a platform with the cube at the official start pose.

    Args:
        kind: ``"sim"`` for ``trifinger_simulation.TriFingerPlatform`` (PyBullet,
            no window, the official simulator), ``"mujoco"`` for
            ``MujocoTriFingerPlatform`` (the same interface on MuJoCo) or ``"real"``
            for ``robot_fingers.TriFingerPlatformWithObjectFrontend``.
    """
    if kind == "sim":
        from trifinger_hrl.official import TriFingerPlatform, move_cube

        start_pose = move_cube.Pose(position=robot.INITIAL_CUBE_POS_WORLD)
        return TriFingerPlatform(visualization=False, initial_object_pose=start_pose)
    if kind == "mujoco":
        from trifinger_hrl.platform.mujoco_sim import MujocoTriFingerPlatform

        return MujocoTriFingerPlatform()
    if kind == "real":
        try:
            robot_fingers = importlib.import_module("robot_fingers")
        except ImportError as err:
            raise PlatformUnavailableError(
                "the real backend needs the 'robot_fingers' package, which only exists on "
                f"the TriFinger robot (inside its Apptainer image); import failed: {err}"
            ) from None
        return robot_fingers.TriFingerPlatformWithObjectFrontend()
    raise ValueError(f"unknown platform kind {kind!r}; known kinds: {', '.join(PLATFORM_KINDS)}")
