"""Fingertip forces that produce a desired cube wrench: a small QP (daqp).

With contact points ``p_i`` (world), the cube centre ``c`` and the force ``f_i``
that finger ``i`` applies to the cube, the wrench on the cube is ``w = G f`` with
the grasp matrix ``G = [[I, I, I], [[p_1 − c]×, [p_2 − c]×, [p_3 − c]×]]`` (6×9).
The QP is::

    minimise    ‖W (G f − w)‖² + ε ‖f‖²     W = diag(1, 1, 1, 1/ℓ, 1/ℓ, 1/ℓ)
    subject to  f_i·n_i ≥ f_min,i                     (press, never pull)
                f_i·n_i ≤ f_max
                |f_i·t_ik| ≤ μ f_i·n_i,  k = 1, 2     (friction pyramid)

where ``n_i`` is the inward contact normal and ``ℓ`` a lever length (half the cube
width) that puts torque errors on the scale of force errors. A finger that no other
finger presses against (``unopposed``: no normal within ``OPPOSED_COS`` of ``−n_i``)
gets the smaller ``f_min``: whatever it presses must be held by the others' friction,
which then cannot hold the cube's weight. The constraints are always feasible,
so the QP always returns forces; ``feasible`` says whether ``G f = w`` was met.

Only the wrench changes while a grasp holds: the lever arms ``p_i − c`` are the
fingertips' fixed offsets from the cube's centre. So everything else (``G``, the
Hessian ``(WG)ᵀWG + εI``, the map from ``w`` to the gradient ``−(WG)ᵀW w``, the
inequalities) is built once per grasp (``GraspProblem``), and a solve at 50 Hz is
one matrix-vector product and one call of daqp's own ``solve``. (``qpsolvers.solve_qp``
gives the same solution but builds and checks its problem on every call: about two
thirds of a solve's time in the 1 kHz loop; ``tests/test_control.py`` checks the two agree.)
"""

from __future__ import annotations

from ctypes import c_int
from dataclasses import dataclass

import daqp
import numpy as np

from trifinger_hrl import robot

_FORCE_ROWS = np.hstack([np.eye(3)] * 3)
OPPOSED_COS = -0.9  # two inward normals this anti-parallel press against each other


def unopposed(inward_normals: np.ndarray) -> np.ndarray:
    """(3,) bool: finger i's normal has no other finger's normal roughly opposite it."""
    cosines = np.asarray(inward_normals) @ np.asarray(inward_normals).T
    np.fill_diagonal(cosines, 1.0)
    return ~(cosines < OPPOSED_COS).any(axis=1)


def grasp_matrix(contact_points_world: np.ndarray, cube_center_world: np.ndarray) -> np.ndarray:
    """6×9 map from stacked contact forces [N] to the cube wrench [N, N·m] about its centre."""
    points = np.asarray(contact_points_world, dtype=float)[None]
    return grasp_matrices(points, np.asarray(cube_center_world, dtype=float)[None])[0]


_FINGER_COLUMNS = 3 * np.arange(3)


def grasp_matrices(contact_points_world: np.ndarray, cube_center_world: np.ndarray) -> np.ndarray:
    """``grasp_matrix`` of a batch: contacts (B, 3, 3) and centres (B, 3) → (B, 6, 9)."""
    r = contact_points_world - cube_center_world[:, None, :]  # lever arms, (B, 3, 3)
    grasp = np.zeros((len(r), 6, 9))
    grasp[:, :3] = _FORCE_ROWS
    cols = _FINGER_COLUMNS
    # the torque rows: block i is [r_i]×, the cross-product matrix of finger i's lever arm
    grasp[:, 3, cols + 1], grasp[:, 3, cols + 2] = -r[:, :, 2], r[:, :, 1]
    grasp[:, 4, cols], grasp[:, 4, cols + 2] = r[:, :, 2], -r[:, :, 0]
    grasp[:, 5, cols], grasp[:, 5, cols + 1] = -r[:, :, 1], r[:, :, 0]
    return grasp


def motor_constraints(
    jacobians: np.ndarray,
    gravity_Nm: np.ndarray,
    torque_bound_Nm: float = robot.TORQUE_LIMIT_NM,
) -> tuple[np.ndarray, np.ndarray]:
    """``A f ≤ b`` (18 rows) for ``|J_iᵀ f_i + g_i| ≤ torque_bound_Nm`` on every joint.

    ``jacobians``: the tips' (3, 3, 3) blocks; ``f_i`` is the force finger ``i``
    applies to the cube, so its motors produce ``J_iᵀ f_i`` on top of gravity.
    """
    rows = np.zeros((18, 9))
    bounds = np.empty(18)
    g = np.asarray(gravity_Nm, dtype=float).reshape(3, 3)
    for i in range(3):
        rows[6 * i : 6 * i + 3, 3 * i : 3 * i + 3] = jacobians[i].T
        rows[6 * i + 3 : 6 * i + 6, 3 * i : 3 * i + 3] = -jacobians[i].T
        bounds[6 * i : 6 * i + 3] = torque_bound_Nm - g[i]
        bounds[6 * i + 3 : 6 * i + 6] = torque_bound_Nm + g[i]
    return rows, bounds


