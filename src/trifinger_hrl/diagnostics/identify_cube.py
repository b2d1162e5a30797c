"""The cube's mass, read from tick logs: the force balance while the grasp holds it still.

Held still in the air, the cube's weight is carried by the fingertips alone. Finger
``i``'s motors then apply, quasi-statically, ``τ_i = g_i(q) + J_iᵀ F_i``, where ``g`` is
the fingers' own gravity torque (pinocchio's model, ``ClosedFormKinematics``), ``J_i``
the 3×3 tip Jacobian block and ``F_i`` the force the tip presses on the cube with. The
squeeze cancels between the fingers, so what is left is the weight:

    m = Σ_i F_i,z / g₀,    F_i = J_i⁻ᵀ (τ_i − g_i(q)),    g₀ = 9.81 m/s².

``τ`` is the log's measured joint torque (``robot_torque``). Ticks count where the
skills say the cube is carried, every joint is slower than ``STILL_SPEED_RADPS``, and
the camera puts the cube at least ``TABLE_MARGIN_M`` above its resting height, so the
table carries none of it. Such ticks come in runs between goal switches. Each run is cut
into windows of ``WINDOW_TICKS``; a window's mean is one sample. The estimate is the mean
over windows with its 95 % t interval. An arm that is not still (acceleration) or a
wrong finger model biases every window alike, so the interval covers the noise between
windows, not those biases.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.control.finger_chain import ClosedFormKinematics
from trifinger_hrl.control.load_estimate import GRAVITY_MPS2, tip_forces_world_N
from trifinger_hrl.diagnostics.identify import Estimate, mean_estimate
from trifinger_hrl.skills.grasp_and_carry import Phase

#: every joint slower than this counts as still [rad/s]
STILL_SPEED_RADPS = 0.05
#: the cube's centre at least this far above its resting height: off the table [m]
TABLE_MARGIN_M = 0.005
#: ticks per window (one sample of the mass)
WINDOW_TICKS = 500
#: windows needed for a mass figure
MIN_WINDOWS = 3


def cube_mass(logs: Sequence[dict[str, np.ndarray]]) -> Estimate:
    """The cube's mass [kg] from ``logs`` (``runtime.tick_log.load_tick_log``'s arrays),
    or "not identifiable" with the reason (too few still windows, no carry)."""
    samples = np.concatenate([_window_masses(log) for log in logs]) if logs else np.zeros(0)
    if len(samples) < MIN_WINDOWS:
        return Estimate.missing(
            "kg",
            f"{len(samples)} windows of {WINDOW_TICKS} still ticks while carried, "
            f"fewer than {MIN_WINDOWS}",
            len(samples),
        )
    found = mean_estimate(samples, "kg")
    if not found.low > 0.0:
        return Estimate.missing(
            "kg",
            f"the force balance gives {found.value * 1e3:.0f} g, not a positive mass: "
            "the measured torques do not carry the cube",
            len(samples),
        )
    return found


def _window_masses(log: dict[str, np.ndarray]) -> np.ndarray:
    """One mass [kg] per window of still, carried, lifted ticks of one log."""
    windows = still_carried_windows(log)
    if not windows:
        return np.zeros(0)
    chosen = np.concatenate(windows)
    forces = tip_forces_N(log["robot_position"][chosen], log["robot_torque"][chosen])
    lift_N = forces[:, :, 2].sum(axis=1)  # Σ_i F_i,z
    return lift_N.reshape(len(windows), WINDOW_TICKS).mean(axis=1) / GRAVITY_MPS2


def still_carried_windows(log: dict[str, np.ndarray]) -> list[np.ndarray]:
    """The tick rows of each window of ``WINDOW_TICKS`` still, carried, lifted ticks, cut
    from the runs of such ticks (``[]`` where the log has no carry)."""
    q = np.asarray(log["robot_position"], dtype=float)
    dq = np.asarray(log["robot_velocity"], dtype=float)
    torque = np.asarray(log["robot_torque"], dtype=float)
    cube_z = np.asarray(log["object_position"], dtype=float)[:, 2]
    names = [str(name) for name in log["status_names"]]
    if Phase.CARRY.value not in names:
        return []
    carried = np.asarray(log["status"]) == names.index(Phase.CARRY.value)
    finite = np.isfinite(q).all(axis=1) & np.isfinite(dq).all(axis=1)
    finite &= np.isfinite(torque).all(axis=1) & np.isfinite(cube_z)
    still = np.zeros(len(q), dtype=bool)
    still[finite] = np.abs(dq[finite]).max(axis=1) < STILL_SPEED_RADPS
    lifted = np.zeros(len(q), dtype=bool)
    lifted[finite] = cube_z[finite] >= 0.5 * robot.CUBE_WIDTH_M + TABLE_MARGIN_M
    rows = np.flatnonzero(carried & still & lifted)
    return [
        run[start : start + WINDOW_TICKS]
        for run in np.split(rows, np.flatnonzero(np.diff(rows) > 1) + 1)
        for start in range(0, len(run) - WINDOW_TICKS + 1, WINDOW_TICKS)
    ]


def tip_forces_N(q_rad: np.ndarray, torque_Nm: np.ndarray) -> np.ndarray:
    """(T, 3, 3) ``F_i = J_i⁻ᵀ (τ_i − g_i(q))``: the force each tip presses on the cube
    with, world frame [N] (quasi-static: the arm still; ``control.load_estimate``)."""
    kinematics = ClosedFormKinematics()
    _, jacobians = kinematics.tips_and_jacobians(np.asarray(q_rad, dtype=float))
    return tip_forces_world_N(jacobians, torque_Nm, kinematics.gravity(q_rad))
