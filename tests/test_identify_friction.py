"""``identify``'s friction bound: what held contacts used, on synthetic logs whose forces
are known."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from test_identify_cube import TORQUE_NOISE_NM
from trifinger_hrl import robot
from trifinger_hrl.control.finger_chain import ClosedFormKinematics
from trifinger_hrl.diagnostics.identify_friction import friction_lower_bound

#: each finger's ‖F_t‖ / f_n in the synthetic grasp
RATIOS = (0.15, 0.3, 0.42)


def face_normal(cube_to_world, tip_from_cube_m):
    """The inward normal of the side face a tip at this horizontal angle touches."""
    x, y, _ = cube_to_world.T @ tip_from_cube_m
    local = (
        np.array([-np.sign(x), 0.0, 0.0]) if abs(x) > abs(y) else np.array([0.0, -np.sign(y), 0.0])
    )
    return cube_to_world @ local


def grasp_log(ratios=RATIOS, pressing_N=2.0, yaw_deg=20.0, n_steps=6_000, seed=0):
    """Three tips resting on the side faces of a cube (yawed by ``yaw_deg``) at their
    centroid; tip i presses with ``pressing_N`` along its face's inward normal and with
    ``ratios[i] · pressing_N`` straight up (tangent to a side face)."""
    rng = np.random.default_rng(seed)
    q = np.tile(robot.JOINT_POS_DEFAULT_RAD + 0.1, (n_steps, 1))
    kinematics = ClosedFormKinematics()
    tips, jacobians = kinematics.tips_and_jacobians(q)
    cube_m = tips[0].mean(axis=0)
    rotation = Rotation.from_euler("z", yaw_deg, degrees=True)
    forces = np.zeros((3, 3))
    for finger in range(3):
        normal = face_normal(rotation.as_matrix(), tips[0, finger] - cube_m)
        forces[finger] = pressing_N * (normal + [0.0, 0.0, ratios[finger]])
    torque = kinematics.gravity(q) + np.einsum("tfij,fi->tfj", jacobians, forces).reshape(-1, 9)
    torque += rng.normal(0.0, TORQUE_NOISE_NM, torque.shape)
    return {
        "t": np.arange(n_steps),
        "robot_position": q,
        "robot_velocity": np.zeros_like(q),
        "robot_torque": torque,
        "object_position": np.tile(cube_m, (n_steps, 1)),
        "object_orientation": np.tile(rotation.as_quat(), (n_steps, 1)),
        "status": np.full(n_steps, 1, dtype=np.int16),
        "status_names": np.array(["approach", "carry"]),
    }


def test_the_bound_is_what_the_held_contacts_used():
    bound = friction_lower_bound([grasp_log()])
    assert bound.windows == 12 and bound.contacts == 36
    assert bound.largest == pytest.approx(max(RATIOS), abs=0.01)
    # the 90 % quantile of twelve each of 0.15, 0.3 and 0.42 is the largest finger's
    assert bound.lower == pytest.approx(0.42, abs=0.01) and bound.lower <= bound.largest
    assert "at least 0.42" in bound.text()


def test_contacts_that_do_not_press_and_logs_without_a_carry_give_no_bound():
    idle = friction_lower_bound([grasp_log(pressing_N=0.1)])  # under MIN_NORMAL_N
    assert idle.lower is None and "no tip pressed" in idle.not_identifiable
    log = grasp_log()
    log["status"][:] = 0  # never carried
    none = friction_lower_bound([log])
    assert none.lower is None and "fewer than 3" in none.not_identifiable


def test_a_lost_orientation_leaves_its_windows_out():
    log = grasp_log()
    log["object_orientation"][:3_000] = np.nan  # the first six windows
    bound = friction_lower_bound([log])
    assert bound.contacts == 18 and bound.lower == pytest.approx(0.42, abs=0.01)


def test_a_bound_above_the_ranges_lowest_mu_raises_the_cube_friction_range():
    from trifinger_hrl.diagnostics.identify_friction import FrictionBound
    from trifinger_hrl.diagnostics.identify_ranges import identified_ranges
    from trifinger_hrl.platform.randomized import TRAINING_RANDOMIZATION as base

    def ranges(bound):
        # the camera, the motors and the mass play no part in the friction range
        tracker, motors, mass = _unidentified()
        return identified_ranges(tracker, motors, mass, bound)

    # the training ranges' lowest μ: 1.0 × 0.6 (cube) × 0.5 × 0.6 (tip) = 0.18
    raised, notes = ranges(FrictionBound(0.27, 12, 36, 0.3))  # the cube's end is enough
    assert raised.cube_friction_scale == pytest.approx((0.9, 1.0))
    assert raised.tip_friction_scale == base.tip_friction_scale
    assert not any(n.startswith("cube_friction_scale") for n in notes)
    both, _ = ranges(FrictionBound(0.39, 12, 36, 0.5))  # then the tip's: 1.0 × 0.78 × 0.5
    assert both.cube_friction_scale == (1.0, 1.0)
    assert both.tip_friction_scale == pytest.approx((0.78, 1.2))
    capped, _ = ranges(FrictionBound(0.9, 12, 36, 1.0))  # never past the ranges' tops
    assert capped.cube_friction_scale == (1.0, 1.0) and capped.tip_friction_scale == (1.2, 1.2)
    kept, notes = ranges(FrictionBound(0.1, 12, 36, 0.2))
    assert kept.cube_friction_scale == base.cube_friction_scale
    assert kept.tip_friction_scale == base.tip_friction_scale
    assert any("below the ranges' lowest μ 0.18" in n for n in notes)
    none, notes = ranges(FrictionBound(None, 1, 0, not_identifiable="1 windows"))
    assert none.cube_friction_scale == base.cube_friction_scale
    assert any("(1 windows)" in n for n in notes)


def _unidentified():
    """Tracker, motor and mass figures of a log with nothing in it."""
    from trifinger_hrl.diagnostics.identify import identify
    from trifinger_hrl.diagnostics.identify_cube import cube_mass
    from trifinger_hrl.diagnostics.identify_motors import identify_motors

    log = grasp_log(n_steps=200)
    log["status"][:] = 0
    log |= {k: np.full(200, v) for k, v in (("object_timestamp", 0.0), ("object_confidence", 1.0))}
    log |= {"command_torque": np.zeros((200, 9)), "command_position": np.full((200, 9), np.nan)}
    return identify([log]), identify_motors([log]), cube_mass([log])
