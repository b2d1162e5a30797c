"""The arena map: where in the arena the cost goes, one point per goal segment.

Reads the per-segment records (``EpisodeReport.segments``) of any number of
``report.json`` (``evaluate``, ``ablation``) or ``robustness.json`` files and
draws the segment cost against the goal's xy radius and its height, coloured by
the previous goal's height, beside a top view of the goals coloured by cost.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.evaluation.report import EpisodeReport


class ArenaMapError(TrifingerHrlError, ValueError):
    """A report that has no per-segment records, or is no report at all."""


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


def _episodes(path: Path) -> list[dict]:
    """The episode dicts of a ``report.json`` or of every cell of a ``robustness.json``."""
    try:
        data = json.loads(path.read_text())
    except OSError as err:
        raise ArenaMapError(f"cannot read {path}: {err.strerror or err}") from None
    except ValueError:
        raise ArenaMapError(f"{path} is not JSON") from None
    if isinstance(data, dict) and isinstance(data.get("episodes"), list):
        return data["episodes"]
    if isinstance(data, dict) and isinstance(data.get("cells"), list):
        return [e for cell in data["cells"] for e in cell.get("episodes", [])]
    raise ArenaMapError(f"{path} is neither a report.json nor a robustness.json")


def load_episodes(paths: list[str | Path]) -> list[EpisodeReport]:
    """Every episode of the reports, each with its segment records."""
    episodes = []
    for path in map(Path, paths):
        found = _episodes(path)
        if not found or any("segments" not in e for e in found):
            raise ArenaMapError(
                f"{path} has no per-segment records (written before they existed); "
                "run the evaluation again to get them"
            )
        try:
            episodes += [EpisodeReport.from_dict(e) for e in found]
        except (TypeError, KeyError, ValueError):
            raise ArenaMapError(f"{path}: its episodes do not have the report layout") from None
    return episodes


def segment_points(episodes: list[EpisodeReport]) -> SegmentPoints:
    segments = [s for e in episodes for s in e.segments]
    if not segments:
        raise ArenaMapError("the reports hold no goal segments")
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


def _later_cost_limit(points: SegmentPoints) -> float | None:
    """Top of the cost axis: 10 % above the costliest later segment (None: only first goals).

    First goals last longer (30 s in the official trajectories) and include the grasp,
    so their costs would squash the others; those above the limit sit on the top edge.
    """
    later = points.cost[~points.first]
    return float(later.max()) * 1.1 if len(later) else None


def _cost_scatter(ax, x: np.ndarray, points: SegmentPoints, norm, cmap: str):
    """Segment cost against ``x``: later goals coloured by the previous goal's height, first
    goals hollow (▲ on the top edge when off the scale), a red ring where a drop happened."""
    later, first = ~points.first, points.first
    top = _later_cost_limit(points)
    cost = points.cost if top is None else np.minimum(points.cost, top)
    image = ax.scatter(
        x[later], cost[later], c=points.previous_height_mm[later], cmap=cmap, norm=norm, s=28,
        edgecolors="none",
    )  # fmt: skip
    off = first & (points.cost > cost)
    ax.scatter(
        x[first & ~off], cost[first & ~off], s=28, facecolors="none", edgecolors="0.4",
        label="first goal (from the table, incl. the grasp)",
    )  # fmt: skip
    if off.any():
        ax.scatter(
            x[off], cost[off], s=40, marker="^", facecolors="none", edgecolors="0.4",
            label="first goal, cost above the axis",
        )  # fmt: skip
    if points.dropped.any():
        ax.scatter(
            x[points.dropped], cost[points.dropped], s=90, facecolors="none", edgecolors="red",
            linewidths=1.2, label="a drop in this segment",
        )  # fmt: skip
    ax.set_ylim(0, 1.05 * (points.cost.max() if top is None else top) + 1e-9)  # costs ≥ 0
    ax.set_ylabel("segment cost (Σ official cost per step)")
    ax.grid(alpha=0.3)
    return image


def _top_view(ax, points: SegmentPoints) -> None:
    """Goals seen from above, later ones coloured by segment cost, first ones hollow; the
    arena's rim and the goals' limit as circles."""
    later, first = ~points.first, points.first
    if later.any():
        image = ax.scatter(points.x_mm[later], points.y_mm[later], c=points.cost[later],
                           cmap="magma_r", s=36)  # fmt: skip
        ax.figure.colorbar(image, ax=ax, label="segment cost (later goals)", shrink=0.8)
    ax.scatter(points.x_mm[first], points.y_mm[first], s=36, facecolors="none",
               edgecolors="0.4")  # fmt: skip
    angles = np.linspace(0, 2 * np.pi, 200)
    for radius_m, style, label in (
        (robot.ARENA_RADIUS_M, "k-", "arena rim"),
        (robot.GOAL_MAX_XY_RADIUS_M, "k:", "goal limit"),
    ):
        r_mm = radius_m * 1000
        ax.plot(r_mm * np.cos(angles), r_mm * np.sin(angles), style, lw=1, label=label)
    if points.dropped.any():
        ax.scatter(
            points.x_mm[points.dropped], points.y_mm[points.dropped], s=110, facecolors="none",
            edgecolors="red", linewidths=1.2,
        )  # fmt: skip
    ax.set_aspect("equal")
    ax.set_xlabel("goal x [mm]")
    ax.set_ylabel("goal y [mm]")
    ax.set_title("goals from above, colour: segment cost")
    ax.legend(loc="lower left", fontsize=7)


def plot_arena_map(points: SegmentPoints, path: str | Path, title: str = "") -> Path:
    """Three panels: cost vs goal radius, cost vs goal height, and the top view."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize

    path = Path(path)
    fig, axes = plt.subplots(1, 3, figsize=(18, 5.4), layout="constrained")
    norm = Normalize(robot.GOAL_MIN_HEIGHT_M * 1000, robot.GOAL_MAX_HEIGHT_M * 1000)
    image = _cost_scatter(axes[0], points.radius_mm, points, norm, "viridis")
    axes[0].set_xlabel("goal xy radius from the arena centre [mm]")
    axes[0].set_title("segment cost vs goal radius")
    _cost_scatter(axes[1], points.height_mm, points, norm, "viridis")
    axes[1].set_xlabel("goal height [mm]")
    axes[1].set_title("segment cost vs goal height")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=8)
    fig.colorbar(image, ax=axes[1], label="previous goal height [mm]", shrink=0.8)
    _top_view(axes[2], points)
    n = len(points.cost)
    fig.suptitle(f"{title}  ({n} goal segments from {points.episodes} episodes)".strip())
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def arena_map(reports: list[str | Path], out: str | Path) -> Path:
    """Read the reports and write the arena map PNG to ``out``."""
    points = segment_points(load_episodes(reports))
    names = ", ".join(Path(r).parent.name + "/" + Path(r).name for r in reports[:3])
    more = f" and {len(reports) - 3} more" if len(reports) > 3 else ""
    return plot_arena_map(points, out, title=f"Arena map of {names}{more}")
