"""Cube frames and the planner's contact space."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from trifinger_hrl.geometry import reduced_yaw, rot_z, wrap_quarter_turn
from trifinger_hrl.planner.contact_space import (
    HALF_WIDTH_M,
    PERIMETER_REACH_FACES,
    USABLE_FRACTION,
    contacts_from_action,
    home_faces,
)

RNG = np.random.default_rng(7)


def quat(yaw=0.0, roll=0.0):
    return Rotation.from_euler("xz", [roll, yaw]).as_quat()


def test_yaw_is_reduced_modulo_quarter_turns():
    for yaw in np.linspace(-3, 3, 13):
        reduced = reduced_yaw(quat(yaw))
        assert -math.pi / 4 <= reduced < math.pi / 4
        assert math.isclose(math.cos(4 * reduced), math.cos(4 * yaw), abs_tol=1e-9)
        assert math.isclose(reduced_yaw(quat(yaw + math.pi / 2)), reduced, abs_tol=1e-9)
    assert wrap_quarter_turn(math.pi / 4) == pytest.approx(-math.pi / 4)


def test_yaw_with_a_different_face_up():
    lying = Rotation.from_euler("xz", [math.pi / 2, 0.3]).as_quat()
    assert reduced_yaw(lying) == pytest.approx(0.3)
    rot = rot_z(reduced_yaw(quat(0.3)))  # the working frame
    np.testing.assert_allclose(rot[2], [0, 0, 1])


def test_home_faces_are_distinct_and_face_the_fingers():
    for yaw in np.linspace(-math.pi / 4, math.pi / 4, 21):
        faces = home_faces(yaw)
        assert len(set(faces)) == 3
    assert home_faces(0.0) == (1, 0, 2)  # finger 0 → +y, 120 → +x, 240 → −x


def test_contacts_lie_inside_the_central_60_percent():
    for _ in range(200):
        action = RNG.uniform(-1, 1, 6)
        contacts = contacts_from_action(action, RNG.uniform(-math.pi / 4, math.pi / 4))
        for point, normal in zip(contacts.points_cube_m, contacts.normals_cube, strict=True):
            assert point @ normal == pytest.approx(HALF_WIDTH_M)  # on the face
            in_face = point - (point @ normal) * normal
            assert np.all(np.abs(in_face) <= USABLE_FRACTION * HALF_WIDTH_M + 1e-12)
            assert normal[2] == 0.0


def test_each_finger_stays_in_its_reach():
    yaw = 0.1
    home = home_faces(yaw)
    for _ in range(100):
        contacts = contacts_from_action(RNG.uniform(-1, 1, 6), yaw)
        for finger, face in enumerate(contacts.faces):
            steps = min((face - home[finger]) % 4, (home[finger] - face) % 4)
            assert steps <= math.ceil(PERIMETER_REACH_FACES)  # home face or a neighbour


def test_zero_action_is_the_face_centres():
    contacts = contacts_from_action(np.zeros(6), 0.0)
    np.testing.assert_allclose(
        contacts.points_cube_m,
        [[0, HALF_WIDTH_M, 0], [HALF_WIDTH_M, 0, 0], [-HALF_WIDTH_M, 0, 0]],
        atol=1e-12,
    )
    with pytest.raises(ValueError, match="finite"):
        contacts_from_action(np.full(6, np.nan), 0.0)
