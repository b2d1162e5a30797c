"""Quintic paths, kinematics and dynamics, joint control and the grasp-force QP."""

import numpy as np
import pinocchio as pin
import pytest

from trifinger_hrl import robot
from trifinger_hrl.control.grasp_qp import GraspForceQP, GraspQPConfig, grasp_matrix, unopposed
from trifinger_hrl.control.joint_control import (
    TipImpedanceGains,
    task_space_torque,
    tip_velocities,
)
from trifinger_hrl.control.kinematics import TriFingerKinematics
from trifinger_hrl.control.quintic import check_durations, quintic_path, quintic_scaling
from trifinger_hrl.flags import all_true, any_true
from trifinger_hrl.skills.grasp_and_carry import SkillConfig

RNG = np.random.default_rng(42)


@pytest.fixture(scope="module")
def kin():
    return TriFingerKinematics()


def random_configurations(n):
    low, high = robot.JOINT_POS_LOW_RAD, robot.JOINT_POS_HIGH_RAD
    margin = 0.1 * (high - low)
    return RNG.uniform(low + margin, high - margin, (n, 9))


# -- quintic ------------------------------------------------------------------------------
def test_quintic_boundary_conditions():
    T = 0.8
    s0, ds0, dds0 = quintic_scaling(0.0, T)
    s1, ds1, dds1 = quintic_scaling(T, T)
    assert (s0, ds0, dds0) == (0.0, 0.0, 0.0)
    assert s1 == pytest.approx(1.0) and ds1 == pytest.approx(0.0) and dds1 == pytest.approx(0.0)
    # clamped outside [0, T]
    assert quintic_scaling(-1.0, T) == (0.0, 0.0, 0.0)
    assert quintic_scaling(2 * T, T)[0] == pytest.approx(1.0)


