"""Frames and rotations of the cube.

The cube looks the same under quarter turns about any face normal, so its
"working frame" is the world frame rotated about z by the cube's yaw reduced to
[−45°, 45°). In that frame the side faces have outward normals ±x, ±y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

QUARTER_TURN_RAD = math.pi / 2
USABLE_FRACTION = 0.6  # central part of a side face that contacts may use, in both directions


def rot_z(angle_rad: float) -> np.ndarray:
    """Rotation matrix about the world z axis."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def wrap_quarter_turn(angle_rad: float) -> float:
    """Angle reduced modulo 90° into [−45°, 45°)."""
    return (angle_rad + QUARTER_TURN_RAD / 2) % QUARTER_TURN_RAD - QUARTER_TURN_RAD / 2


def reduced_yaw(quat_xyzw: np.ndarray) -> float:
    """Yaw of the cube, modulo 90°, whichever face points up.

    The cube axis closest to vertical is taken as "up"; the yaw is the heading of
    the horizontal projection of one of the other two axes.
    """
    rot = Rotation.from_quat(quat_xyzw).as_matrix()
    up_axis = int(np.argmax(np.abs(rot[2, :])))
    side = rot[:, (up_axis + 1) % 3]
    return wrap_quarter_turn(math.atan2(side[1], side[0]))


@dataclass(frozen=True)
class Contacts:
    """Three contacts in the cube's working frame.

    Attributes:
        points_cube_m: contact points on the cube surface [m], (3, 3), row i = finger i.
        normals_cube: outward unit face normals at the contacts, (3, 3).
        faces: side-face index per finger (0: +x, 1: +y, 2: −x, 3: −y).
    """

    points_cube_m: np.ndarray
    normals_cube: np.ndarray
    faces: tuple[int, int, int]

    def in_world(self, cube_pos_world_m: np.ndarray, world_from_cube: np.ndarray):
        """Points [m] and outward normals in the world frame."""
        points = cube_pos_world_m + self.points_cube_m @ world_from_cube.T
        return points, self.normals_cube @ world_from_cube.T
