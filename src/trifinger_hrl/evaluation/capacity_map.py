"""Where in the arena, and for which cube, a still grasp is possible at all.

For goal-like cube positions (radius × heading × height, yaw 0) and a few tip–cube
friction coefficients, ``control.grasp_capacity.holdable_mass`` gives the heaviest
cube the torque limits allow at the planner's contacts: the heuristic's face centres
(action 0) and, with ``search > 0``, the best of those and ``search`` random planner
actions (a sampled upper bound over the contact space). ``trifinger-hrl capacity``
writes the table and the top views.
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
        written.append(plot_capacity([r for r in rows if r.contacts == label], path, label))
    return written


def mass_bands():
    """Colour bands of holdable mass [g]: what each cube of the robustness map needs
    (×1, ×1.4, ×1.8 of 94 g). Returns (the bands' lower edges [g], colormap, norm)."""
    import matplotlib

    needed_g = [1000 * scale * robot.CUBE_MASS_KG for scale in MASS_SCALES]
    colours = matplotlib.colors.ListedColormap(["#d7301f", "#fc8d59", "#fee08b", "#91cf60"])
    norm = matplotlib.colors.BoundaryNorm([0.0, *needed_g, 1000.0], colours.N)
    return needed_g, colours, norm


def colour_bar_of_bands(fig, image, axes, needed_g) -> None:
    """A colour bar whose ticks name the map's cubes."""
    bar = fig.colorbar(image, ax=axes, shrink=0.6, ticks=needed_g)
    labels = [f"{g:.0f} g (×{s:g})" for g, s in zip(needed_g, MASS_SCALES, strict=True)]
    bar.ax.set_yticklabels(labels)
    bar.set_label("holdable mass; the ticks: the map's cubes")


def plot_capacity(rows: list[CapacityRow], path: Path, label: str) -> Path:
    """Top views, one per friction coefficient (columns) and height (rows), of the
    holdable mass [g] at each cube position, coloured by which of the map's cubes
    (×1, ×1.4, ×1.8) it can hold; × marks positions out of reach."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mus = list(dict.fromkeys(r.friction_coefficient for r in rows))
    heights = list(dict.fromkeys(r.height_m for r in rows))
    fig, axes = plt.subplots(
        len(heights), len(mus), figsize=(3.2 * len(mus), 3.0 * len(heights)), squeeze=False
    )
    needed_g, colours, norm = mass_bands()
    image = None
    for row in rows:
        ax = axes[heights.index(row.height_m), mus.index(row.friction_coefficient)]
        xy = np.array(cube_positions(row.height_m))[:, :2]
        masses = np.array(row.masses_g)
        reached = np.isfinite(masses)
        image = ax.scatter(
            xy[reached, 0], xy[reached, 1], c=masses[reached], cmap=colours, norm=norm,
            s=170, edgecolors="k", linewidths=0.5,
        )  # fmt: skip
        for (x, y), mass in zip(xy[reached], masses[reached], strict=True):
            ax.annotate(f"{mass:.0f}", (x, y), ha="center", va="center", fontsize=6)
        ax.scatter(xy[~reached, 0], xy[~reached, 1], marker="x", c="0.5", s=40)
        ax.add_patch(plt.Circle((0, 0), robot.ARENA_RADIUS_M, fill=False, color="0.6"))
        ax.set_xlim(-0.2, 0.2)
        ax.set_ylim(-0.2, 0.2)
        ax.set_aspect("equal")
        ax.set_title(f"μ {row.friction_coefficient:g}, z {1000 * row.height_m:.1f} mm", fontsize=9)
        ax.tick_params(labelsize=7)
    colour_bar_of_bands(fig, image, axes, needed_g)
    fig.suptitle(f"Heaviest cube the torque limits allow, contacts: {label} (x, y [m])")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