def test_quintic_derivatives_match_finite_differences():
    """A batch of two paths with their own start times and durations, (2, 3, 3) points."""
    start, end = np.zeros((2, 3, 3)), RNG.normal(size=(2, 3, 3))
    duration_s, begin_s = np.array([1.3, 0.7]), np.array([0.2, 0.5])
    h = 1e-6

    def path(t):
        return quintic_path(start, end, duration_s, begin_s, t)

    for t in np.linspace(0.55, 1.45, 7):
        p, v, a = path(t)
        p_plus, v_plus, _ = path(t + h)
        p_minus, v_minus, _ = path(t - h)
        np.testing.assert_allclose(v, (p_plus - p_minus) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(a, (v_plus - v_minus) / (2 * h), atol=1e-5)
    np.testing.assert_allclose(path(1.5)[0], end)
    np.testing.assert_allclose(path(1.25)[0][1], end[1])  # the second ended at 1.2 s
    assert not np.allclose(path(1.25)[0][0], end[0])


def test_a_single_path_gives_the_bits_it_gives_inside_a_batch():
    """One path (the real robot's carry) is scaled in scalar arithmetic; the same path as
    a row of a batch goes through array arithmetic. Both must give the same bits."""
    start, end = RNG.normal(size=(3, 3, 3)), RNG.normal(size=(3, 3, 3))
    duration_s, begin_s = np.array([1.3, 0.7, 0.9]), np.array([0.2, 0.5, 0.1])
    for t in (0.0, 0.3337, 0.61, 0.999, 1.2, 2.0):
        batch = quintic_path(start, end, duration_s, begin_s, t)
        for row in range(3):
            one = quintic_path(
                start[row : row + 1], end[row : row + 1], duration_s[[row]], begin_s[[row]], t
            )
            for of_one, of_batch in zip(one, batch, strict=True):
                assert of_one.shape == (1, 3, 3)
                assert of_one.tobytes() == of_batch[row : row + 1].tobytes()


def test_path_durations_are_checked_where_paths_are_made():
    check_durations("d", [0.1, 2.0])
    for bad in ([0.0], [1.0, -1.0], [np.inf]):
        with pytest.raises(ValueError, match="d must be positive"):
            check_durations("d", bad)
    with pytest.raises(ValueError, match="approach_leg_s"):
        SkillConfig(approach_leg_s=(0.7, 0.0, 0.3))


def test_the_loops_truth_tests_agree_with_numpys():
    for shape in ((0,), (1,), (3,), (64,), (2, 9)):
        for fill in (False, True, None):
            flags = RNG.random(shape) < 0.5 if fill is None else np.full(shape, fill)
            assert any_true(flags) == bool(flags.any())
            assert all_true(flags) == bool(flags.all())


# -- kinematics and dynamics ---------------------------------------------------------------
def test_tip_positions_match_pybullet_at_default(kin):
    from trifinger_hrl.platform import make_platform

    platform = make_platform("pybullet")
    q = robot.JOINT_POS_DEFAULT_RAD
    expected = np.array(platform.forward_kinematics(q))
    np.testing.assert_allclose(kin.tip_positions(q), expected, atol=1e-6)


def test_tip_jacobians_match_finite_differences(kin):
    h = 1e-7
    for q in random_configurations(5):
        jac = kin.tip_jacobians(q)
        tips, jac_both = kin.tips_and_jacobians(q)
        np.testing.assert_allclose(jac, jac_both)
        for finger in range(3):
            for j in range(3):
                dq = np.zeros(9)
                dq[3 * finger + j] = h
                numeric = (kin.tip_positions(q + dq) - kin.tip_positions(q - dq)) / (2 * h)
                np.testing.assert_allclose(jac[finger][:, j], numeric[finger], atol=1e-6)
                # a finger's joints never move another finger's tip
                other = [f for f in range(3) if f != finger]
                np.testing.assert_allclose(numeric[other], 0.0, atol=1e-9)


def test_the_one_pass_tips_are_the_forward_kinematics_tips_bit_for_bit(kin):
    """A carry's QP tick takes its tips from ``tips_and_jacobians``, the others from
    ``tip_positions``: the two must agree to the bit, or the QP ticks' commands change."""
    for q in random_configurations(20):
        assert kin.tips_and_jacobians(q)[0].tobytes() == kin.tip_positions(q).tobytes()


def test_gravity_torque_is_the_gradient_of_potential_energy(kin):
    h = 1e-6
    for q in random_configurations(3):
        potential = lambda x: pin.computePotentialEnergy(kin.model, kin.data, x)  # noqa: E731
        grad = [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(9)]
        np.testing.assert_allclose(kin.gravity(q), grad, atol=1e-6)


# -- joint control ---------------------------------------------------------------------------
def test_task_space_torque_is_jacobian_transpose_law_unclipped(kin):
    q = robot.JOINT_POS_DEFAULT_RAD
    tips, jac = kin.tips_and_jacobians(q)
    gravity = kin.gravity(q)
    gains = TipImpedanceGains(stiffness_N_per_m=100.0, damping_Ns_per_m=2.0)
    ref = tips + 0.001
    force_ff = np.full((3, 3), 0.2)
    zero = np.zeros((3, 3))
    torque = task_space_torque(jac, tips, zero, ref, zero, force_ff, gravity, gains)
    per_tip_force = (100.0 * 0.001 + 0.2) * np.ones(3)
    expected = np.concatenate([jac[f].T @ per_tip_force for f in range(3)]) + gravity
    np.testing.assert_allclose(torque, expected)
    # the law does not clip: the safety layer alone does (and counts it)
    huge = task_space_torque(jac, tips, zero, tips + 1.0, zero, zero, gravity, gains)
    assert np.abs(huge).max() > robot.TORQUE_LIMIT_NM
    np.testing.assert_allclose(tip_velocities(jac, np.ones(9))[1], jac[1] @ np.ones(3))


# -- grasp QP -------------------------------------------------------------------------------
H = robot.CUBE_WIDTH_M / 2
CENTER = np.array([0.0, 0.0, 0.06])
POINTS = CENTER + np.array([[0.0, H, 0.0], [H, 0.0, 0.0], [-H, 0.0, 0.0]])
INWARD = -np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])


def test_grasp_matrix_maps_forces_to_wrench():
    forces = RNG.normal(size=(3, 3))
    wrench = grasp_matrix(POINTS, CENTER) @ forces.ravel()
    np.testing.assert_allclose(wrench[:3], forces.sum(axis=0))
    torque = sum(np.cross(p - CENTER, f) for p, f in zip(POINTS, forces, strict=True))
    np.testing.assert_allclose(wrench[3:], torque)


