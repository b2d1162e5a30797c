"""The ablation's bar chart (``experiments.ablation``): ``ablation.png``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trifinger_hrl.plots.figure import pyplot, save


def plot_ablation(rows, dynamics_names: tuple[str, ...], path: Path) -> Path:
    """The paper's bar chart: paper reward and official score per variant, mean ± std;
    ``rows``: the ablation's ``AblationRow``s, one per variant and name of
    ``dynamics_names``."""
    plt = pyplot()
    variants = list(dict.fromkeys(r.variant for r in rows))
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    width = 0.38
    x = np.arange(len(variants))
    for ax, metric, title in (
        (axes[0], "paper_reward", "paper reward per episode (max 120)"),
        (axes[1], "score", "official score (higher is better)"),
    ):
        for j, dynamics in enumerate(dynamics_names):
            stats = [
                getattr(next(r for r in rows if r.variant == v and r.dynamics == dynamics), metric)
                for v in variants
            ]
            ax.bar(
                x + (j - 0.5) * width,
                [s.mean for s in stats],
                width,
                yerr=[s.std for s in stats],
                capsize=4,
                label=dynamics,
            )
        ax.set_xticks(x, variants)
        ax.set_title(title)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend()
    n = rows[0].score.n
    fig.suptitle(f"Ablation on {n} official trajectories (error bars: std over episodes)")
    fig.tight_layout()
    return save(fig, path, dpi=110)
