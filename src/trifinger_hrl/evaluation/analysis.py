"""Where an episode's cost goes: by phase (``cost_breakdown``) and by goal (``segment_records``).

Every step's official cost splits into an xy part ``‖e_xy‖ / 0.39 / 2`` and a z part
``|e_z| / 0.1 / 2``. Steps are put in three bins:

- startup: before the cube first comes within ``reach_m`` of the active goal
  (approach, grasp and the first lift);
- transit: from ``before_s`` before to ``after_s`` after each later goal switch;
- steady: every other step (holding at a goal; also drops and re-grasps there).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.runtime.results import EpisodeTrace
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


def startup_end_step(trace: EpisodeTrace, reach_m: float = 0.01) -> int | None:
    """The first step at which the cube is within ``reach_m`` of the active goal (the end
    of the startup), or None where it never is."""
    error = trace.cube_pos_world_m - trace.goal_world_m
    reached = np.flatnonzero(np.linalg.norm(error, axis=1) < reach_m)
    return int(reached[0]) if len(reached) else None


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
    startup_end = startup_end_step(trace, reach_m)
    if startup_end is None:
        startup_end = n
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


@dataclass(frozen=True)
class SegmentRecord:
    """The cost of one goal segment: the steps while goal ``goal_index`` is active."""

    goal_index: int
    goal_world_m: tuple[float, float, float]
    previous_goal_z_m: float | None  # None for the first goal (the cube starts on the table)
    start_step: int
    steps: int  # steps of this segment inside the episode (fewer if it was cut short)
    cost: float  # summed official cost over the segment
    drops: int | None  # drops counted while this goal was active; None if not recorded

    @property
    def goal_radius_m(self) -> float:
        """Distance of the goal from the arena centre in xy [m]."""
        return float(np.hypot(self.goal_world_m[0], self.goal_world_m[1]))


def segment_records(
    trace: EpisodeTrace, trajectory: Trajectory, drop_s: Sequence[float] | None = None
) -> tuple[SegmentRecord, ...]:
    """Cost (and drops) per goal segment of the steps in ``trace``.

    ``drop_s`` are the times [s] at which the policy detected a drop; a segment's
    drops are those within its steps.
    """
    n = len(trace.cost)
    bounds = [int(s) for s in trajectory.start_steps if s < n] + [n]
    drop_steps = None if drop_s is None else np.rint(np.asarray(drop_s) / robot.CONTROL_DT_S)
    records = []
    for i, (lo, hi) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
        drops = None
        if drop_steps is not None:
            drops = int(np.count_nonzero((drop_steps >= lo) & (drop_steps < hi)))
        goal = trajectory.goals_world_m[i]
        records.append(
            SegmentRecord(
                goal_index=i,
                goal_world_m=(float(goal[0]), float(goal[1]), float(goal[2])),
                previous_goal_z_m=None if i == 0 else float(trajectory.goals_world_m[i - 1][2]),
                start_step=lo,
                steps=hi - lo,
                cost=float(trace.cost[lo:hi].sum()),
                drops=drops,
            )
        )
    return tuple(records)
