"""The figure of a tick log written by ``trifinger-hrl run`` (``runtime.tick_log``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.plots.figure import pyplot, save


def plot_tick_log(log: dict[str, np.ndarray], path: str | Path) -> Path:
    """Joint positions with limits, torques with limits, cube position, status timeline."""
    plt = pyplot()  # the [viz] extra; the robot only writes logs
    time_s = log["t"] * robot.CONTROL_DT_S
    every = max(1, len(time_s) // 6000)
    sl = slice(None, None, every)
    fig, axes = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    axes[0].plot(time_s[sl], log["robot_position"][sl], lw=0.8)
    for bound in (robot.JOINT_POS_LOW_RAD, robot.JOINT_POS_HIGH_RAD):
        for value in np.unique(bound):
            axes[0].axhline(value, color="k", ls=":", lw=0.6)
    axes[0].set_ylabel("joint position [rad]")
    axes[1].plot(time_s[sl], log["command_torque"][sl], lw=0.6)
    for bound in (-robot.TORQUE_LIMIT_NM, robot.TORQUE_LIMIT_NM):
        axes[1].axhline(bound, color="r", ls="--", lw=0.8)
    axes[1].set_ylabel("commanded torque [N·m]")
    for axis, name in enumerate("xyz"):
        axes[2].plot(time_s[sl], log["object_position"][sl, axis], label=name)
    axes[2].set_ylabel("cube position [m]")
    axes[2].legend(fontsize=8, loc="upper right")
    names = [str(n) for n in log["status_names"]]
    axes[3].plot(time_s[sl], log["status"][sl], drawstyle="steps-post", color="C4")
    axes[3].set_yticks(range(len(names)), names)
    axes[3].set_ylabel("policy status")
    interventions = log["interventions"]
    if len(interventions) and interventions[-1] > 0:
        first = time_s[np.argmax(interventions > 0)]
        for ax in axes:
            ax.axvline(first, color="r", lw=0.8, alpha=0.5)
    axes[3].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    total = int(interventions[-1]) if len(interventions) else 0
    fig.suptitle(f"tick log: {len(time_s)} ticks, {total} safety interventions")
    fig.tight_layout()
    return save(fig, path, dpi=90)
