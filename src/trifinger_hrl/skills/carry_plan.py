"""The cube's reference path along the goal trajectory, one per episode of a batch.

A chain of quintic segments: from where the cube is when carrying starts to the
active goal, then from each goal to the next. Segment ``k`` starts
``lead_s(k) = T_k / 2 + anticipation_s`` before goal ``k`` becomes active, so the
cube is half-way when the goal switches, as seen by the camera that lags by about
``anticipation_s``. ``CarryPlans`` keeps every episode's chain in padded arrays,
so a tick evaluates all of them at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.control.quintic import (
    PEAK_ACCEL_FACTOR,
    PEAK_SPEED_FACTOR,
    check_durations,
    quintic_segment,
    quintic_segment_position,
)
from trifinger_hrl.task import Trajectory


@dataclass(frozen=True)
class CarryTiming:
    """How fast the cube is carried from goal to goal.

    A segment of length ``d`` [m] lasts the longest of ``min_duration_s``,
    ``1.875 d / peak_speed_mps`` and ``√(5.77 d / peak_accel_mps2)``: the speed bound
    sets long moves, the acceleration bound sets short ones (a quintic's peak
    acceleration ``5.77 d / T²`` grows as its duration shrinks).
    """

    peak_speed_mps: float = 0.25
    peak_accel_mps2: float = 0.5
    min_duration_s: float = 0.5
    anticipation_s: float = 0.14  # mean camera lag: 90 ms delay + half a 100 ms frame

    def __post_init__(self) -> None:
        check_durations("timing.min_duration_s", self.min_duration_s)
        check_durations("timing.peak_speed_mps", self.peak_speed_mps)
        check_durations("timing.peak_accel_mps2", self.peak_accel_mps2)


def segment_duration_s(start: np.ndarray, end: np.ndarray, timing: CarryTiming) -> float:
    """Duration [s] of the quintic from ``start`` to ``end`` [m] (``CarryTiming``)."""
    distance = float(np.linalg.norm(np.asarray(end) - np.asarray(start)))
    return max(
        timing.min_duration_s,
        PEAK_SPEED_FACTOR * distance / timing.peak_speed_mps,
        float(np.sqrt(PEAK_ACCEL_FACTOR * distance / timing.peak_accel_mps2)),
    )


class CarryPlans:
    """Carry plans of ``n`` episodes; ``start`` sets one, ``evaluate`` reads many.

    The segment each episode follows is kept in ``_current_*`` arrays, with its
    displacement ``end − start``, so a tick gathers and subtracts nothing; they move on
    only at the tick the earliest next segment begins.
    """

    def __init__(self, n: int, max_segments: int, timing: CarryTiming = CarryTiming()) -> None:
        self.timing = timing
        self.start_pos = np.zeros((n, max_segments, 3))  # segment start [m]
        self.end_pos = np.zeros((n, max_segments, 3))  # segment end [m]
        self.duration_s = np.ones((n, max_segments))
        self.begin_s = np.full((n, max_segments + 1), np.inf)  # padding never begins
        self.segment = np.zeros(n, dtype=int)  # the segment being followed
        self._current_start = np.zeros((n, 3))
        self._current_delta = np.zeros((n, 3))  # segment end − start [m]
        self._current_duration_s = np.ones(n)
        self._current_begin_s = np.zeros(n)
        self._next_begin_s = np.full(n, np.inf)  # when each episode's next segment begins
        self._earliest_next_s = np.inf

    def start(
        self, episode: int, trajectory: Trajectory, start_time_s: float, start_pos_world: np.ndarray
    ) -> None:
        """Episode ``episode``'s plan from ``start_pos_world`` at ``start_time_s``."""
        timing = self.timing
        start_step = int(round(start_time_s / robot.CONTROL_DT_S))
        index = trajectory.goal_index(start_step)
        goals = trajectory.goals_world_m
        starts = [np.asarray(start_pos_world, dtype=float), *goals[index : len(trajectory) - 1]]
        begins, durations = [start_time_s], []
        for k, (start, goal) in enumerate(zip(starts, goals[index:], strict=True)):
            durations.append(segment_duration_s(start, goal, timing))
            if k:
                switch_s = trajectory.start_steps[index + k] * robot.CONTROL_DT_S
                end_of_previous = begins[-1] + durations[-2]
                begins.append(
                    max(switch_s - durations[-1] / 2 - timing.anticipation_s, end_of_previous)
                )
        n = len(durations)
        if n > self.start_pos.shape[1]:
            raise ValueError(f"a plan of {n} segments does not fit {self.start_pos.shape[1]}")
        self.start_pos[episode, :n] = starts
        self.end_pos[episode, :n] = goals[index:]
        self.duration_s[episode] = 1.0
        self.duration_s[episode, :n] = durations
        self.begin_s[episode] = np.inf
        self.begin_s[episode, :n] = begins
        self._follow(np.array([episode]), np.zeros(1, dtype=int))

    def _follow(self, episodes: np.ndarray, segments: np.ndarray) -> None:
        self.segment[episodes] = segments
        self._current_start[episodes] = self.start_pos[episodes, segments]
        self._current_delta[episodes] = (
            self.end_pos[episodes, segments] - self._current_start[episodes]
        )
        self._current_duration_s[episodes] = self.duration_s[episodes, segments]
        self._current_begin_s[episodes] = self.begin_s[episodes, segments]
        self._next_begin_s[episodes] = self.begin_s[episodes, segments + 1]
        self._earliest_next_s = self._next_begin_s.min()

    def evaluate(self, time_s: float, episodes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference position [m], velocity [m/s], acceleration [m/s²] (B, 3) of the cubes
        of ``episodes`` (an index array or slice)."""
        return quintic_segment(*self._segments_at(time_s, episodes))

    def position(self, time_s: float, episodes) -> np.ndarray:
        """The reference position of ``evaluate`` alone [m] (B, 3), the same bits."""
        return quintic_segment_position(*self._segments_at(time_s, episodes))

    def _segments_at(self, time_s: float, episodes) -> tuple:
        """The arguments of ``quintic_segment`` for the segments ``episodes`` follow at
        ``time_s``."""
        if time_s >= self._earliest_next_s:
            self._advance(time_s)
        return (
            self._current_start[episodes],
            self._current_delta[episodes],
            self._current_duration_s[episodes],
            self._current_begin_s[episodes],
            time_s,
        )

    def _advance(self, time_s: float) -> None:
        """Move every episode whose next segment has begun on to the last one begun."""
        moving = np.flatnonzero(time_s >= self._next_begin_s)
        begun = time_s >= self.begin_s[moving]  # (B, S + 1), monotone along S
        self._follow(moving, begun.sum(axis=1) - 1)
