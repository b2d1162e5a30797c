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


def _lines_distance(p, u, q, v):
    """Distance between the lines p + s u and q + t v."""
    normal = np.cross(u, v)
    return abs(np.dot(q - p, normal)) / np.linalg.norm(normal)


def test_the_lone_finger_is_moved_onto_the_hinge_of_the_pair():
    from trifinger_hrl.control.grasp_qp import unopposed
    from trifinger_hrl.skills.hinge import onto_hinge

    band_m = USABLE_FRACTION * HALF_WIDTH_M
    moved_any = 0
    for _ in range(200):
        contacts = contacts_from_action(RNG.uniform(-1, 1, 6), RNG.uniform(-0.7, 0.7))
        lone = np.flatnonzero(unopposed(-contacts.normals_cube))
        moved = onto_hinge(contacts, band_m)
        points, before = moved.points_cube_m, contacts.points_cube_m
        if len(lone) != 1:  # no hinge: nothing moves
            assert np.array_equal(points, before)
            continue
        lone_finger = int(lone[0])
        others = [i for i in range(3) if i != lone_finger]
        changed = np.flatnonzero(np.any(points != before, axis=1))
        assert set(changed) <= {lone_finger}  # only the lone finger moves, and only up or down
        assert np.array_equal(points[lone_finger, :2], before[lone_finger, :2])
        assert abs(points[lone_finger, 2]) <= band_m + 1e-12
        assert np.array_equal(moved.normals_cube, contacts.normals_cube)
        a, b = points[others[0]], points[others[1]]
        gap = _lines_distance(points[lone_finger], contacts.normals_cube[lone_finger], a, b - a)
        if abs(points[lone_finger, 2]) < band_m:  # not held by the band: on the hinge
            assert gap < 1e-9
        moved_any += bool(len(changed))
    assert moved_any > 50


def test_a_lone_contact_off_the_hinge_is_levelled_to_it():
    """The pair at heights +11.7 and −5.8 mm (a learned planner's choice): the lone finger,
    half-way between them along the hinge, goes to +2.95 mm."""
    from trifinger_hrl.skills.hinge import onto_hinge

    contacts = contacts_from_action(np.array([0.0, 0.5, 0.0, 0.6, 0.0, -0.3]), 0.0)
    assert contacts.faces == (1, 0, 2)  # finger 0 alone on +y, fingers 1 and 2 on ±x
    heights = onto_hinge(contacts, 0.0195).points_cube_m[:, 2]
    pair = contacts.points_cube_m[1:, 2]
    np.testing.assert_allclose(heights, [pair.mean(), *pair], atol=1e-12)
    low = contacts_from_action(np.array([0.0, 0.5, 0.0, -0.9, 0.0, -0.9]), 0.0)
    assert onto_hinge(low, 0.005).points_cube_m[0, 2] == -0.005  # held inside the band
