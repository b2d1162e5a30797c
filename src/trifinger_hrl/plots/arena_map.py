"""The arena map's figure (``diagnostics.arena_map``): the segment cost against the goal's
xy radius and its height, coloured by the previous goal's height, beside a top view of the
goals coloured by cost. ``points``: a ``diagnostics.arena_map.SegmentPoints``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.plots.figure import pyplot, save


def _later_cost_limit(points) -> float | None:
    """Top of the cost axis: 10 % above the costliest later segment (None: only first goals).

    First goals last longer (30 s in the official trajectories) and include the grasp,
    so their costs would squash the others; those above the limit sit on the top edge.
    """
    later = points.cost[~points.first]
    return float(later.max()) * 1.1 if len(later) else None


def _cost_scatter(ax, x: np.ndarray, points, norm, cmap: str):
    """Segment cost against ``x``: later goals coloured by the previous goal's height, first
    goals hollow (▲ on the top edge when off the scale), a red ring where a drop happened."""
    later, first = ~points.first, points.first
    top = _later_cost_limit(points)
    cost = points.cost if top is None else np.minimum(points.cost, top)
    image = ax.scatter(
        x[later], cost[later], c=points.previous_height_mm[later], cmap=cmap, norm=norm, s=28,
        edgecolors="none",
    )  # fmt: skip
    off = first & (points.cost > cost)
    ax.scatter(
        x[first & ~off], cost[first & ~off], s=28, facecolors="none", edgecolors="0.4",
        label="first goal (from the table, incl. the grasp)",
    )  # fmt: skip
    if off.any():
        ax.scatter(
            x[off], cost[off], s=40, marker="^", facecolors="none", edgecolors="0.4",
            label="first goal, cost above the axis",
        )  # fmt: skip
    if points.dropped.any():
        ax.scatter(
            x[points.dropped], cost[points.dropped], s=90, facecolors="none", edgecolors="red",
            linewidths=1.2, label="a drop in this segment",
        )  # fmt: skip
    ax.set_ylim(0, 1.05 * (points.cost.max() if top is None else top) + 1e-9)  # costs ≥ 0
    ax.set_ylabel("segment cost (Σ official cost per step)")
    ax.grid(alpha=0.3)
    return image


def _top_view(ax, points) -> None:
    """Goals seen from above, later ones coloured by segment cost, first ones hollow; the
    arena's rim and the goals' limit as circles."""
    later, first = ~points.first, points.first
    if later.any():
        image = ax.scatter(points.x_mm[later], points.y_mm[later], c=points.cost[later],
                           cmap="magma_r", s=36)  # fmt: skip
        ax.figure.colorbar(image, ax=ax, label="segment cost (later goals)", shrink=0.8)
    ax.scatter(points.x_mm[first], points.y_mm[first], s=36, facecolors="none",
               edgecolors="0.4")  # fmt: skip
    angles = np.linspace(0, 2 * np.pi, 200)
    for radius_m, style, label in (
        (robot.ARENA_RADIUS_M, "k-", "arena rim"),
        (robot.GOAL_MAX_XY_RADIUS_M, "k:", "goal limit"),
    ):
        r_mm = radius_m * 1000
        ax.plot(r_mm * np.cos(angles), r_mm * np.sin(angles), style, lw=1, label=label)
    if points.dropped.any():
        ax.scatter(
            points.x_mm[points.dropped], points.y_mm[points.dropped], s=110, facecolors="none",
            edgecolors="red", linewidths=1.2,
        )  # fmt: skip
    ax.set_aspect("equal")
    ax.set_xlabel("goal x [mm]")
    ax.set_ylabel("goal y [mm]")
    ax.set_title("goals from above, colour: segment cost")
    ax.legend(loc="lower left", fontsize=7)


def plot_arena_map(points, path: str | Path, title: str = "") -> Path:
    """Three panels: cost vs goal radius, cost vs goal height, and the top view."""
    plt = pyplot()
    from matplotlib.colors import Normalize

    fig, axes = plt.subplots(1, 3, figsize=(18, 5.4), layout="constrained")
    norm = Normalize(robot.GOAL_MIN_HEIGHT_M * 1000, robot.GOAL_MAX_HEIGHT_M * 1000)
    image = _cost_scatter(axes[0], points.radius_mm, points, norm, "viridis")
    axes[0].set_xlabel("goal xy radius from the arena centre [mm]")
    axes[0].set_title("segment cost vs goal radius")
    _cost_scatter(axes[1], points.height_mm, points, norm, "viridis")
    axes[1].set_xlabel("goal height [mm]")
    axes[1].set_title("segment cost vs goal height")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=8)
    fig.colorbar(image, ax=axes[1], label="previous goal height [mm]", shrink=0.8)
    _top_view(axes[2], points)
    n = len(points.cost)
    fig.suptitle(f"{title}  ({n} goal segments from {points.episodes} episodes)".strip())
    return save(fig, path, dpi=100, make_folder=True)
