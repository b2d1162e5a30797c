"""Closed-form fingertip kinematics and gravity of the TriFingerPro for a batch of configurations.

Finger ``f`` is a serial chain of three revolute joints ``k = 1, 2, 3``. Joint ``k`` sits at the
fixed placement ``(R_k, t_k)`` in its parent's frame and turns about the unit axis ``a_k`` by
``Rot(a, q) = a aᵀ + cos q (I − a aᵀ) + sin q [a]×``; pinocchio has already merged the fixed
URDF links in between into ``model.jointPlacements``, ``model.inertias`` and the tip frame's
placement ``t_tip``. In the world frame:

* forward kinematics ``o_k = o_{k−1} + W_{k−1} t_k``, ``W_k = W_{k−1} R_k Rot(a_k, q_k)``
  (``W_0 = I``, ``o_0 = 0``), tip ``x = o_3 + W_3 t_tip``;
* Jacobian columns ``∂x/∂q_k = (W_k a_k) × (x − o_k)``;
* gravity ``g(q)_k = −Σ_{l ≥ k} m_l ((W_k a_k) × (c_l − o_k)) · g_vec``, ``c_l`` the centre of
  mass of link ``l`` (the torque that holds the finger, as pinocchio's
  ``computeGeneralizedGravity``).

Each rotation is affine in its own ``(cos q_k, sin q_k)``, and every cross product pairs two
vectors turned by the same ``W_k`` (``(W a) × (W v) = W (a × v)``), so all 15 outputs of a
finger (tip, Jacobian, gravity) are multilinear in ``u_k = (1, cos q_k, sin q_k)``:
``y_f = Σ_{αβγ} C_f[αβγ] u_1[α] u_2[β] u_3[γ]``. The coefficients ``C_f`` (27 × 15) follow
once, at construction, from the chain above evaluated at ``q_k ∈ {0, π/2, π}``; a call forms
the 27 products and does one (1 × 27) @ (27 × 15) product per configuration and finger. Every
row's arithmetic is the same for any batch size, so a configuration's result does not depend
on the batch it came in.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from trifinger_hrl import robot
from trifinger_hrl.control.kinematics import TIP_FRAMES, URDF_PATH

_JOINTS_PER_FINGER = 3
_N_PRODUCTS = 3**_JOINTS_PER_FINGER
_N_OUTPUTS = 3 + 9 + 3  # tip position, tip Jacobian (row-major), gravity torques
# u = (1, cos q, sin q) at q = 0, π/2, π: exact, and invertible for the coefficients
_U_AT_SAMPLES = np.array([[1.0, 1.0, 0.0], [1.0, 0.0, 1.0], [1.0, -1.0, 0.0]])


@dataclass(frozen=True)
class _FingerChain:
    """One finger's parameters as read from the pinocchio model (joint k's frame: ``_in_joint``)."""

    rot_in_parent: np.ndarray  # (3, 3, 3) R_k
    pos_in_parent_m: np.ndarray  # (3, 3) t_k
    axis_in_joint: np.ndarray  # (3, 3) unit a_k
    mass_kg: np.ndarray  # (3,) link k
    com_in_joint_m: np.ndarray  # (3, 3) link k's centre of mass
    tip_in_joint_m: np.ndarray  # (3,) tip in the last joint's frame


def _skew(v: np.ndarray) -> np.ndarray:
    """``[v]×`` with ``[v]× w = v × w``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _revolute_axis(model: pin.Model, joint_id: int) -> np.ndarray:
    """Unit axis of a 1-DoF revolute joint in its own frame (its motion subspace)."""
    joint = model.joints[joint_id]
    if joint.nq != 1 or joint.nv != 1:
        raise ValueError(f"joint {model.names[joint_id]} has not one degree of freedom")
    data = joint.createData()
    joint.calc(data, np.zeros(1))
    motion = np.asarray(data.S).reshape(6)  # (linear, angular)
    if np.abs(motion[:3]).max() > 0.0 or not np.isclose(np.linalg.norm(motion[3:]), 1.0):
        raise ValueError(f"joint {model.names[joint_id]} is not revolute")
    return motion[3:].copy()


