"""Figures of an episode: goal against cube position, and the cost over time."""

from __future__ import annotations

from pathlib import Path

from trifinger_hrl.plots.figure import pyplot, save
from trifinger_hrl.runtime.results import EpisodeTrace

_EVERY = 10  # plot every 10th step: 12 000 points per curve is plenty


def plot_tracking(trace: EpisodeTrace, path: str | Path, title: str = "") -> Path:
    """Write a 4-row PNG: x, y, z of goal and cube [m] over time [s], then the cost."""
    plt = pyplot()
    time_s = trace.time_s[::_EVERY]
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for axis, (ax, name) in enumerate(zip(axes[:3], "xyz", strict=True)):
        ax.plot(time_s, trace.goal_world_m[::_EVERY, axis], "k--", lw=1.2, label="goal")
        ax.plot(time_s, trace.cube_pos_world_m[::_EVERY, axis], "C0", lw=1.2, label="cube (camera)")
        ax.set_ylabel(f"{name} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[3].plot(time_s, trace.cost[::_EVERY], "C3", lw=1.0)
    axes[3].set_ylabel("cost per step")
    axes[3].set_xlabel("time [s]")
    axes[3].grid(alpha=0.3)
    score = -trace.cost.sum()
    fig.suptitle(f"{title}  score {score:.0f}".strip())
    fig.tight_layout()
    return save(fig, path, dpi=90, make_folder=True)
