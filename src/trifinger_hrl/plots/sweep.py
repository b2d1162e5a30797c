"""The sweep's figure (``experiments.sweep_report``): ``sweep.png``."""

from __future__ import annotations

from pathlib import Path

from trifinger_hrl.plots.figure import pyplot, save


def plot_sweep(report, dynamics_names: tuple[str, ...], path: Path) -> Path:
    """Per dynamics of ``dynamics_names``: each training seed's mean (dots) and the pooled
    mean with its interval (bar), per variant, and the incumbent ``default``'s mean on
    the same sets (a dashed line) where the report reads it; ``report``: an
    ``experiments.sweep_report.SweepReport``."""
    plt = pyplot()
    n = len(dynamics_names)
    fig, axes = plt.subplots(1, n, figsize=(5 * n, 4), sharey=True)
    for ax, dynamics in zip(axes, dynamics_names, strict=True):
        rows = [r for r in report.rows if r.dynamics == dynamics]
        for x, row in enumerate(rows):
            p = row.pooled
            ax.bar(x, p.mean, color="tab:blue", alpha=0.35)
            ax.errorbar(x, p.mean, yerr=[[p.mean - p.low], [p.high - p.mean]], color="k",
                        capsize=6)  # fmt: skip
            means = [m.mean for m in row.seed_means.values()]
            ax.plot([x] * len(means), means, "o", color="k")
        if report.finalist is not None:
            incumbent = next(r for r in report.finalist.rows if r.name == report.finalist.incumbent)
            mean = incumbent.nominal_mean if dynamics == "nominal" else incumbent.perturbed_mean
            ax.axhline(mean, color="tab:red", ls="--", label=f"{incumbent.name} (default)")
            ax.legend(loc="lower right")
        ax.set_xticks(range(len(rows)), [r.variant for r in rows])
        ax.set_title(f"{dynamics} dynamics")
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("official score (higher is better)")
    fig.suptitle("pooled mean with 95 % bootstrap interval; dots: one per training seed")
    fig.tight_layout()
    return save(fig, path, dpi=110)
