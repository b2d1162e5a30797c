"""What an episode gives back: its official score, its per-step trace and its counts."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.platform.safety import InterventionCounts


@dataclass(frozen=True)
class EpisodeTrace:
    """Per-step record of an episode (row ``t`` is step ``t``)."""

    cube_pos_world_m: np.ndarray  # camera (filtered) cube position [m], (T, 3)
    goal_world_m: np.ndarray  # active goal [m], (T, 3)
    cost: np.ndarray  # official cost per step, (T,)

    @property
    def time_s(self) -> np.ndarray:
        return np.arange(len(self.cost)) * robot.CONTROL_DT_S


@dataclass(frozen=True)
class EpisodeResult:
    score: float  # −Σ cost, the official figure
    steps: int
    wall_s: float  # wall-clock time of the loop [s]
    commands_over_limits: int  # policy commands outside trifingerpro_limits (then clipped)
    drops: int  # cube drops or lost contacts
    interventions: InterventionCounts
    trace: EpisodeTrace
    #: ``(time [s], phase)`` at each change of what the policy did (``Policy.phase_changes``)
    phase_changes: tuple[tuple[float, str], ...]
    #: fraction of ticks on which finger i's applied torque (the observation's) saturated
    saturated_fraction_per_finger: tuple[float, float, float]
    #: fraction of ticks on which the safety layer clipped finger i's commanded torque
    clipped_fraction_per_finger: tuple[float, float, float]
    late_ticks: int = 0  # ticks whose time index jumped (real time only)
    skipped_steps: int = 0  # time steps the robot ran on a repeated command


def fractions(counts: np.ndarray, ticks: int) -> tuple[float, float, float]:
    """Per-finger counts of ticks as fractions of ``ticks``."""
    return tuple(float(c) / ticks for c in counts)
