"""``identify``'s cube mass: the force balance of a still grasp, on synthetic logs whose
mass is known."""

import numpy as np
import pytest

from trifinger_hrl import robot
from trifinger_hrl.control.finger_chain import ClosedFormKinematics
from trifinger_hrl.diagnostics.identify_cube import GRAVITY_MPS2, WINDOW_TICKS, cube_mass

TORQUE_NOISE_NM = 0.01


def held_log(mass_kg=0.094, n_steps=20_000, seed=0, moving_every=4_000):
    """A cube of ``mass_kg`` held by three tips that also squeeze it (internal forces that
    cancel). The arm rests but for a slow move of 500 ticks every ``moving_every``;
    measured torques ``g(q) + Jᵀ F`` carry N(0, 0.01 N·m) noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_steps)
    moving = (t % moving_every) < 500
    q = np.tile(robot.JOINT_POS_DEFAULT_RAD + 0.1, (n_steps, 1))
    q[moving] += 0.1 * np.sin(2 * np.pi * t[moving] / 500)[:, None]
    dq = np.gradient(q, axis=0) * 1000
    kinematics = ClosedFormKinematics()
    tips, jacobians = kinematics.tips_and_jacobians(q)
    inward = tips.mean(axis=1, keepdims=True) - tips
    inward /= np.linalg.norm(inward, axis=2, keepdims=True)
    squeeze = 1.5 * inward - (1.5 * inward).mean(axis=1, keepdims=True)  # sums to zero
    forces = squeeze + [0.0, 0.0, mass_kg * GRAVITY_MPS2 / 3]
    torque = kinematics.gravity(q) + np.einsum("tfij,tfi->tfj", jacobians, forces).reshape(-1, 9)
    torque += rng.normal(0.0, TORQUE_NOISE_NM, torque.shape)
    return {
        "t": t,
        "robot_position": q,
        "robot_velocity": dq,
        "robot_torque": torque,
        "object_position": np.tile([0.0, 0.0, 0.08], (n_steps, 1)),
        "status": np.full(n_steps, 1, dtype=np.int16),
        "status_names": np.array(["approach", "carry"]),
    }


@pytest.mark.parametrize("mass_kg", [0.094, 0.169])
def test_a_known_mass_is_recovered_within_its_interval(mass_kg):
    found = cube_mass([held_log(mass_kg)])
    assert found.low <= mass_kg <= found.high
    assert found.value == pytest.approx(mass_kg, rel=0.02)
    # 5 still stretches of about 3 500 ticks: 6 or 7 windows each, none of the moving ticks
    assert 5 * 6 <= found.samples <= 5 * (3_500 // WINDOW_TICKS)


def test_a_cube_on_the_table_or_not_carried_gives_no_mass():
    log = held_log()
    log["object_position"][:, 2] = 0.5 * robot.CUBE_WIDTH_M  # resting: the table carries it
    assert cube_mass([log]).value is None
    log = held_log()
    log["status"][:] = 0  # never carried
    found = cube_mass([log])
    assert found.value is None and "fewer than 3" in found.not_identifiable


def test_nan_rows_split_windows_instead_of_entering_them():
    log = held_log(seed=1)
    log["robot_torque"][1_000:1_010] = np.nan
    log["robot_position"][9_000:9_001] = np.nan
    found = cube_mass([log])
    assert found.value == pytest.approx(0.094, rel=0.02)
    assert found.samples < 5 * (3_500 // WINDOW_TICKS)


def test_torques_that_do_not_carry_the_cube_give_no_mass():
    log = held_log()
    log["robot_torque"][:] = 0.0  # a log without torque readings
    found = cube_mass([log])
    assert found.value is None and "not a positive mass" in found.not_identifiable
