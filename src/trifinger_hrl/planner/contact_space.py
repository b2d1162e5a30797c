"""The planner's 6-number action ↔ three fingertip contacts on the cube's side faces.

Per finger ``i`` the action holds ``(u_i, h_i) ∈ [−1, 1]²``:

- ``u_i`` moves the contact along the perimeter of the four side faces, within
  ``±PERIMETER_REACH_FACES`` face-lengths of the centre of the finger's home face
  (the face that looks toward that finger's base);
- ``h_i`` sets the height on the face.

Only the central 60 % of each face is used (``USABLE_FRACTION``), in both
directions, so a contact never sits on an edge. Contacts live in the cube's
working frame (yaw reduced modulo 90°, see ``geometry``).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.geometry import USABLE_FRACTION, Contacts, rot_z

ACTION_DIM = 6
LEARNED_ACTION_SCALE = 0.5  # a learned planner's action in [−1, 1]⁶ → contact-space action
PERIMETER_REACH_FACES = 0.75  # each finger reaches ±0.75 face-lengths around its home face
HALF_WIDTH_M = robot.CUBE_WIDTH_M / 2
# Heading of each finger's base seen from the arena centre [rad] (finger 0, 120, 240).
FINGER_BASE_HEADING_RAD = np.deg2rad([90.0, -30.0, 210.0])
# Outward normal headings of the 4 side faces in the working frame: +x, +y, −x, −y.
FACE_HEADING_RAD = np.array([0.0, 0.5, 1.0, 1.5]) * math.pi


def home_faces(yaw_rad: float) -> tuple[int, int, int]:
    """Distinct faces, one per finger, whose normals best face the fingers' bases."""
    face_world = FACE_HEADING_RAD + yaw_rad

    def misalignment(assignment: tuple[int, ...]) -> float:
        return sum(
            1.0 - math.cos(face_world[f] - FINGER_BASE_HEADING_RAD[i])
            for i, f in enumerate(assignment)
        )

    best = min(itertools.permutations(range(4), 3), key=misalignment)
    return best[0], best[1], best[2]


def contacts_from_action(action: np.ndarray, yaw_rad: float) -> Contacts:
    """Map an action in ``[−1, 1]⁶`` (clipped) to contacts, for the cube's reduced yaw."""
    action = np.clip(np.asarray(action, dtype=float).reshape(3, 2), -1.0, 1.0)
    if not np.all(np.isfinite(action)):
        raise ValueError(f"contact action must be finite, got {action.ravel()}")
    points = np.empty((3, 3))
    normals = np.empty((3, 3))
    faces = []
    for finger, face in enumerate(home_faces(yaw_rad)):
        # perimeter coordinate in face-lengths: face k spans [k, k + 1)
        perimeter = face + 0.5 + PERIMETER_REACH_FACES * action[finger, 0]
        face_index = int(math.floor(perimeter)) % 4
        along = perimeter - math.floor(perimeter) - 0.5  # ∈ [−0.5, 0.5) along the face
        lateral_m = along * USABLE_FRACTION * 2 * HALF_WIDTH_M
        height_m = action[finger, 1] * USABLE_FRACTION * HALF_WIDTH_M
        face_rot = rot_z(FACE_HEADING_RAD[face_index])
        normals[finger] = face_rot[:, 0]
        points[finger] = face_rot @ np.array([HALF_WIDTH_M, lateral_m, height_m])
        faces.append(face_index)
    return Contacts(points, normals, (faces[0], faces[1], faces[2]))
