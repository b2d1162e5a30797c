"""The calibration's figure (``experiments.calibration``): ``calibration.png``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trifinger_hrl.plots.figure import pyplot, save


def plot_calibration(calibration, path: Path, hold_target_rad: np.ndarray) -> Path:
    """The PD step of finger 0 on both backends (each joint's angle from
    ``hold_target_rad``, the pose it steps from) and the cube's height under the heuristic
    policy; ``calibration``: an ``experiments.calibration.Calibration``."""
    plt = pyplot()
    fig, (ax_step, ax_carry) = plt.subplots(1, 2, figsize=(11, 4))
    styles = {"pybullet": dict(color="C0"), "mujoco": dict(color="C1", linestyle="--")}
    for name, response in calibration.step_response_rad.items():
        t_ms = np.arange(len(response))
        for joint in range(3):
            ax_step.plot(
                t_ms,
                response[:, joint] - hold_target_rad[joint],
                label=f"{name}" if joint == 0 else None,
                **styles[name],
            )
    ax_step.set(
        title="PD step of finger 0 (upper, middle, lower joint)",
        xlabel="time after the step [ms]",
        ylabel="joint angle − start [rad]",
    )
    ax_step.legend()
    for name, z_mm in calibration.carry_cube_z_mm.items():
        ax_carry.plot(np.arange(len(z_mm)) / 1000, z_mm, label=name, **styles[name])
    ax_carry.set(
        title="heuristic policy, trajectory seed 0",
        xlabel="time [s]",
        ylabel="cube height (camera) [mm]",
    )
    ax_carry.legend()
    fig.tight_layout()
    return save(fig, path, dpi=110)
