"""The lone finger presses through the hinge of the opposed pair.

Two opposed contacts hold the cube like a hinge: about the line through them (the
*hinge*) nothing but the third finger's force and the pair's small torsional friction
resists a turn. If the third (lone) finger's normal force ``N`` misses the hinge by a
lever ``h``, it turns the cube with a torque ``N h`` that only gravity and friction
oppose; over a two-minute carry the cube then creeps round in the grasp until a contact
reaches an edge and the cube falls (traced on nominal MuJoCo and PyBullet episodes; see
docs/robustness.md).

``onto_hinge`` moves the lone finger's contact up or down its face, so that the line of
its normal force meets the hinge, ``c + s n + Δz e_z = p_a + λ (p_b − p_a)``, solved for
``(s, Δz, λ)``; the height stays within the face's usable band. Contacts are in the
cube's working frame, where the side faces are vertical.
"""

from __future__ import annotations

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.control.grasp_qp import unopposed
from trifinger_hrl.geometry import USABLE_FRACTION, Contacts

_E_Z = np.array([0.0, 0.0, 1.0])
_MIN_DETERMINANT = 1e-3  # the normal, e_z and the hinge nearly coplanar: leave it
USABLE_HEIGHT_M = USABLE_FRACTION * robot.CUBE_WIDTH_M / 2  # the planner's band of heights


def onto_hinge(contacts: Contacts, band_m: float = USABLE_HEIGHT_M) -> Contacts:
    """``contacts`` with the lone finger's height [m] on the pair's hinge, kept within
    ``±band_m`` of the face centre; unchanged unless exactly one finger is unopposed."""
    inward = -contacts.normals_cube
    lone = np.flatnonzero(unopposed(inward))
    if len(lone) != 1:
        return contacts
    k = int(lone[0])
    a, b = (i for i in range(3) if i != k)
    points = contacts.points_cube_m.copy()
    hinge = points[b] - points[a]
    system = np.column_stack([contacts.normals_cube[k], _E_Z, -hinge])
    if abs(np.linalg.det(system)) < _MIN_DETERMINANT * np.linalg.norm(hinge):
        return contacts
    _, dz, _ = np.linalg.solve(system, points[a] - points[k])
    points[k, 2] = np.clip(points[k, 2] + dz, -band_m, band_m)
    return Contacts(points, contacts.normals_cube, contacts.faces)