def _finger_chain(model: pin.Model, tip_frame: str, finger: int) -> _FingerChain:
    """Finger ``finger``'s chain from the world to ``tip_frame``: joints q[3f], q[3f+1], q[3f+2]."""
    if not model.existFrame(tip_frame):
        raise ValueError(f"the model has no frame {tip_frame}")
    frame = model.frames[model.getFrameId(tip_frame)]
    joint_ids = [frame.parentJoint]
    while model.parents[joint_ids[0]] != 0:
        joint_ids.insert(0, model.parents[joint_ids[0]])
    first_q = _JOINTS_PER_FINGER * finger
    if [model.joints[j].idx_q for j in joint_ids] != list(range(first_q, first_q + 3)):
        raise ValueError(f"{tip_frame} must hang from joints {first_q}…{first_q + 2} in series")
    placements = [model.jointPlacements[j] for j in joint_ids]
    inertias = [model.inertias[j] for j in joint_ids]
    return _FingerChain(
        rot_in_parent=np.array([p.rotation for p in placements]),
        pos_in_parent_m=np.array([p.translation for p in placements]),
        axis_in_joint=np.array([_revolute_axis(model, j) for j in joint_ids]),
        mass_kg=np.array([inertia.mass for inertia in inertias]),
        com_in_joint_m=np.array([inertia.lever for inertia in inertias]),
        tip_in_joint_m=frame.placement.translation.copy(),
    )


def _chain_outputs(
    chain: _FingerChain, cos_q: np.ndarray, sin_q: np.ndarray, gravity_world: np.ndarray
) -> np.ndarray:
    """The module docstring's chain at M joint (cos, sin) triples (M, 3): (M, 15) outputs."""
    joints = range(_JOINTS_PER_FINGER)
    rot_world = np.eye(3)
    origin_world_m = np.zeros(3)
    axes_world, origins_world_m, coms_world_m = [], [], []
    for k in joints:
        axis = chain.axis_in_joint[k]
        along = np.outer(axis, axis)
        joint_rot = (
            along
            + cos_q[:, k, None, None] * (np.eye(3) - along)
            + sin_q[:, k, None, None] * _skew(axis)
        )
        origin_world_m = origin_world_m + rot_world @ chain.pos_in_parent_m[k]
        rot_world = rot_world @ chain.rot_in_parent[k] @ joint_rot
        axes_world.append(rot_world @ axis)
        origins_world_m.append(origin_world_m)
        coms_world_m.append(origin_world_m + rot_world @ chain.com_in_joint_m[k])
    tip_world_m = origin_world_m + rot_world @ chain.tip_in_joint_m
    jacobian = np.stack(
        [np.cross(axes_world[k], tip_world_m - origins_world_m[k]) for k in joints], axis=-1
    )
    gravity_nm = np.stack(
        [
            -sum(
                chain.mass_kg[link]
                * np.cross(axes_world[k], coms_world_m[link] - origins_world_m[k])
                for link in joints[k:]
            )
            @ gravity_world
            for k in joints
        ],
        axis=-1,
    )
    return np.concatenate([tip_world_m, jacobian.reshape(-1, 9), gravity_nm], axis=-1)


