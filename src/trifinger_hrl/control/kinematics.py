"""Kinematics and dynamics of the TriFingerPro with pinocchio.

The model is the ``trifingerpro.urdf`` of ``robot_properties_fingers``; the three
fingertip frames are ``finger_tip_link_{0,120,240}``. Finger ``i`` owns joints
``3i … 3i+2``, so the tip Jacobian is block diagonal: one 3×3 block per finger.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import robot_properties_fingers

from trifinger_hrl import robot

URDF_PATH = Path(robot_properties_fingers.__file__).parent / "urdf" / "pro" / "trifingerpro.urdf"
TIP_FRAMES = ("finger_tip_link_0", "finger_tip_link_120", "finger_tip_link_240")
_EYE3 = np.eye(3)


def dls_matrix(jacobians: np.ndarray, damping: float = 1e-4) -> np.ndarray:
    """Per finger ``M_i = J_iᵀ (J_i J_iᵀ + λ I)⁻¹`` (…, 3, 3, 3) for 3×3 blocks ``J_i``.

    ``(J_i J_iᵀ + λ I)`` is symmetric, so ``M_i = ((J_i J_iᵀ + λ I)⁻¹ J_i)ᵀ``: one solve.
    Leading axes are a batch.
    """
    gram = jacobians @ jacobians.swapaxes(-1, -2) + damping * _EYE3
    return np.linalg.solve(gram, jacobians).swapaxes(-1, -2)


def apply_blocks(blocks: np.ndarray, per_finger: np.ndarray) -> np.ndarray:
    """``(B_i v_i)`` for every finger, flattened to (…, 9): (…, 3, 3, 3) blocks times
    (…, 3, 3) rows."""
    product = blocks @ per_finger[..., None]
    return product.reshape(product.shape[:-3] + (robot.N_JOINTS,))


class TriFingerKinematics:
    """Fingertip positions, Jacobians and gravity torques of the three fingers (pinocchio)."""

    def __init__(self, urdf_path: Path = URDF_PATH) -> None:
        self.model = pin.buildModelFromUrdf(str(urdf_path))
        self.data = self.model.createData()
        self._tip_ids = [self.model.getFrameId(name) for name in TIP_FRAMES]
        if self.model.nq != robot.N_JOINTS:
            raise ValueError(f"expected a 9-joint model, {urdf_path} has {self.model.nq}")

    def tip_positions(self, q_rad: np.ndarray) -> np.ndarray:
        """Fingertip positions in the world frame [m], shape (3, 3): row i is finger i."""
        pin.forwardKinematics(self.model, self.data, q_rad)
        tips = np.empty((3, 3))  # filled row by row: cheaper than np.array of a list
        for finger, frame in enumerate(self._tip_ids):
            tips[finger] = pin.updateFramePlacement(self.model, self.data, frame).translation
        return tips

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
        """Both at once, one kinematics pass (the control-loop path).

        Only the three tip frames are placed (of the model's 46 frames), each before its
        Jacobian is read.
        """
        pin.computeJointJacobians(self.model, self.data, q_rad)
        tips = np.empty((3, 3))
        blocks = np.empty((3, 3, 3))
        for finger, frame in enumerate(self._tip_ids):
            tips[finger] = pin.updateFramePlacement(self.model, self.data, frame).translation
            jac = pin.getFrameJacobian(
                self.model, self.data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            )
            blocks[finger] = jac[:3, 3 * finger : 3 * finger + 3]
        return tips, blocks

    def gravity(self, q_rad: np.ndarray) -> np.ndarray:
        """Joint torques g(q) that hold the fingers against gravity [N·m]."""
        return pin.computeGeneralizedGravity(self.model, self.data, q_rad).copy()

    def batch(self) -> PinocchioBatch:
        """The same quantities over (N, 9) arrays, one pinocchio call per row."""
        return PinocchioBatch(self)

    def inverse(
        self,
        tip_targets_world: np.ndarray,
        q_start_rad: np.ndarray = robot.JOINT_POS_DEFAULT_RAD,
        iterations: int = 100,
        tolerance_m: float = 1e-6,
    ) -> np.ndarray:
        """Joint positions [rad] (9,) that put the tips at ``tip_targets_world`` (3, 3).

        Damped Newton steps ``Δq_i = M_i (x_ref,i − x_i)`` (``dls_matrix``), kept inside
        the joint limits; the best reachable pose when a target is out of reach.
        """
        q = np.array(q_start_rad, dtype=float)
        for _ in range(iterations):
            tips, jacobians = self.tips_and_jacobians(q)
            error = np.asarray(tip_targets_world) - tips
            if np.abs(error).max() < tolerance_m:
                break
            q = np.clip(
                q + apply_blocks(dls_matrix(jacobians), error),
                robot.JOINT_POS_LOW_RAD,
                robot.JOINT_POS_HIGH_RAD,
            )
        return q


class PinocchioBatch:
    """``TriFingerKinematics`` over a batch of configurations (N, 9), row by row.

    It has the interface of ``ClosedFormKinematics`` and is the faster of the two for
    one episode (the real robot's loop).
    """

    def __init__(self, kinematics: TriFingerKinematics) -> None:
        self.kinematics = kinematics

    def tip_positions(self, q_rad: np.ndarray) -> np.ndarray:
        """(N, 3, 3) tip positions [m]."""
        if len(q_rad) == 1:
            return self.kinematics.tip_positions(q_rad[0])[None]
        return np.array([self.kinematics.tip_positions(q) for q in q_rad])

    def tips_and_jacobians(self, q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3, 3) tip positions [m] and (N, 3, 3, 3) tip Jacobian blocks."""
        if len(q_rad) == 1:
            tips, jacobians = self.kinematics.tips_and_jacobians(q_rad[0])
            return tips[None], jacobians[None]
        tips = np.empty((len(q_rad), 3, 3))
        jacobians = np.empty((len(q_rad), 3, 3, 3))
        for row, q in enumerate(q_rad):
            tips[row], jacobians[row] = self.kinematics.tips_and_jacobians(q)
        return tips, jacobians

    def gravity(self, q_rad: np.ndarray) -> np.ndarray:
        """(N, 9) gravity torques [N·m]."""
        if len(q_rad) == 1:
            return self.kinematics.gravity(q_rad[0])[None]
        return np.array([self.kinematics.gravity(q) for q in q_rad])
