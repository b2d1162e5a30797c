"""The capacity map's top views (``diagnostics.capacity_map``), and its colour bands of
holdable mass, shared with the re-grasp table's views (``plots.regrasp_table``)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.plots.figure import pyplot, save


def mass_bands(mass_scales: tuple[float, ...]):
    """Colour bands of holdable mass [g]: what each cube of the robustness map needs
    (``mass_scales`` × 94 g: ``diagnostics.capacity_map.MASS_SCALES``, ×1, ×1.4, ×1.8).
    Returns (the bands' lower edges [g], colormap, norm)."""
    import matplotlib

    needed_g = [1000 * scale * robot.CUBE_MASS_KG for scale in mass_scales]
    colours = matplotlib.colors.ListedColormap(["#d7301f", "#fc8d59", "#fee08b", "#91cf60"])
    norm = matplotlib.colors.BoundaryNorm([0.0, *needed_g, 1000.0], colours.N)
    return needed_g, colours, norm


def colour_bar_of_bands(fig, image, axes, needed_g, mass_scales: tuple[float, ...]) -> None:
    """A colour bar whose ticks name the map's cubes."""
    bar = fig.colorbar(image, ax=axes, shrink=0.6, ticks=needed_g)
    labels = [f"{g:.0f} g (×{s:g})" for g, s in zip(needed_g, mass_scales, strict=True)]
    bar.ax.set_yticklabels(labels)
    bar.set_label("holdable mass; the ticks: the map's cubes")


def plot_capacity(
    rows, path: Path, label: str, cube_positions: Callable, mass_scales: tuple[float, ...]
) -> Path:
    """Top views, one per friction coefficient (columns) and height (rows), of the
    holdable mass [g] at each cube position, coloured by which of the map's cubes
    (``mass_scales``: ×1, ×1.4, ×1.8) it can hold; × marks positions out of reach.
    ``rows``: ``diagnostics.capacity_map.CapacityRow``s, their masses at the positions
    ``cube_positions(height_m)``."""
    plt = pyplot()
    mus = list(dict.fromkeys(r.friction_coefficient for r in rows))
    heights = list(dict.fromkeys(r.height_m for r in rows))
    fig, axes = plt.subplots(
        len(heights), len(mus), figsize=(3.2 * len(mus), 3.0 * len(heights)), squeeze=False
    )
    needed_g, colours, norm = mass_bands(mass_scales)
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
    colour_bar_of_bands(fig, image, axes, needed_g, mass_scales)
    fig.suptitle(f"Heaviest cube the torque limits allow, contacts: {label} (x, y [m])")
    return save(fig, path, dpi=90, make_folder=True)
