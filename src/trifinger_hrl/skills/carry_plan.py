"""The cube's reference path along the goal trajectory.

A chain of quintic segments: from where the cube is when carrying starts to the
active goal, then from each goal to the next. Segment ``k`` starts
``lead_s(k) = T_k / 2 + anticipation_s`` before goal ``k`` becomes active, so the
cube is half-way when the goal switches, as seen by the camera that lags by about
``anticipation_s``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.control.quintic import QuinticPath
from trifinger_hrl.task import Trajectory


@dataclass(frozen=True)
class CarryTiming:
    peak_speed_mps: float = 0.25  # quintic peak speed 1.875·d/T sets the duration T
    min_duration_s: float = 0.5
    anticipation_s: float = 0.14  # mean camera lag: 90 ms delay + half a 100 ms frame


def segment_duration_s(start: np.ndarray, end: np.ndarray, timing: CarryTiming) -> float:
    distance = float(np.linalg.norm(np.asarray(end) - np.asarray(start)))
    return max(timing.min_duration_s, 1.875 * distance / timing.peak_speed_mps)


class CarryPlan:
    def __init__(
        self,
        trajectory: Trajectory,
        start_time_s: float,
        start_pos_world: np.ndarray,
        timing: CarryTiming = CarryTiming(),
    ) -> None:
        start_step = int(round(start_time_s / robot.CONTROL_DT_S))
        index = trajectory.goal_index(start_step)
        goal = trajectory.goals_world_m[index]
        first = QuinticPath(
            start_pos_world, goal, segment_duration_s(start_pos_world, goal, timing), start_time_s
        )
        self.segments: list[QuinticPath] = [first]
        for k in range(index + 1, len(trajectory)):
            previous, goal = trajectory.goals_world_m[k - 1], trajectory.goals_world_m[k]
            duration = segment_duration_s(previous, goal, timing)
            switch_s = trajectory.start_steps[k] * robot.CONTROL_DT_S
            begin = max(
                switch_s - duration / 2 - timing.anticipation_s, self.segments[-1].end_time_s
            )
            self.segments.append(QuinticPath(previous, goal, duration, begin))
        self._current = 0

    def evaluate(self, time_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference position [m], velocity [m/s], acceleration [m/s²] of the cube."""
        while (
            self._current + 1 < len(self.segments)
            and time_s >= self.segments[self._current + 1].start_time_s
        ):
            self._current += 1
        return self.segments[self._current].evaluate(time_s)
