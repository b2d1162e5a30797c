"""Top views of the re-grasp table (``trifinger-hrl regrasp-table plot``).

For each table position, the heaviest cube [g] its strongest candidate holds
statically, ``max_c capacity_kg[i, j, k, c]``, at the weakest and at the strongest of
the 13 reduced yaws; coloured by which of the robustness map's cubes it can hold, as
in ``capacity_map``'s views (``plots.capacity``). × marks positions where no candidate
reaches at any yaw.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.planner.regrasp_table import RegraspTable
from trifinger_hrl.plots.capacity import colour_bar_of_bands, mass_bands
from trifinger_hrl.plots.figure import pyplot, save
from trifinger_hrl.training.regrasp_table import RegraspGrid


def plot_regrasp_table(
    table: RegraspTable,
    path: Path,
    mass_scales: tuple[float, ...],
    grid: RegraspGrid | None = None,
) -> Path:
    """Write the two top views (module docstring) to ``path``; ``mass_scales``: the
    colour bands' cubes (``diagnostics.capacity_map.MASS_SCALES``)."""
    plt = pyplot()
    columns = (grid or RegraspGrid()).columns()
    xy = np.array([(table.x_m[i], table.y_m[j]) for i, j in columns])
    strongest = table.strongest_kg()
    strongest_g = 1000 * np.array([strongest[i, j] for i, j in columns])
    needed_g, colours, norm = mass_bands(mass_scales)
    fig, axes = plt.subplots(1, 2, figsize=(8.4, 3.8), squeeze=False)
    image = None
    for ax, (title, per_yaw) in zip(
        axes[0],
        (("weakest yaw", strongest_g.min(axis=1)), ("strongest yaw", strongest_g.max(axis=1))),
        strict=True,
    ):
        none = strongest_g.max(axis=1) <= 0
        image = ax.scatter(
            xy[~none, 0], xy[~none, 1], c=per_yaw[~none], cmap=colours, norm=norm,
            s=55, marker="s", edgecolors="none",
        )  # fmt: skip
        ax.scatter(xy[none, 0], xy[none, 1], marker="x", c="0.5", s=15)
        ax.add_patch(plt.Circle((0, 0), robot.ARENA_RADIUS_M, fill=False, color="0.6"))
        ax.set_xlim(-0.2, 0.2)
        ax.set_ylim(-0.2, 0.2)
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=9)
        ax.tick_params(labelsize=7)
    colour_bar_of_bands(fig, image, axes, needed_g, mass_scales)
    fig.suptitle(
        f"Re-grasp table: strongest of {len(table.candidate_actions)} candidates, "
        f"μ {table.friction_coefficient:g}, cube on the table (x, y [m])",
        fontsize=10,
    )
    return save(fig, path, dpi=90, make_folder=True)
