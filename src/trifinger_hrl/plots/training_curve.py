"""Training curves: ``OUT/training_curve.png`` of a ``train`` run, and the ablation's
``training_curves.png`` of the shipped models.

``plot_training_run``: left, the official score of every training episode (dots), its
moving mean, and the periodic evaluations (the deterministic planner on the evaluation
seeds); right, drops per training episode, moving mean (runs whose ``episodes.csv`` has a
``drops`` column).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trifinger_hrl.plots.figure import pyplot, save
from trifinger_hrl.training.training_log import moving_mean, read_training_log


def plot_training_run(run_dir: Path, path: Path | None = None, window: int = 50) -> Path:
    """Plot the run in ``run_dir`` (its ``episodes.csv`` and ``evaluations.csv``)."""
    plt = pyplot()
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
    return save(fig, path, dpi=110)


def plot_training_curves(logs: dict[str, Path], path: Path) -> Path:
    """Paper reward and official score of each training episode, with a moving mean
    over a twentieth of the run (at least 5 episodes). The x axis counts episodes:
    a batched run's episodes share their round's step count."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for label, log_path in logs.items():
        log = read_training_log(log_path)
        episode = log["episode"]
        window = max(5, len(episode) // 20)
        for ax, key in zip(axes, ("paper_reward", "official_score"), strict=True):
            values = log[key]
            dots = ax.plot(episode, values, ".", alpha=0.25)[0]
            if len(values) >= window:
                ax.plot(
                    episode[window - 1 :],
                    moving_mean(values, window),
                    color=dots.get_color(),
                    label=f"{label} (mean of {window})",
                )
    axes[0].set_title("paper reward per training episode")
    axes[1].set_title("official score per training episode")
    for ax in axes:
        ax.set_xlabel("training episode")
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.tight_layout()
    return save(fig, path, dpi=110)