@pytest.mark.parametrize(
    "wrench",
    [
        [0.0, 0.0, robot.CUBE_MASS_KG * 9.81, 0.0, 0.0, 0.0],
        [0.1, -0.2, 1.2, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.9, 0.005, -0.003, 0.002],
    ],
)
def test_feasible_wrench_is_met_inside_the_cones(wrench):
    config = GraspQPConfig()
    qp = GraspForceQP(config)
    result = qp.solve(POINTS, INWARD, CENTER, np.array(wrench))
    assert result.feasible and result.residual < 1e-6
    achieved = grasp_matrix(POINTS, CENTER) @ result.forces_world_N.ravel()
    np.testing.assert_allclose(achieved, wrench, atol=1e-6)
    least = qp.min_normal_forces_N(INWARD)
    for force, normal, f_min in zip(result.forces_world_N, INWARD, least, strict=True):
        normal_part = force @ normal
        tangential = np.linalg.norm(force - normal_part * normal)
        assert normal_part >= f_min - 1e-7
        assert normal_part <= config.max_normal_force_N + 1e-7
        # the pyramid is inscribed in the cone up to a factor √2
        assert tangential <= np.sqrt(2) * config.friction_coefficient * normal_part + 1e-7


def test_the_prepared_qp_solves_what_qpsolvers_solves():
    """One grasp's problem, built once, against ``qpsolvers.solve_qp`` built from scratch
    (the textbook form: minimise ½ fᵀ H f + gᵀ f subject to A f ≤ b)."""
    import qpsolvers

    qp = GraspForceQP()
    rng = np.random.default_rng(11)
    for _ in range(20):
        arms = POINTS - CENTER + rng.normal(0.0, 0.004, (3, 3))
        wrench = np.concatenate([rng.normal([0.0, 0.0, 0.92], 0.4), rng.normal(0.0, 0.01, 3)])
        weighted = grasp_matrix(arms, np.zeros(3)) / np.array([1, 1, 1] + [0.0325] * 3)[:, None]
        hessian = weighted.T @ weighted + qp.config.regularisation * np.eye(9)
        gradient = -weighted.T @ (wrench / np.array([1, 1, 1] + [0.0325] * 3))
        a_ineq, b_ineq = qp.constraints(INWARD)
        expected = qpsolvers.solve_qp(hessian, gradient, a_ineq, b_ineq, solver="daqp")
        got = qp.solve(CENTER + arms, INWARD, CENTER, wrench).forces_world_N
        # ε = 1e-9 leaves the minimiser flat to ~1e-7 N along the squeeze directions
        np.testing.assert_allclose(got.ravel(), expected, atol=1e-6)


def test_infeasible_wrench_gives_best_effort_and_flag():
    qp = GraspForceQP()
    result = qp.solve(POINTS, INWARD, CENTER, np.array([0.0, 0.0, 50.0, 0.0, 0.0, 0.0]))
    assert not result.feasible and result.residual > 1.0
    assert np.all(np.isfinite(result.forces_world_N))
    # best effort: as much lift as the cones allow
    assert result.forces_world_N[:, 2].sum() > 2.0


def test_the_unopposed_finger_presses_least():
    # fingers 1 and 2 press against each other on ±x; finger 0 alone on +y
    np.testing.assert_array_equal(unopposed(INWARD), [True, False, False])
    np.testing.assert_array_equal(
        unopposed(np.array([[1.0, 0, 0], [0, 1.0, 0], [-0.7, -0.7, 0]])), [True, True, True]
    )
    config = GraspQPConfig(min_normal_force_N=1.2, unopposed_min_normal_force_N=0.3)
    qp = GraspForceQP(config)
    np.testing.assert_allclose(qp.min_normal_forces_N(INWARD), [0.3, 1.2, 1.2])
    weight = np.array([0.0, 0.0, robot.CUBE_MASS_KG * 9.81, 0.0, 0.0, 0.0])
    forces = qp.solve(POINTS, INWARD, CENTER, weight).forces_world_N
    normal = np.einsum("ij,ij->i", forces, INWARD)
    assert normal[0] == pytest.approx(0.3, abs=1e-6) and np.all(normal[1:] >= 1.2 - 1e-7)
