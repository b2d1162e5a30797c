"""The task-space joint-torque law. It returns what the law asks for, unclipped: the
safety layer (``platform/safety.py``) alone clips to ``trifingerpro_limits`` and counts it.

Per finger ``i``, PD plus feed-forward force plus gravity::

    τ_i = J_iᵀ (Kp (x_ref − x) + Kd (ẋ_ref − ẋ) + f_i) + g_i(q),   ẋ = J_i q̇_i
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TipImpedanceGains:
    stiffness_N_per_m: float = 250.0
    damping_Ns_per_m: float = 4.0


def tip_velocities(jacobians: np.ndarray, dq_radps: np.ndarray) -> np.ndarray:
    """Fingertip velocities [m/s], (…, 3, 3), from the (…, 3, 3, 3) block Jacobians and
    joint velocities (…, 9): any leading batch axes."""
    return np.einsum("...fij,...fj->...fi", jacobians, dq_radps.reshape(jacobians.shape[:-1]))


def task_space_torque(
    jacobians: np.ndarray,
    tip_pos_world: np.ndarray,
    tip_vel_world: np.ndarray,
    tip_pos_ref: np.ndarray,
    tip_vel_ref: np.ndarray,
    tip_force_ff_N: np.ndarray,
    gravity_Nm: np.ndarray,
    gains: TipImpedanceGains,
) -> np.ndarray:
    """Joint torques [N·m] (…, 9) of the task-space law above (leading axes: the batch)."""
    force = (
        gains.stiffness_N_per_m * (tip_pos_ref - tip_pos_world)
        + gains.damping_Ns_per_m * (tip_vel_ref - tip_vel_world)
        + tip_force_ff_N
    )
    torque = np.einsum("...fij,...fi->...fj", jacobians, force)
    return torque.reshape(gravity_Nm.shape) + gravity_Nm