def _tangents(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([0.0, 0.0, 1.0]) if abs(normal[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    t1 = np.cross(normal, helper)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(normal, t1)


@dataclass(frozen=True)
class GraspQPConfig:
    friction_coefficient: float = 0.4  # μ used in the pyramid (PyBullet tip–cube μ is 0.5)
    min_normal_force_N: float = 1.0
    unopposed_min_normal_force_N: float = 0.3  # for a finger nothing presses against
    max_normal_force_N: float = 4.0
    regularisation: float = 1e-9  # ε, picks the smallest forces among exact solutions
    lever_m: float = 0.0325  # ℓ
    wrench_tolerance: float = 1e-6  # ‖G f − w‖ below this counts as met


@dataclass(frozen=True)
class GraspForces:
    forces_world_N: np.ndarray  # (3, 3): row i is the force finger i applies to the cube
    residual: float  # ‖G f − w‖
    feasible: bool  # the wrench was met within tolerance


class GraspForceQP:
    """Solves the grasp-force QP. ``constraints`` depends only on the normals, so a
    caller that keeps a grasp for many solves computes it once and passes it in."""

    def __init__(self, config: GraspQPConfig = GraspQPConfig()) -> None:
        self.config = config

    def min_normal_forces_N(self, inward_normals: np.ndarray) -> np.ndarray:
        """(3,) the least normal force [N] of each finger (smaller where ``unopposed``)."""
        cfg = self.config
        return np.where(
            unopposed(inward_normals), cfg.unopposed_min_normal_force_N, cfg.min_normal_force_N
        )

    def constraints(self, inward_normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Linear inequalities ``A f ≤ b`` of the friction pyramids and normal bounds."""
        cfg = self.config
        rows, bounds = [], []
        f_min = self.min_normal_forces_N(inward_normals)
        for i, normal in enumerate(inward_normals):
            t1, t2 = _tangents(normal)
            block = np.zeros((6, 9))
            sl = slice(3 * i, 3 * i + 3)
            block[0, sl] = -normal
            block[1, sl] = normal
            block[2, sl] = t1 - cfg.friction_coefficient * normal
            block[3, sl] = -t1 - cfg.friction_coefficient * normal
            block[4, sl] = t2 - cfg.friction_coefficient * normal
            block[5, sl] = -t2 - cfg.friction_coefficient * normal
            rows.append(block)
            bounds.append([-f_min[i], cfg.max_normal_force_N, 0, 0, 0, 0])
        return np.vstack(rows), np.concatenate(bounds).astype(float)

    def problem(self, lever_arms_m: np.ndarray, inward_normals: np.ndarray) -> GraspProblem:
        """The QP of one grasp: contacts at ``lever_arms_m`` (3, 3) from the cube's centre
        [m], pressing along ``inward_normals`` (3, 3); only the wrench is left open."""
        cfg = self.config
        normals = np.asarray(inward_normals, dtype=float)
        arms = np.asarray(lever_arms_m, dtype=float)
        grasp = grasp_matrices(arms[None], np.zeros((1, 3)))[0]
        weights = 1.0 / np.array([1.0, 1.0, 1.0] + [cfg.lever_m] * 3)
        weighted = grasp * weights[:, None]  # W G
        a_ineq, upper = self.constraints(normals)
        return GraspProblem(
            grasp=grasp,
            hessian=weighted.T @ weighted + cfg.regularisation * np.eye(9),
            gradient_of_wrench=-(weighted.T * weights),  # −(WG)ᵀ W
            a_ineq=a_ineq,
            upper=upper,
            lower=np.full(len(upper), -1e30),  # daqp's "no lower bound"
            sense=np.zeros(len(upper), dtype=c_int),  # every row an inequality
            squeeze_N=(normals * self.min_normal_forces_N(normals)[:, None]).ravel(),
        )

    def solve(
        self,
        contact_points_world: np.ndarray,
        inward_normals: np.ndarray,
        cube_center_world: np.ndarray,
        desired_wrench: np.ndarray,
    ) -> GraspForces:
        """Forces for ``desired_wrench = [F (N), τ (N·m)]``; never raises on infeasibility."""
        arms = np.asarray(contact_points_world, float) - np.asarray(cube_center_world, float)
        problem = self.problem(arms, inward_normals)
        wrench = np.asarray(desired_wrench, dtype=float)
        forces = solve_grasp_forces([problem], wrench[None])[0]
        residual = float(np.linalg.norm(problem.grasp @ forces.ravel() - wrench))
        return GraspForces(forces, residual, residual <= self.config.wrench_tolerance)


@dataclass(frozen=True)
class GraspProblem:
    """Everything of one grasp's QP but the wrench (``GraspForceQP.problem``)."""

    grasp: np.ndarray  # G (6, 9): stacked forces [N] → wrench [N, N·m]
    hessian: np.ndarray  # (WG)ᵀ WG + ε I (9, 9)
    gradient_of_wrench: np.ndarray  # −(WG)ᵀ W (9, 6): the gradient is this times w
    a_ineq: np.ndarray  # A (30, 9) of A f ≤ upper
    upper: np.ndarray  # (30,)
    lower: np.ndarray  # (30,) −1e30: none
    sense: np.ndarray  # (30,) daqp's constraint kinds (0: inequality)
    squeeze_N: np.ndarray  # (9,) the fallback: each finger at its least normal force


def solve_grasp_forces(problems: list[GraspProblem], wrenches: np.ndarray) -> np.ndarray:
    """Forces (B, 3, 3) [N] of B grasps for their wrenches (B, 6) [N, N·m], one daqp solve
    each; a grasp whose solve fails (numerically) gets its pure squeeze."""
    forces = np.empty((len(problems), 9))
    for k, problem in enumerate(problems):
        gradient = problem.gradient_of_wrench @ wrenches[k]
        solution, _, exitflag, _ = daqp.solve(
            problem.hessian, gradient, problem.a_ineq, problem.upper, problem.lower, problem.sense
        )
        forces[k] = solution if exitflag > 0 else problem.squeeze_N
    return forces.reshape(-1, 3, 3)
