"""The heaviest cube three fingertips can hold still, given the motors' torque limits.

For contacts ``p_i`` with inward normals ``n_i`` and the fingers in the pose that puts
the tips there (``q`` by inverse kinematics), the holdable weight ``W`` is the linear
programme::

    maximise    W
    subject to  G f = [0, 0, W, 0, 0, 0]             (hold the weight, no net torque)
                f_i·n_i ≥ 0,  |f_i·t_ik| ≤ μ f_i·n_i (press, friction pyramid)
                |J_i(q)ᵀ f_i + g_i(q)| ≤ τ_max        (every motor, gravity included)

and the holdable mass is ``W / 9.81``. It is an upper bound for any controller with
those contacts: exact forces, no acceleration, no tracking error. A cube heavier than
this, or one with a smaller tip–cube ``μ``, cannot be lifted there by side contacts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from trifinger_hrl.control.grasp_qp import (
    GraspForceQP,
    GraspQPConfig,
    grasp_matrix,
    motor_constraints,
)
from trifinger_hrl.control.kinematics import TriFingerKinematics
from trifinger_hrl.geometry import Contacts, rot_z

GRAVITY_MPS2 = 9.81
REACH_TOLERANCE_M = 1e-3  # inverse kinematics leaves a tip further off: out of reach
_UNBOUNDED_NORMAL_N = 1e3  # no cap on the normal force but the motors'


@dataclass(frozen=True)
class Capacity:
    holdable_mass_kg: float  # 0 when nothing can be held (a finger's gravity alone is over)
    tip_pos_error_m: float  # how far inverse kinematics left the tips from the contacts
    forces_world_N: np.ndarray  # (3, 3) the forces at the optimum

    @property
    def reached(self) -> bool:
        """The fingertips reach the contacts (within ``REACH_TOLERANCE_M``)."""
        return self.tip_pos_error_m < REACH_TOLERANCE_M

    @property
    def reached_mass_kg(self) -> float:
        """``holdable_mass_kg`` where the tips reach the contacts, else 0."""
        return self.holdable_mass_kg if self.reached else 0.0


def contacts_capacity(
    kinematics: TriFingerKinematics,
    contacts: Contacts,
    cube_pos_world_m: np.ndarray,
    yaw_rad: float,
    friction_coefficient: float,
) -> Capacity:
    """``holdable_mass`` of ``contacts`` (in the cube's working frame) on a cube at
    ``cube_pos_world_m`` [m] turned by ``yaw_rad`` about the vertical."""
    points, outward = contacts.in_world(np.asarray(cube_pos_world_m, float), rot_z(yaw_rad))
    return holdable_mass(kinematics, points, -outward, cube_pos_world_m, friction_coefficient)


def holdable_mass(
    kinematics: TriFingerKinematics,
    contact_points_world: np.ndarray,
    inward_normals: np.ndarray,
    cube_center_world: np.ndarray,
    friction_coefficient: float,
    tip_radius_m: float = 0.0095,
) -> Capacity:
    """The LP above for contacts in the world frame (tip centres ``tip_radius_m`` outside)."""
    points = np.asarray(contact_points_world, dtype=float)
    normals = np.asarray(inward_normals, dtype=float)
    tip_targets = points - normals * tip_radius_m
    q = kinematics.inverse(tip_targets)
    tip_error = float(np.abs(kinematics.tip_positions(q) - tip_targets).max())
    qp = GraspForceQP(
        GraspQPConfig(
            friction_coefficient=friction_coefficient,
            min_normal_force_N=0.0,
            unopposed_min_normal_force_N=0.0,
            max_normal_force_N=_UNBOUNDED_NORMAL_N,
        )
    )
    contact_a, contact_b = qp.constraints(normals)
    motor_a, motor_b = motor_constraints(kinematics.tip_jacobians(q), kinematics.gravity(q))
    a_ub = np.hstack([np.vstack([contact_a, motor_a]), np.zeros((len(contact_b) + 18, 1))])
    b_ub = np.concatenate([contact_b, motor_b])
    a_eq = np.hstack([grasp_matrix(points, cube_center_world), np.zeros((6, 1))])
    a_eq[2, 9] = -1.0  # Σ f_z − W = 0
    cost = np.zeros(10)
    cost[9] = -1.0
    result = linprog(
        cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=np.zeros(6), bounds=[(None, None)] * 10
    )
    if not result.success:  # infeasible: gravity alone is over a limit
        return Capacity(0.0, tip_error, np.zeros((3, 3)))
    weight_N = max(0.0, float(result.x[9]))  # the solver may return −1e-12 for 0
    return Capacity(weight_N / GRAVITY_MPS2, tip_error, result.x[:9].reshape(3, 3))
