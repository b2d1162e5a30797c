"""The robustness map's heat maps (``experiments.robustness``): ``robustness.png``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.plots.figure import pyplot, save


def _score_text(c) -> str:
    return f"{c.mean_score:.0f}" + ("" if c.score_sem is None else f"\n±{c.score_sem:.0f}")


def _score_limits(scores: list[np.ndarray]) -> tuple[float, float]:
    """One colour scale for all panels, at least 5 % of the best score wide, so that
    near-equal cells do not look like red against green."""
    low = min(v.min() for v in scores)
    high = max(v.max() for v in scores)
    span = max(high - low, 0.05 * abs(high), 1.0)
    middle = (low + high) / 2
    return middle - span / 2, middle + span / 2


def _heat_map(ax, grid, values: np.ndarray, texts: list[list[str]], cmap, norm):
    """``values`` as coloured cells (mass up, friction right), each labelled with its text
    in black on light colours and white on dark ones."""
    image = ax.imshow(values, cmap=cmap, norm=norm, aspect="auto", origin="lower")
    for (row, col), value in np.ndenumerate(values):
        r, g, b, _ = image.cmap(image.norm(value))
        colour = "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"
        ax.text(col, row, texts[row][col], ha="center", va="center", color=colour, fontsize=10)
    ax.set_xticks(range(len(grid.friction_scales)), [f"×{f:g}" for f in grid.friction_scales])
    ax.set_yticks(
        range(len(grid.mass_scales)),
        [f"×{m:g}\n{robot.CUBE_MASS_KG * m * 1000:.0f} g" for m in grid.mass_scales],
    )
    ax.set_xlabel("cube friction scale (× 1.0)")
    return image


def _outline_nominal(ax, grid) -> None:
    """A black frame around the nominal cell (mass ×1, friction ×1)."""
    from matplotlib.patches import Rectangle

    if 1.0 in grid.mass_scales and 1.0 in grid.friction_scales:
        col, row = grid.friction_scales.index(1.0), grid.mass_scales.index(1.0)
        ax.add_patch(
            Rectangle((col - 0.5, row - 0.5), 1, 1, fill=False, edgecolor="black", linewidth=2.5)
        )


def plot_robustness(grid, cells: list[list[list]], path: str | Path) -> Path:
    """Heat maps: mean score (top row) and drops per episode (bottom row), one column per σ.

    ``grid``: the ``RobustnessGrid``; ``cells[j][row][col]``: the ``CellResult`` at noise
    ``grid.noise_mm[j]``, mass scale ``grid.mass_scales[row]`` and friction scale
    ``grid.friction_scales[col]``.
    """
    plt = pyplot()
    from matplotlib.colors import Normalize

    columns = len(grid.noise_mm)
    fig, axes = plt.subplots(
        2,
        columns,
        figsize=(max(8.0, 2.4 + 3.6 * columns), 8.4),
        squeeze=False,
        layout="constrained",
    )
    scores = [np.array([[c.mean_score for c in row] for row in g]) for g in cells]
    drops = [np.array([[c.drops_per_episode for c in row] for row in g]) for g in cells]
    score_norm = Normalize(*_score_limits(scores))
    drop_norm = Normalize(0.0, max(1.0, max(v.max() for v in drops)))
    for j, noise in enumerate(grid.noise_mm):
        score_texts = [[_score_text(c) for c in row] for row in cells[j]]
        top = _heat_map(axes[0, j], grid, scores[j], score_texts, "RdYlGn", score_norm)
        axes[0, j].set_title(f"mean score ± s.e., σ = {noise:g} mm")
        drop_texts = [[f"{v:.2g}" for v in row] for row in drops[j]]
        bottom = _heat_map(axes[1, j], grid, drops[j], drop_texts, "Reds", drop_norm)
        axes[1, j].set_title(f"drops per episode, σ = {noise:g} mm")
        if noise == 0.0:
            _outline_nominal(axes[0, j], grid)
            _outline_nominal(axes[1, j], grid)
    for row in axes:
        row[0].set_ylabel("cube mass scale (× 94 g)")
    bar = fig.colorbar(
        top, ax=axes[0, :], label="mean official score per episode\n(higher is better)"
    )
    bar.formatter.set_useOffset(False)
    fig.colorbar(bottom, ax=axes[1, :], label="cube drops per episode")
    framed = 0.0 in grid.noise_mm and 1.0 in grid.mass_scales and 1.0 in grid.friction_scales
    settings = "".join(f"\n--set {s}" for s in grid.settings)  # one line each, under the title
    fig.suptitle(
        f"Robustness of '{grid.policy}' on {grid.backend}: N = {grid.n} trajectories per cell, "
        f"{grid.n_steps} steps each\nσ: camera tracking noise per axis, unclipped"
        + ("; framed: the nominal cube" if framed else "")
        + settings,
        fontsize=11,
    )
    return save(fig, path, dpi=100, make_folder=True)