def _product_coefficients(chain: _FingerChain, gravity_world: np.ndarray) -> np.ndarray:
    """``C`` (27, 15) with outputs ``= Σ C[αβγ] u_1[α] u_2[β] u_3[γ]`` (module docstring)."""
    samples = np.stack(np.meshgrid(*[np.arange(3)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    u = _U_AT_SAMPLES[samples]  # (27 samples, joint, 1|cos|sin)
    outputs = _chain_outputs(chain, u[..., 1], u[..., 2], gravity_world).reshape(3, 3, 3, -1)
    # outputs[ijk] = Σ U[i,α] U[j,β] U[k,γ] C[αβγ]: undo U along each joint's axis
    u_inv = np.linalg.inv(_U_AT_SAMPLES)
    return np.einsum("ai,bj,ck,ijko->abco", u_inv, u_inv, u_inv, outputs).reshape(
        _N_PRODUCTS, _N_OUTPUTS
    )


def _joint_products(q_rad: np.ndarray) -> np.ndarray:
    """``u_1[α] u_2[β] u_3[γ]`` (27, N, finger) for q (N, 9), ``u_k = (1, cos q_k, sin q_k)``.

    ``cos q = 2 / (1 + t²) − 1``, ``sin q = t · 2 / (1 + t²)`` with ``t = tan(q / 2)``: numpy's
    float64 tan is SIMD-vectorised here, its sin and cos are not (each ~4× slower).
    """
    n = q_rad.shape[0]
    tan_half = np.tan(0.5 * q_rad).reshape(n, 3, _JOINTS_PER_FINGER)
    two_over = 2.0 / (1.0 + tan_half * tan_half)
    u = np.empty((3, n, 3, _JOINTS_PER_FINGER))  # (1|cos|sin, N, finger, joint)
    u[0] = 1.0
    np.subtract(two_over, 1.0, out=u[1])
    np.multiply(tan_half, two_over, out=u[2])
    u_12 = u[:, None, ..., 0] * u[None, :, ..., 1]
    return (u_12[:, :, None] * u[None, None, ..., 2]).reshape(_N_PRODUCTS, n, 3)


class ClosedFormKinematics:
    """Tip positions, tip Jacobians and gravity torques of a batch of configurations (numpy).

    Same quantities as ``TriFingerKinematics`` for ``q_rad`` of shape (N, 9): tips (N, 3, 3),
    Jacobian blocks (N, 3, 3, 3) (block i = ∂x_i/∂q_i, world frame), gravity (N, 9) [N·m].
    The last batch's results are kept, so ``tips_and_jacobians(q)`` then ``gravity(q)`` costs
    one evaluation; every call returns fresh arrays.
    """

    def __init__(self, urdf_path: Path = URDF_PATH) -> None:
        model = pin.buildModelFromUrdf(str(urdf_path))
        if model.nq != robot.N_JOINTS:
            raise ValueError(f"expected a 9-joint model, {urdf_path} has {model.nq}")
        gravity_world = model.gravity.linear.copy()
        coefficients = [
            _product_coefficients(_finger_chain(model, frame, finger), gravity_world)
            for finger, frame in enumerate(TIP_FRAMES)
        ]
        # (finger, 27, 16): a zero 16th column, OpenBLAS's gemv is faster on 16 than on 15
        self._coefficients = np.pad(np.array(coefficients), ((0, 0), (0, 0), (0, 1)))
        self._last: tuple[bytes, np.ndarray] | None = None

    def tip_positions(self, q_rad: np.ndarray) -> np.ndarray:
        """Fingertip positions in the world frame [m], (N, 3, 3): [n, i] is finger i."""
        return self._outputs(q_rad)[:, :, :3].copy()

    def tips_and_jacobians(self, q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tips (N, 3, 3) [m] and translational tip Jacobians ∂x_i/∂q_i (N, 3, 3, 3)."""
        outputs = self._outputs(q_rad)
        return outputs[:, :, :3].copy(), outputs[:, :, 3:12].copy().reshape(-1, 3, 3, 3)

    def gravity(self, q_rad: np.ndarray) -> np.ndarray:
        """Joint torques g(q) that hold the fingers against gravity [N·m], (N, 9)."""
        return self._outputs(q_rad)[:, :, 12:15].copy().reshape(-1, robot.N_JOINTS)

    def _outputs(self, q_rad: np.ndarray) -> np.ndarray:
        """(N, finger, 16): tip, Jacobian, gravity per finger (then 0); reused for the same q."""
        q = np.asarray(q_rad, dtype=np.float64)
        if q.ndim != 2 or q.shape[1] != robot.N_JOINTS:
            raise ValueError(f"q_rad must have shape (N, {robot.N_JOINTS}), got {q.shape}")
        q = np.ascontiguousarray(q)
        key = q.tobytes()
        last = self._last
        if last is None or last[0] != key:
            products = _joint_products(q).transpose(1, 2, 0)[:, :, None, :]  # (N, finger, 1, 27)
            # one (1, 27) @ (27, 16) per configuration and finger: a fixed-order sum per row
            last = (key, (products @ self._coefficients)[:, :, 0])
            self._last = last
        return last[1]
