"""A lower bound on the tip–cube friction coefficient, read from tick logs: what the
grasp used without slipping.

While the cube is held still in the air (the windows of ``identify_cube``), each tip
presses on it with ``F_i = J_i⁻ᵀ (τ_i − g_i(q))`` (world frame). The contact's inward
normal ``n_i`` is that of the cube face the tip is on: the tip's position in the cube's
frame (the camera pose) has its largest coordinate along that face's axis. Split into
``f_n = F_i · n_i`` and ``F_t = F_i − f_n n_i``, Coulomb's law says a contact that held
has ``‖F_t‖ ≤ μ f_n``, so every held contact bounds the friction from below:

    μ ≥ ‖F̄_t‖ / f̄_n   for every held contact (window and finger),

with ``F̄`` the force averaged over the window (torque noise averages out; a bias of
the finger model does not). The bound given is the ``BOUND_QUANTILE`` quantile of those
ratios, not their largest: with exact forces the largest would hold too, but one
window's model error (a tip pressing near an edge, an arm not quite still) should not
set it. Contacts pressing less than ``MIN_NORMAL_N`` are left out:
their ratio says nothing. A slip gives the other side (the ratio at which the contact
gave way, an upper bound); the logs do not show slips reliably enough at 10 Hz camera
frames, so no upper bound is given.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from trifinger_hrl import robot
from trifinger_hrl.control.finger_chain import ClosedFormKinematics
from trifinger_hrl.control.load_estimate import tip_forces_world_N
from trifinger_hrl.diagnostics.identify_cube import (
    MIN_WINDOWS,
    WINDOW_TICKS,
    still_carried_windows,
)

#: a contact pressing less than this along its normal is left out [N]
MIN_NORMAL_N = 0.2
#: the bound is this quantile of the held contacts' ‖F_t‖ / f_n
BOUND_QUANTILE = 0.9


@dataclass(frozen=True)
class FrictionBound:
    """``μ ≥ lower`` from ``contacts`` held contacts in ``windows`` still windows; or the
    reason there is none (``lower`` None)."""

    lower: float | None
    windows: int
    contacts: int
    largest: float | None = None  # the largest ratio of any held contact
    not_identifiable: str = ""

    def text(self) -> str:
        if self.lower is None:
            return f"not identifiable ({self.not_identifiable})"
        return (
            f"at least {self.lower:.2f} (the {BOUND_QUANTILE:.0%} quantile of ‖F_t‖ / f_n "
            f"over {self.contacts} held contacts in {self.windows} still windows; the "
            f"largest {self.largest:.2f})"
        )


def friction_lower_bound(logs: Sequence[dict[str, np.ndarray]]) -> FrictionBound:
    """The tip–cube friction bound from ``logs`` (``runtime.tick_log.load_tick_log``'s
    arrays), or "not identifiable" with the reason."""
    ratios, windows = [], 0
    for log in logs:
        log_windows = still_carried_windows(log)
        windows += len(log_windows)
        ratios += _held_ratios(log, log_windows)
    if windows < MIN_WINDOWS:
        reason = f"{windows} windows of still ticks while carried, fewer than {MIN_WINDOWS}"
        return FrictionBound(None, windows, len(ratios), not_identifiable=reason)
    if not ratios:
        return FrictionBound(None, windows, 0, not_identifiable="no tip pressed on the cube")
    lower = float(np.quantile(ratios, BOUND_QUANTILE))
    return FrictionBound(lower, windows, len(ratios), largest=float(max(ratios)))


def _held_ratios(log: dict[str, np.ndarray], windows: list[np.ndarray]) -> list[float]:
    """``‖F̄_t‖ / f̄_n`` of each pressing contact of each of one log's still ``windows``
    (``still_carried_windows``: ``WINDOW_TICKS`` rows each)."""
    if not windows:
        return []
    chosen = np.concatenate(windows)
    q = np.asarray(log["robot_position"], dtype=float)[chosen]
    kinematics = ClosedFormKinematics()
    tips_m, jacobians = kinematics.tips_and_jacobians(q)  # one pass: tips, J and then g
    torque_Nm = np.asarray(log["robot_torque"], dtype=float)[chosen]
    forces_N = tip_forces_world_N(jacobians, torque_Nm, kinematics.gravity(q))
    per_window = (len(windows), WINDOW_TICKS)
    force_N = forces_N.reshape(*per_window, 3, 3).mean(axis=1)  # (window, finger, xyz)
    tip_m = tips_m.reshape(*per_window, 3, 3).mean(axis=1)
    cube_m = np.asarray(log["object_position"], dtype=float)[chosen].reshape(*per_window, 3)
    cube_m = cube_m.mean(axis=1)
    ratios = []
    for w, rows in enumerate(windows):
        quat = np.asarray(log["object_orientation"], dtype=float)[rows[len(rows) // 2]]
        if not np.isfinite(quat).all() or np.linalg.norm(quat) == 0.0:
            continue
        cube_to_world = Rotation.from_quat(quat).as_matrix()
        for finger in range(robot.N_FINGERS):
            normal = _inward_normal(cube_to_world, tip_m[w, finger] - cube_m[w])
            pressing_N = float(force_N[w, finger] @ normal)
            if pressing_N < MIN_NORMAL_N:
                continue
            tangential_N = force_N[w, finger] - pressing_N * normal
            ratios.append(float(np.linalg.norm(tangential_N)) / pressing_N)
    return ratios


def _inward_normal(cube_to_world: np.ndarray, tip_from_cube_world_m: np.ndarray) -> np.ndarray:
    """The inward normal (world frame) of the cube face nearest the tip's direction."""
    tip_cube_m = cube_to_world.T @ tip_from_cube_world_m
    axis = int(np.argmax(np.abs(tip_cube_m)))
    return -np.sign(tip_cube_m[axis]) * cube_to_world[:, axis]
