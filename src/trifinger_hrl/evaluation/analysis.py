"""Where an episode's cost goes.

Every step's official cost splits into an xy part ``‖e_xy‖ / 0.39 / 2`` and a z part
``|e_z| / 0.1 / 2``. Steps are put in three bins:

- startup: before the cube first comes within ``reach_m`` of the active goal
  (approach, grasp and the first lift);
- transit: from ``before_s`` before to ``after_s`` after each later goal switch;
- steady: every other step (holding at a goal; also drops and re-grasps there).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.evaluation.episode import EpisodeTrace
from trifinger_hrl.task import Trajectory

XY_RANGE_M = 2 * robot.ARENA_RADIUS_M
Z_RANGE_M = robot.GOAL_MAX_HEIGHT_M


@dataclass(frozen=True)
class CostBreakdown:
    """Summed cost per bin (the total is minus the score)."""

    startup: float
    transit_xy: float
    transit_z: float
    steady_xy: float
    steady_z: float

    @property
    def total(self) -> float:
        return self.startup + self.transit_xy + self.transit_z + self.steady_xy + self.steady_z


def cost_breakdown(
    trace: EpisodeTrace,
    trajectory: Trajectory,
    reach_m: float = 0.01,
    before_s: float = 1.0,
    after_s: float = 2.0,
) -> CostBreakdown:
    error = trace.cube_pos_world_m - trace.goal_world_m
    xy = np.linalg.norm(error[:, :2], axis=1) / XY_RANGE_M / 2
    z = np.abs(error[:, 2]) / Z_RANGE_M / 2
    n = len(xy)
    reached = np.flatnonzero(np.linalg.norm(error, axis=1) < reach_m)
    startup_end = int(reached[0]) if len(reached) else n
    transit = np.zeros(n, dtype=bool)
    for switch in trajectory.start_steps[1:]:
        if switch <= startup_end:
            continue
        lo = max(startup_end, int(switch - before_s / robot.CONTROL_DT_S))
        transit[lo : min(n, int(switch + after_s / robot.CONTROL_DT_S))] = True
    steady = ~transit
    steady[:startup_end] = False
    return CostBreakdown(
        startup=float(xy[:startup_end].sum() + z[:startup_end].sum()),
        transit_xy=float(xy[transit].sum()),
        transit_z=float(z[transit].sum()),
        steady_xy=float(xy[steady].sum()),
        steady_z=float(z[steady].sum()),
    )
