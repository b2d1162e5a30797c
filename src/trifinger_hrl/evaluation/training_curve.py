"""``OUT/training_curve.png`` of a ``train`` run: score and drops against training episodes.

Left: the official score of every training episode (dots), its moving mean, and the
periodic evaluations (the deterministic planner on the evaluation seeds). Right: drops
per training episode, moving mean (runs whose ``episodes.csv`` has a ``drops`` column).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def read_training_log(path: Path) -> dict[str, np.ndarray]:
    """A training log (``episodes.csv``, ``evaluations.csv``): one array per column."""
    with path.open() as handle:
        rows = list(csv.DictReader(handle))
    return {key: np.array([float(row[key]) for row in rows]) for key in rows[0]}


def moving_mean(values: np.ndarray, window: int) -> np.ndarray:
    """Mean of each run of ``window`` consecutive values (len(values) − window + 1 of them)."""
    return np.convolve(values, np.ones(window) / window, mode="valid")


def plot_training_run(run_dir: Path, path: Path | None = None, window: int = 50) -> Path:
    """Plot the run in ``run_dir`` (its ``episodes.csv`` and ``evaluations.csv``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    path = path or run_dir / "training_curve.png"
    episodes = read_training_log(run_dir / "episodes.csv")
    evaluations_csv = run_dir / "evaluations.csv"
    evaluations = read_training_log(evaluations_csv) if evaluations_csv.is_file() else {}
    window = max(1, min(window, len(episodes["episode"])))
    has_drops = "drops" in episodes
    fig, axes = plt.subplots(1, 2 if has_drops else 1, figsize=(11 if has_drops else 6, 4))
    axes = np.atleast_1d(axes)
    x = episodes["episode"]
    score = axes[0]
    score.plot(x, episodes["official_score"], ".", alpha=0.25, color="tab:blue")
    score.plot(
        x[window - 1 :],
        moving_mean(episodes["official_score"], window),
        color="tab:blue",
        label=f"training episodes, mean of {window}",
    )
    if evaluations:
        # x of each evaluation: its own episode count, else the episodes done at its step
        at = evaluations.get("episodes")
        if at is None:
            at = x[np.searchsorted(episodes["step"], evaluations["step"], side="right") - 1]
        label = "deterministic planner on the evaluation seeds"
        score.plot(at, evaluations["official_score"], "o-", color="tab:red", label=label)
    score.set_xlabel("training episode")
    score.set_ylabel("official score (higher is better)")
    score.grid(alpha=0.3)
    score.legend()
    if has_drops:
        drops = axes[1]
        drops.plot(x[window - 1 :], moving_mean(episodes["drops"], window), color="tab:orange")
        drops.set_xlabel("training episode")
        drops.set_ylabel(f"drops per episode (mean of {window})")
        drops.set_xlim(score.get_xlim())
        drops.set_ylim(bottom=0)
        drops.grid(alpha=0.3)
    fig.suptitle(f"training run {run_dir.name}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
