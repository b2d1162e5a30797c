"""The arena map: where in the arena the cost goes, one point per goal segment.

Reads the per-segment records (``EpisodeReport.segments``) of any number of
``report.json`` (``evaluate``, ``ablation``) or ``robustness.json`` files and
draws (``plots.arena_map``) the segment cost against the goal's xy radius and its
height, coloured by the previous goal's height, beside a top view of the goals
coloured by cost.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trifinger_hrl.evaluation.report import EpisodeReport, ReportError, load_episodes
from trifinger_hrl.plots.arena_map import plot_arena_map


@dataclass(frozen=True)
class SegmentPoints:
    """The segments of all episodes read, as arrays (one entry per segment)."""

    radius_mm: np.ndarray
    x_mm: np.ndarray
    y_mm: np.ndarray
    height_mm: np.ndarray
    previous_height_mm: np.ndarray  # NaN for first goals
    cost: np.ndarray
    dropped: np.ndarray  # bool: at least one drop while this goal was active
    episodes: int

    @property
    def first(self) -> np.ndarray:
        return np.isnan(self.previous_height_mm)


def segment_points(episodes: list[EpisodeReport]) -> SegmentPoints:
    segments = [s for e in episodes for s in e.segments]
    if not segments:
        raise ReportError("the reports hold no goal segments")
    goal_mm = np.array([s.goal_world_m for s in segments]) * 1000
    previous = [np.nan if s.previous_goal_z_m is None else s.previous_goal_z_m for s in segments]
    return SegmentPoints(
        radius_mm=np.hypot(goal_mm[:, 0], goal_mm[:, 1]),
        x_mm=goal_mm[:, 0],
        y_mm=goal_mm[:, 1],
        height_mm=goal_mm[:, 2],
        previous_height_mm=np.array(previous) * 1000,
        cost=np.array([s.cost for s in segments]),
        dropped=np.array([(s.drops or 0) > 0 for s in segments]),
        episodes=len(episodes),
    )


def arena_map(reports: list[str | Path], out: str | Path) -> Path:
    """Read the reports and write the arena map PNG to ``out``."""
    points = segment_points(load_episodes(reports))
    names = ", ".join(Path(r).parent.name + "/" + Path(r).name for r in reports[:3])
    more = f" and {len(reports) - 3} more" if len(reports) > 3 else ""
    return plot_arena_map(points, out, title=f"Arena map of {names}{more}")
