"""The re-grasp table's build and check (``trifinger-hrl regrasp-table build|check``).

The search of ``strong_regrasp`` is done once, offline, over a grid of cube poses on the
table (``RegraspGrid``): every candidate's static capacity at every node
(``build_table``), the table that ``planner.regrasp_table`` looks its answer up in. The
check compares the look-up against an exact search at random poses (``check_lookup``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np

from trifinger_hrl.planner.contact_space import ACTION_DIM, contacts_from_action
from trifinger_hrl.planner.regrasp_table import TABLE_HEIGHT_M, RegraspTable
from trifinger_hrl.planner.strong_regrasp import StrongestContacts
from trifinger_hrl.skills.grasp_and_carry import CubeView


@dataclass(frozen=True)
class RegraspGrid:
    """The cube poses on the table at which the capacities are computed."""

    half_extent_m: float = 0.18  # x and y nodes over [−half_extent_m, half_extent_m]
    step_m: float = 0.02
    yaw_nodes: int = 13  # over the reduced yaw's [−45°, 45°]
    max_radius_m: float = 0.20  # nodes farther from the arena centre are left at 0

    def __post_init__(self) -> None:
        if not (self.step_m > 0 and self.half_extent_m >= self.step_m):
            raise ValueError(f"need 0 < step_m ≤ half_extent_m, got {self}")
        if self.yaw_nodes < 2:
            raise ValueError(f"yaw_nodes must be ≥ 2, got {self.yaw_nodes}")

    def axis_m(self) -> np.ndarray:
        count = int(round(2 * self.half_extent_m / self.step_m)) + 1
        return np.linspace(-self.half_extent_m, self.half_extent_m, count)

    def yaw_rad(self) -> np.ndarray:
        return np.linspace(-math.pi / 4, math.pi / 4, self.yaw_nodes)

    def columns(self) -> list[tuple[int, int]]:
        """The (i, j) position nodes inside ``max_radius_m``, each one build task."""
        axis = self.axis_m()
        return [
            (i, j)
            for i, x in enumerate(axis)
            for j, y in enumerate(axis)
            if math.hypot(x, y) <= self.max_radius_m
        ]


def column_capacity_kg(
    x_m: float, y_m: float, yaw_rad: np.ndarray, count: int, friction_coefficient: float
) -> np.ndarray:
    """Capacities [kg] (len(yaw_rad), count) of the candidates at one table position."""
    chooser = _chooser(count, friction_coefficient)
    capacity = np.empty((len(yaw_rad), count))
    for k, yaw in enumerate(yaw_rad):
        view = CubeView(0, np.array([x_m, y_m, TABLE_HEIGHT_M]), float(yaw), np.zeros(3))
        for c, action in enumerate(chooser.candidate_actions):
            capacity[k, c] = chooser.capacity_kg(contacts_from_action(action, yaw), view)
    return capacity


@cache
def _chooser(count: int, friction_coefficient: float) -> StrongestContacts:
    return StrongestContacts(count, friction_coefficient)


def build_table(
    grid: RegraspGrid,
    count: int = 64,
    friction_coefficient: float = 0.4,
    run: Callable | None = None,
) -> RegraspTable:
    """Compute the table. ``run(function, calls)`` yields ``(index, result)``
    (``parallel.run_tasks`` with its workers bound); by default one after another."""
    axis, yaws = grid.axis_m(), grid.yaw_rad()
    columns = grid.columns()
    calls = [(axis[i], axis[j], yaws, count, friction_coefficient) for i, j in columns]
    if run is None:
        results = ((n, column_capacity_kg(*call)) for n, call in enumerate(calls))
    else:
        results = run(column_capacity_kg, calls)
    capacity = np.zeros((len(axis), len(axis), len(yaws), count))
    for n, column in results:
        capacity[columns[n]] = column
    actions = _chooser(count, friction_coefficient).candidate_actions
    return RegraspTable(axis, axis.copy(), yaws, actions.copy(), capacity, friction_coefficient)


@dataclass(frozen=True)
class LookupCheck:
    """How the looked-up candidate does at random cube poses on the table, against an
    exact search of the same candidates there (``check_lookup``)."""

    poses: int
    looked_up: int  # poses at which the table chose a candidate
    out_of_reach: int  # … of which the chosen candidate does not reach at the true pose
    median_fraction: float  # chosen capacity / best candidate's, median over ``looked_up``
    p10_fraction: float  # … its 10th percentile
    centre_median_fraction: float  # the face centres' capacity / best candidate's, median
    lookup_us: float  # mean time of one ``best_candidate`` [µs]

    def summary(self) -> str:
        return (
            f"{self.poses} random poses (radius ≤ 0.15 m): a candidate looked up at "
            f"{self.looked_up}, out of reach at {self.out_of_reach}; its capacity / the exact "
            f"best's: median {self.median_fraction:.3f}, 10th percentile "
            f"{self.p10_fraction:.3f} (face centres: median {self.centre_median_fraction:.3f}); "
            f"look-up {self.lookup_us:.1f} µs"
        )


def check_lookup(table: RegraspTable, poses: int, seed: int = 0, radius_m: float = 0.15):
    """``LookupCheck`` over ``poses`` poses drawn uniformly over the disk and the yaw."""
    rng = np.random.default_rng(seed)
    chooser = StrongestContacts(1, table.friction_coefficient)  # for its capacity_kg
    fractions, centre_fractions, out_of_reach, lookup_s = [], [], 0, 0.0
    for _ in range(poses):
        radius, heading = radius_m * math.sqrt(rng.uniform()), rng.uniform(-math.pi, math.pi)
        yaw = rng.uniform(-math.pi / 4, math.pi / 4)
        view = CubeView(
            0,
            np.array([radius * math.cos(heading), radius * math.sin(heading), TABLE_HEIGHT_M]),
            yaw,
            np.zeros(3),
        )
        start = time.perf_counter()
        chosen = table.best_candidate(view.position_world_m, yaw)
        lookup_s += time.perf_counter() - start
        capacity = [
            chooser.capacity_kg(contacts_from_action(a, yaw), view) for a in table.candidate_actions
        ]
        best_kg = max(capacity)
        if chosen is None or best_kg <= 0:
            continue
        out_of_reach += capacity[chosen] == 0
        fractions.append(capacity[chosen] / best_kg)
        centre_kg = chooser.capacity_kg(contacts_from_action(np.zeros(ACTION_DIM), yaw), view)
        centre_fractions.append(centre_kg / best_kg)
    return LookupCheck(
        poses,
        len(fractions),
        int(out_of_reach),
        float(np.median(fractions)) if fractions else float("nan"),
        float(np.percentile(fractions, 10)) if fractions else float("nan"),
        float(np.median(centre_fractions)) if centre_fractions else float("nan"),
        lookup_s / max(poses, 1) * 1e6,
    )
