"""Where in the arena, and for which cube, a still grasp is possible at all.

For goal-like cube positions (radius × heading × height, yaw 0) and a few tip–cube
friction coefficients, ``control.grasp_capacity.holdable_mass`` gives the heaviest
cube the torque limits allow at the planner's contacts: the heuristic's face centres
(action 0) and, with ``search > 0``, the best of those and ``search`` random planner
actions (a sampled upper bound over the contact space). ``trifinger-hrl capacity``
writes the table and the top views (``plots.capacity``).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.atomic import write_text_atomic
from trifinger_hrl.control.grasp_capacity import contacts_capacity
from trifinger_hrl.control.kinematics import TriFingerKinematics
from trifinger_hrl.planner.contact_space import ACTION_DIM, contacts_from_action
from trifinger_hrl.plots.capacity import plot_capacity

#: tip–cube μ: nominal (cube 1.0 × tip 0.5 in both simulators), cube friction ×0.75, ×0.5
FRICTION_COEFFICIENTS = (0.5, 0.375, 0.25)
HEIGHTS_M = (robot.CUBE_WIDTH_M / 2 + 0.001, 0.065, robot.GOAL_MAX_HEIGHT_M)
RADII_M = (0.0, 0.05, 0.10, robot.GOAL_MAX_XY_RADIUS_M)
HEADINGS_RAD = tuple(np.deg2rad(np.arange(0, 360, 45)))
MASS_SCALES = (1.0, 1.4, 1.8)


@dataclass(frozen=True)
class CapacityRow:
    """One friction coefficient × height × contact choice; the statistics are over the
    positions the tips reach."""

    friction_coefficient: float
    height_m: float
    contacts: str  # "face centres" or "best of N + centres"
    #: holdable mass [g] at each of ``cube_positions(height_m)``, NaN where out of reach
    masses_g: tuple[float, ...]

    @property
    def reached_g(self) -> np.ndarray:
        """Holdable masses [g] of the positions the tips reach."""
        masses = np.array(self.masses_g)
        return masses[np.isfinite(masses)]

    @property
    def reachable(self) -> int:
        return len(self.reached_g)

    @property
    def positions(self) -> int:
        return len(self.masses_g)

    @property
    def min_g(self) -> float:
        return float(self.reached_g.min())

    @property
    def median_g(self) -> float:
        return float(np.median(self.reached_g))

    @property
    def max_g(self) -> float:
        return float(self.reached_g.max())

    @property
    def holdable_fraction(self) -> tuple[float, ...]:
        """Fraction of reached positions at which a cube of ``MASS_SCALES[k]`` × 94 g holds."""
        reached = self.reached_g
        return tuple(float(np.mean(reached >= 1000 * s * robot.CUBE_MASS_KG)) for s in MASS_SCALES)


def cube_positions(height_m: float) -> list[np.ndarray]:
    """The map's cube centres [m] at one height: the centre, then radius × heading."""
    points = []
    for radius in RADII_M:
        for heading in HEADINGS_RAD if radius > 0 else (0.0,):
            points.append(
                np.array([radius * math.cos(heading), radius * math.sin(heading), height_m])
            )
    return points


def _mass_kg(kinematics, center, action, mu) -> float:
    """Holdable mass, or NaN where inverse kinematics leaves a tip over 1 mm off."""
    capacity = contacts_capacity(kinematics, contacts_from_action(action, 0.0), center, 0.0, mu)
    return capacity.holdable_mass_kg if capacity.reached else math.nan


def _best_mass_kg(kinematics, center, actions, mu) -> float:
    """The largest holdable mass over ``actions`` (NaN where none reaches)."""
    masses = [_mass_kg(kinematics, center, a, mu) for a in actions]
    reached = [m for m in masses if math.isfinite(m)]
    return max(reached) if reached else math.nan


def capacity_table(search: int = 0, seed: int = 0) -> list[CapacityRow]:
    """One row per friction coefficient × height × contact choice."""
    kinematics = TriFingerKinematics()
    rng = np.random.default_rng(seed)
    rows = []
    for mu in FRICTION_COEFFICIENTS:
        for height in HEIGHTS_M:
            centres = cube_positions(height)
            choices = [("face centres", [np.zeros(ACTION_DIM)])]
            if search > 0:
                searched = [np.zeros(ACTION_DIM), *rng.uniform(-1, 1, (search, ACTION_DIM))]
                choices.append((f"best of {search} + centres", searched))
            for label, actions in choices:
                masses_g = tuple(1000 * _best_mass_kg(kinematics, c, actions, mu) for c in centres)
                rows.append(CapacityRow(mu, height, label, masses_g))
    return rows


def capacity_markdown(rows: list[CapacityRow]) -> str:
    scales = " | ".join(f"holds ×{s:g}" for s in MASS_SCALES)
    lines = [
        f"Holdable cube mass [g] over {len(cube_positions(0.0))} cube positions per height "
        f"(radius {', '.join(f'{r:.3f}' for r in RADII_M)} m × 8 headings, yaw 0), "
        f"torque limit {robot.TORQUE_LIMIT_NM} N·m; "
        f"nominal cube {1000 * robot.CUBE_MASS_KG:.0f} g.",
        "",
        "Statistics are over the positions the tips reach (within 1 mm); the rest are",
        "out of reach of those contacts at yaw 0.",
        "",
        f"| tip–cube μ | height [m] | contacts | reached | min | median | max | {scales} |",
        "|---:|---:|---|---:|---:|---:|---:|" + "---:|" * len(MASS_SCALES),
    ]
    for r in rows:
        held = " | ".join(f"{100 * f:.0f} %" for f in r.holdable_fraction)
        lines.append(
            f"| {r.friction_coefficient:g} | {r.height_m:.4f} | {r.contacts} "
            f"| {r.reachable}/{r.positions} | {r.min_g:.0f} "
            f"| {r.median_g:.0f} | {r.max_g:.0f} | {held} |"
        )
    return "\n".join(lines) + "\n"


def _json_row(row: CapacityRow) -> dict:
    derived = ("reachable", "positions", "min_g", "median_g", "max_g", "holdable_fraction")
    data = asdict(row)
    masses = [m if math.isfinite(m) else None for m in data.pop("masses_g")]  # null: no reach
    return {**data, **{name: getattr(row, name) for name in derived}, "masses_g": masses}


def write_capacity(rows: list[CapacityRow], out_dir: Path) -> list[Path]:
    """``capacity.md``, ``capacity.json`` and one top-view PNG per contact choice."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out_dir / "capacity.md", capacity_markdown(rows))
    write_text_atomic(out_dir / "capacity.json", json.dumps([_json_row(r) for r in rows], indent=1))
    written = [out_dir / "capacity.md", out_dir / "capacity.json"]
    for index, label in enumerate(dict.fromkeys(r.contacts for r in rows)):
        path = out_dir / ("capacity.png" if index == 0 else "capacity_best.png")
        chosen = [r for r in rows if r.contacts == label]
        written.append(plot_capacity(chosen, path, label, cube_positions, MASS_SCALES))
    return written
