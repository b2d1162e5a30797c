"""The carried cube's mass, felt online from the joint torques while the grasp carries it.

Finger ``i``'s motors apply, quasi-statically, ``τ_i = g_i(q) + J_iᵀ F_i``: ``g`` the
fingers' own gravity torque, ``J_i`` the 3×3 translational tip Jacobian block, ``F_i``
the force tip ``i`` presses on the cube with (world frame). The squeeze cancels
between the fingers; what is left carries the cube's weight and its acceleration:

    Σ_i F_i = m (a + g₀ ẑ)  ⇒  m ≈ Σ_i F_i,z / (g₀ + a_z),   F_i = J_i⁻ᵀ (τ_i − g_i(q)),

with ``a_z`` the carry plan's reference vertical acceleration (at most 0.5 m/s² with
the default ``CarryTiming``, 5 % of ``g₀``). One sample per carrying episode comes on
each of the skills' QP ticks (50 Hz), where ``J`` and ``g`` are at hand. A sample
counts when the cube is lifted (the estimate ``table_margin_m`` above its resting
height: the table carries none of it), while the arm is about still (every joint
slower than ``max_joint_speed_radps``: the fingers' own inertia is not modelled, nor
a cube that slips in the grasp) and where ``q`` and ``τ`` are finite and ``J``
invertible; any other sample is skipped.

The filter, per episode from its grasp on: ``m̂_k = m̂_{k−1} + w_k (m_k − m̂_{k−1})``
with ``w_k = max(1 / k, Δt / T)``: the running mean of the first ``T / Δt`` samples,
then a first-order low-pass of time constant ``T = time_constant_s`` (0.5 s: a
bandwidth of ``1 / (2π T)`` ≈ 0.3 Hz) over the samples' period ``Δt`` (20 ms).
The estimate counts after ``min_samples`` samples (0.4 s of lifted, still carry).
What the fingers do not carry is not felt: a cube that also rests on the wall or
slides down in the grasp reads light, even below zero. The contacts lie about 11 mm
from the tip frames whose Jacobians ``J_i`` are, which reads about 4 % heavy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.flags import any_true

GRAVITY_MPS2 = 9.81


@dataclass(frozen=True)
class LoadEstimateConfig:
    time_constant_s: float = 0.5  # the low-pass after the first samples' running mean
    min_samples: int = 20  # the estimate counts after this many samples
    table_margin_m: float = 0.005  # samples while the cube is this far above resting height
    max_joint_speed_radps: float = 0.5  # … and every joint slower than this

    def __post_init__(self) -> None:
        if not self.time_constant_s > 0.0:
            raise ValueError(f"load.time_constant_s must be > 0, got {self.time_constant_s}")
        if self.min_samples < 1:
            raise ValueError(f"load.min_samples must be ≥ 1, got {self.min_samples}")


def tip_forces_world_N(
    jacobians: np.ndarray, torque_Nm: np.ndarray, gravity_Nm: np.ndarray
) -> np.ndarray:
    """(B, 3, 3) ``F_i = J_i⁻ᵀ (τ_i − g_i(q))``: the force each tip presses on the cube
    with, world frame [N], from the tip Jacobian blocks (B, 3, 3, 3), the joint torques
    and the gravity torques (B, 9) [N·m] (quasi-static: the arm still).

    Raises:
        numpy.linalg.LinAlgError: where a Jacobian block is singular.
    """
    load = (np.asarray(torque_Nm, dtype=float) - gravity_Nm).reshape(-1, 3, 3, 1)
    return np.linalg.solve(jacobians.swapaxes(-1, -2), load)[..., 0]  # J_iᵀ F_i = τ_i − g_i


class CarriedMassEstimator:
    """The carried mass of ``n`` episodes (row per episode), fed on the QP ticks."""

    def __init__(
        self, n: int, sample_period_s: float, config: LoadEstimateConfig = LoadEstimateConfig()
    ) -> None:
        self.config = config
        self._low_pass_weight = min(1.0, sample_period_s / config.time_constant_s)
        self._lifted_z_m = 0.5 * robot.CUBE_WIDTH_M + config.table_margin_m
        #: (N,) samples taken since the episode's grasp began
        self.samples = np.zeros(n, dtype=np.int64)
        self._mass_kg = np.zeros(n)

    def reset(self, episodes: np.ndarray | slice = slice(None)) -> None:
        """Forget the load of ``episodes`` (all by default): a new grasp."""
        self.samples[episodes] = 0
        self._mass_kg[episodes] = 0.0

    @property
    def mass_kg(self) -> np.ndarray:
        """(N,) the carried mass [kg]; NaN before ``min_samples`` samples."""
        return np.where(self.samples >= self.config.min_samples, self._mass_kg, np.nan)

    def update(
        self,
        episodes: np.ndarray,
        jacobians: np.ndarray,
        velocity_radps: np.ndarray,
        torque_Nm: np.ndarray,
        gravity_Nm: np.ndarray,
        cube_z_world_m: np.ndarray,
        accel_z_world_mps2: np.ndarray,
    ) -> None:
        """One sample of each of ``episodes`` (B,): tip Jacobians (B, 3, 3, 3), joint
        velocities (B, 9) [rad/s], measured and gravity torques (B, 9) [N·m], the
        estimated cube height (B,) [m] and the plan's vertical acceleration (B,)
        [m/s²]. Skips the samples that do not count."""
        cfg = self.config
        counted = np.abs(velocity_radps).max(axis=1) <= cfg.max_joint_speed_radps
        counted &= cube_z_world_m >= self._lifted_z_m  # False where NaN
        if not any_true(counted):
            return
        try:  # every row: gathering the counted ones costs more than their solves
            forces = tip_forces_world_N(jacobians, torque_Nm, gravity_Nm)
        except np.linalg.LinAlgError:  # a finger at a singular pose: no sample this tick
            return
        sample_kg = forces[:, :, 2].sum(axis=1) / (GRAVITY_MPS2 + accel_z_world_mps2)
        counted &= np.isfinite(sample_kg)  # a NaN in q or τ makes its sample NaN
        rows = episodes[counted]
        samples = self.samples[rows] + 1
        weight = np.maximum(1.0 / samples, self._low_pass_weight)
        self._mass_kg[rows] += weight * (sample_kg[counted] - self._mass_kg[rows])
        self.samples[rows] = samples
