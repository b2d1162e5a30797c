"""Kinematics and dynamics of the TriFingerPro with pinocchio.

The model is the ``trifingerpro.urdf`` of ``robot_properties_fingers``; the three
fingertip frames are ``finger_tip_link_{0,120,240}``. Finger ``i`` owns joints
``3i … 3i+2``, so the tip Jacobian is block diagonal: one 3×3 block per finger.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import robot_properties_fingers

from trifinger_hrl import robot
from trifinger_hrl.platform.command import clip_joint_targets

URDF_PATH = Path(robot_properties_fingers.__file__).parent / "urdf" / "pro" / "trifingerpro.urdf"
TIP_FRAMES = ("finger_tip_link_0", "finger_tip_link_120", "finger_tip_link_240")
_EYE3 = np.eye(3)


def dls_matrix(jacobians: np.ndarray, damping: float = 1e-4) -> np.ndarray:
    """Per finger ``M_i = J_iᵀ (J_i J_iᵀ + λ I)⁻¹`` (3, 3, 3) for 3×3 blocks ``J_i``.

    ``(J_i J_iᵀ + λ I)`` is symmetric, so ``M_i = ((J_i J_iᵀ + λ I)⁻¹ J_i)ᵀ``: one solve.
    """
    gram = jacobians @ jacobians.transpose(0, 2, 1) + damping * _EYE3
    return np.linalg.solve(gram, jacobians).transpose(0, 2, 1)


def dls_joint_step(jacobians: np.ndarray, tip_residual: np.ndarray, damping: float = 1e-4):
    """Joint step [rad] (9,) ``Δq_i = J_iᵀ (J_i J_iᵀ + λ I)⁻¹ e_i`` for (3, 3, 3) blocks ``J_i``."""
    return apply_blocks(dls_matrix(jacobians, damping), tip_residual)


def apply_blocks(blocks: np.ndarray, per_finger: np.ndarray) -> np.ndarray:
    """``(B_i v_i)`` for every finger, flattened to (9,): (3, 3, 3) blocks times (3, 3) rows."""
    return (blocks @ per_finger[:, :, None]).ravel()


@dataclass(frozen=True)
class IKResult:
    q_rad: np.ndarray  # joint solution, 9 values, inside the joint limits
    tip_error_m: np.ndarray  # remaining ‖x_target − x(q)‖ per finger [m]
    iterations: int
    success: bool  # every finger within tolerance


class TriFingerKinematics:
    """Fingertip positions, Jacobians, gravity, RNEA and a damped-least-squares IK."""

    def __init__(self, urdf_path: Path = URDF_PATH) -> None:
        self.model = pin.buildModelFromUrdf(str(urdf_path))
        self.data = self.model.createData()
        self._tip_ids = [self.model.getFrameId(name) for name in TIP_FRAMES]
        if self.model.nq != robot.N_JOINTS:
            raise ValueError(f"expected a 9-joint model, {urdf_path} has {self.model.nq}")

    def tip_positions(self, q_rad: np.ndarray) -> np.ndarray:
        """Fingertip positions in the world frame [m], shape (3, 3): row i is finger i."""
        pin.forwardKinematics(self.model, self.data, q_rad)
        return np.array(
            [pin.updateFramePlacement(self.model, self.data, i).translation for i in self._tip_ids]
        )

    def tip_jacobians(self, q_rad: np.ndarray) -> np.ndarray:
        """Translational tip Jacobians ∂x_i/∂q_i, shape (3, 3, 3): block i is finger i's 3×3."""
        pin.computeJointJacobians(self.model, self.data, q_rad)
        pin.updateFramePlacements(self.model, self.data)
        blocks = np.empty((3, 3, 3))
        for finger, frame in enumerate(self._tip_ids):
            jac = pin.getFrameJacobian(
                self.model, self.data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            )
            blocks[finger] = jac[:3, 3 * finger : 3 * finger + 3]
        return blocks

    def tips_and_jacobians(self, q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Both at once, one kinematics pass (the control-loop path)."""
        pin.computeJointJacobians(self.model, self.data, q_rad)
        pin.updateFramePlacements(self.model, self.data)
        tips = np.empty((3, 3))
        blocks = np.empty((3, 3, 3))
        for finger, frame in enumerate(self._tip_ids):
            tips[finger] = self.data.oMf[frame].translation
            jac = pin.getFrameJacobian(
                self.model, self.data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            )
            blocks[finger] = jac[:3, 3 * finger : 3 * finger + 3]
        return tips, blocks

    def gravity(self, q_rad: np.ndarray) -> np.ndarray:
        """Joint torques g(q) that hold the fingers against gravity [N·m]."""
        return pin.computeGeneralizedGravity(self.model, self.data, q_rad).copy()

    def rnea(self, q_rad: np.ndarray, v_radps: np.ndarray, a_radps2: np.ndarray) -> np.ndarray:
        """Inverse dynamics τ = M(q) a + C(q, v) v + g(q) [N·m]."""
        return pin.rnea(self.model, self.data, q_rad, v_radps, a_radps2).copy()

    def ik_step(
        self, tip_targets_world: np.ndarray, q_rad: np.ndarray, damping: float = 1e-4
    ) -> tuple[np.ndarray, np.ndarray]:
        """One damped-least-squares step per finger, clipped to the joint limits.

        ``Δq_i = J_iᵀ (J_i J_iᵀ + λ I)⁻¹ (x_target,i − x_i(q))``. Returns the new joints
        and the fingertip error ‖x_target − x(q)‖ [m] *before* the step.
        """
        tips, jacobians = self.tips_and_jacobians(q_rad)
        residual = tip_targets_world - tips
        q_new = clip_joint_targets(q_rad + dls_joint_step(jacobians, residual, damping))
        return q_new, np.sqrt(np.einsum("ij,ij->i", residual, residual))

    def inverse_kinematics(
        self,
        tip_targets_world: np.ndarray,
        q_init_rad: np.ndarray,
        tolerance_m: float = 1e-4,
        max_iterations: int = 10,
        damping: float = 1e-4,
    ) -> IKResult:
        """Repeated ``ik_step`` until every fingertip is within ``tolerance_m``.

        Converges quadratically near a solution; an unreachable target ends at the
        closest configuration found and reports ``success=False``.
        """
        targets = np.asarray(tip_targets_world, dtype=float).reshape(3, 3)
        q = clip_joint_targets(np.array(q_init_rad, dtype=float))
        for iteration in range(max_iterations):
            q_next, error = self.ik_step(targets, q, damping)
            if np.all(error < tolerance_m):
                return IKResult(q, error, iteration, True)
            q = q_next
        error = np.linalg.norm(targets - self.tip_positions(q), axis=1)
        return IKResult(q, error, max_iterations, bool(np.all(error < tolerance_m)))
