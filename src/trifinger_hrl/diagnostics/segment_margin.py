"""How much static grip margin each goal of an evaluation left, against the drops there.

For every goal segment of an evaluation's episodes (``report.json``), the *margin* is

    margin = holdable_mass(face-centre contacts, cube at the goal, yaw 0, the episode's μ)
             / the episode's cube mass,

with ``control.grasp_capacity.holdable_mass`` (the motors' static bound) and the
episode's cube as ``--dynamics`` drew it (nominal: 94 g, tip–cube μ 0.5). It describes
the goal and the cube, not the contacts the policy really chose or the cube's real yaw:
those the report does not keep. Below 1 no controller could hold that cube still there
with those contacts. ``margin_table`` groups the segments by margin and counts their drops.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trifinger_hrl.control.grasp_capacity import contacts_capacity
from trifinger_hrl.control.kinematics import TriFingerKinematics
from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.evaluation.dynamics import DYNAMICS, episode_dynamics
from trifinger_hrl.planner.contact_space import ACTION_DIM, contacts_from_action
from trifinger_hrl.platform.randomized import cube_mass_and_mu

MARGIN_EDGES = (0.0, 1.0, 1.25, 1.5, 2.0, math.inf)


class MarginReportError(TrifingerHrlError, ValueError):
    """The file is not an evaluation report with goal segments."""


@dataclass(frozen=True)
class SegmentMargin:
    seed: int | None
    goal_index: int
    goal_world_m: tuple[float, float, float]
    cube_mass_kg: float
    tip_cube_mu: float
    holdable_mass_kg: float
    drops: int

    @property
    def margin(self) -> float:
        return self.holdable_mass_kg / self.cube_mass_kg


def _episodes(path: Path) -> tuple[str, list[dict]]:
    try:
        data = json.loads(path.read_text())
        dynamics, episodes = data["dynamics"], data["episodes"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise MarginReportError(f"{path}: not an evaluation report.json ({err})") from None
    if dynamics not in DYNAMICS:
        raise MarginReportError(f"{path}: unknown dynamics {dynamics!r}")
    if not episodes or any(not e.get("segments") for e in episodes):
        raise MarginReportError(f"{path}: its episodes have no goal segments (an older report)")
    return dynamics, episodes


def segment_margins(path: str | Path) -> list[SegmentMargin]:
    """The margin of every goal segment of every episode in ``path`` (a ``report.json``)."""
    dynamics, episodes = _episodes(Path(path))
    kinematics = TriFingerKinematics()
    contacts = contacts_from_action(np.zeros(ACTION_DIM), 0.0)  # the face centres
    margins = []
    for episode in episodes:
        seed = episode["seed"]
        mass_kg, mu = cube_mass_and_mu(episode_dynamics(dynamics, seed))
        for segment in episode["segments"]:
            goal = np.asarray(segment["goal_world_m"], dtype=float)
            capacity = contacts_capacity(kinematics, contacts, goal, 0.0, mu)
            margins.append(
                SegmentMargin(
                    seed=seed,
                    goal_index=int(segment["goal_index"]),
                    goal_world_m=tuple(float(v) for v in goal),
                    cube_mass_kg=mass_kg,
                    tip_cube_mu=mu,
                    holdable_mass_kg=capacity.reached_mass_kg,
                    drops=int(segment["drops"] or 0),
                )
            )
    return margins


def margin_table(margins: list[SegmentMargin], title: str) -> str:
    """Markdown: segments, drops and drops per segment in each margin band."""
    rows = [
        title,
        "",
        "| margin (holdable / cube mass) | segments | drops | drops per segment |",
        "|---|---:|---:|---:|",
    ]
    values = np.array([m.margin for m in margins])
    drops = np.array([m.drops for m in margins])
    for low, high in zip(MARGIN_EDGES[:-1], MARGIN_EDGES[1:], strict=True):
        band = (values >= low) & (values < high)
        label = f"≥ {low:g}" if math.isinf(high) else f"{low:g} – {high:g}"
        rate = f"{drops[band].mean():.2f}" if band.any() else "–"
        rows.append(f"| {label} | {int(band.sum())} | {int(drops[band].sum())} | {rate} |")
    rows.append(f"| all | {len(margins)} | {int(drops.sum())} | {drops.mean():.2f} |")
    return "\n".join(rows) + "\n"
