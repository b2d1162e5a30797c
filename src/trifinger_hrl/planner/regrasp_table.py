"""After a drop, grasp where the grip is strongest, looked up (``SkillConfig.regrasp_table``).

``strong_regrasp`` searches K candidate contacts for the strongest at the cube's pose,
0.2–0.4 s per re-grasp: too slow for the real robot's 1 kHz tick. After a drop the cube
rests on the table, so the search is done once, offline, over a grid of cube poses
on the table, and a re-grasp looks its answer up.

The table holds ``capacity_kg[i, j, k, c]``: the static capacity [kg] of candidate ``c``
(``StrongestContacts.capacity_kg``: the heaviest cube the torque limits let the
fingertips hold still, 0 where they do not reach) for a cube centred at
``(x_m[i], y_m[j])`` at table height, turned by the reduced yaw ``yaw_rad[k]``. For a
cube at ``(x, y, ψ)`` the chooser takes the 2 × 2 × 2 grid nodes around it and picks

    c* = argmax_c  min_{8 nodes} capacity_kg[·, c],

the candidate that is strongest where it is weakest around the cube (a candidate out of
reach at any of the nodes scores 0). Where no candidate scores above 0, or the cube is
outside the grid, the planner's contacts are kept. The look-up costs about 90 µs on
the project's machine (``trifinger-hrl regrasp-table check``). The cube's height is
not looked at: the table is for a cube resting on the table, where a re-grasp finds it.

Measured (docs/robustness.md): it keeps about three quarters of the search's gain on
a heavy cube, but ties with the planner's contacts on perturbed cubes, where the
search gains; so it is off by default.

The shipped table (``models/regrasp_table.npz``, built by ``trifinger-hrl
regrasp-table build``: ``training.regrasp_table``) uses the 64 candidates of
``StrongestContacts(64, 0.4)``: 19 × 19 positions 2 cm apart over ±0.18 m (nodes farther
than 0.20 m from the centre, outside the arena, are left at 0) × 13 reduced yaws 7.5° apart.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.geometry import Contacts
from trifinger_hrl.planner.contact_space import ACTION_DIM, contacts_from_action
from trifinger_hrl.skills.grasp_and_carry import CubeView

SHIPPED_TABLE = Path(__file__).resolve().parent.parent / "models" / "regrasp_table.npz"
TABLE_HEIGHT_M = robot.CUBE_WIDTH_M / 2  # a cube resting on the table


class RegraspTableError(TrifingerHrlError, ValueError):
    """A re-grasp table file that cannot be used."""


@dataclass(frozen=True)
class RegraspTable:
    """Candidate capacities over cube poses on the table, and the look-up (module doc)."""

    x_m: np.ndarray  # (nx,) grid positions [m], evenly spaced
    y_m: np.ndarray  # (ny,)
    yaw_rad: np.ndarray  # (nyaw,) reduced yaws [rad], evenly spaced
    candidate_actions: np.ndarray  # (K, 6) contact-space actions
    capacity_kg: np.ndarray  # (nx, ny, nyaw, K)
    friction_coefficient: float

    def __post_init__(self) -> None:
        shape = (len(self.x_m), len(self.y_m), len(self.yaw_rad), len(self.candidate_actions))
        if self.capacity_kg.shape != shape:
            raise RegraspTableError(f"capacity_kg has shape {self.capacity_kg.shape}, not {shape}")
        if self.candidate_actions.ndim != 2 or self.candidate_actions.shape[1] != ACTION_DIM:
            raise RegraspTableError(
                f"candidate_actions must be (K, {ACTION_DIM}), got {self.candidate_actions.shape}"
            )
        for name in ("x_m", "y_m", "yaw_rad"):
            axis = getattr(self, name)
            steps = np.diff(axis)
            if len(axis) < 2 or not (steps[0] > 0 and np.allclose(steps, steps[0])):
                raise RegraspTableError(f"{name} must be ≥ 2 evenly increasing values, got {axis}")
        arrays = (self.x_m, self.y_m, self.yaw_rad, self.candidate_actions, self.capacity_kg)
        if not all(np.all(np.isfinite(a)) for a in arrays):
            raise RegraspTableError("the table holds values that are not finite")

    def save(self, path: Path) -> None:
        """Write the table as a compressed ``.npz`` (capacities as float16)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb") as file:
            np.savez_compressed(
                file,
                x_m=self.x_m,
                y_m=self.y_m,
                yaw_rad=self.yaw_rad,
                candidate_actions=self.candidate_actions,
                capacity_kg=self.capacity_kg.astype(np.float16),
                friction_coefficient=np.float64(self.friction_coefficient),
            )

    @classmethod
    def load(cls, path: Path) -> RegraspTable:
        """Read a table written by ``save``; a clear error for anything else."""
        try:
            with np.load(path, allow_pickle=False) as data:
                fields = {name: data[name] for name in _FIELDS}
        except FileNotFoundError:
            raise RegraspTableError(f"no re-grasp table at {path}") from None
        except (KeyError, ValueError, OSError, zipfile.BadZipFile) as error:
            raise RegraspTableError(f"{path} is not a re-grasp table: {error}") from None
        return cls(
            fields["x_m"].astype(float),
            fields["y_m"].astype(float),
            fields["yaw_rad"].astype(float),
            fields["candidate_actions"].astype(float),
            fields["capacity_kg"].astype(float),
            float(fields["friction_coefficient"]),
        )

    def best_candidate(self, cube_pos_world_m: np.ndarray, yaw_rad: float) -> int | None:
        """Index of the candidate strongest at its weakest of the 8 nodes around the
        cube, or ``None`` (outside the grid, or no candidate that holds anything there)."""
        cell = (
            _cell(self.x_m, cube_pos_world_m[0]),
            _cell(self.y_m, cube_pos_world_m[1]),
            _cell(self.yaw_rad, yaw_rad),
        )
        if None in cell:
            return None
        i, j, k = cell
        weakest_kg = self.capacity_kg[i : i + 2, j : j + 2, k : k + 2].reshape(8, -1).min(axis=0)
        best = int(np.argmax(weakest_kg))
        return best if weakest_kg[best] > 0 else None

    def choose(self, planned: Contacts, view: CubeView) -> Contacts:
        """The looked-up candidate's contacts, else ``planned``."""
        best = self.best_candidate(view.position_world_m, view.yaw_rad)
        if best is None:
            return planned
        return contacts_from_action(self.candidate_actions[best], view.yaw_rad)

    def strongest_kg(self) -> np.ndarray:
        """(nx, ny, nyaw): what the strongest candidate holds at each node [kg]."""
        return self.capacity_kg.max(axis=3)


_FIELDS = ("x_m", "y_m", "yaw_rad", "candidate_actions", "capacity_kg", "friction_coefficient")


def _cell(axis: np.ndarray, value: float) -> int | None:
    """Index ``i`` of the grid cell ``[axis[i], axis[i + 1]]`` that holds ``value``."""
    if not (axis[0] <= value <= axis[-1]):
        return None
    step = (axis[-1] - axis[0]) / (len(axis) - 1)
    return min(int((value - axis[0]) // step), len(axis) - 2)


@cache
def shipped_table() -> RegraspTable:
    """The table shipped in the package, read once per process."""
    return RegraspTable.load(SHIPPED_TABLE)
