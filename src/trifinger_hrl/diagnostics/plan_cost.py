"""What the carry plan alone costs: the score of a cube that follows its reference exactly.

The cube rests at the centre until the first carry starts (``carry_start_s``), then
moves exactly along ``CarryPlans``' chain of quintics. The score is read, as the
official one is, from the camera: a frame every ``CAMERA_PERIOD_STEPS``, each seen
``CAMERA_DELAY_STEPS`` after its capture. The difference between this and an
episode's real cost is what tracking (and drops) cost; this part is what the timing
(``CarryTiming``) and the start cost however well the cube is held, so it bounds what
faster tracking alone can win.

``on_table`` holds the plan's height at rest: a cube carried along the table
(``SkillConfig.table_after_short_carries``), whose cost is then at least its height
error under each goal, the floor of a cube that cannot be lifted.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.evaluation.analysis import CostBreakdown, cost_breakdown
from trifinger_hrl.runtime.results import EpisodeTrace
from trifinger_hrl.skills.carry_plan import CarryPlans, CarryTiming
from trifinger_hrl.task import Trajectory, sample_trajectory, step_costs

CAMERA_PERIOD_STEPS = round(1.0 / (robot.CAMERA_RATE_FPS * robot.CONTROL_DT_S))  # [steps]


def planned_positions_world_m(
    trajectory: Trajectory,
    timing: CarryTiming,
    carry_start_s: float,
    steps: np.ndarray,
    on_table: bool = False,
) -> np.ndarray:
    """(len(steps), 3) the cube's true position [m] at each of ``steps`` (increasing) if
    it followed the carry plan exactly from ``carry_start_s`` [s] on, resting at the
    centre before (``on_table``: its height at rest throughout)."""
    plans = CarryPlans(1, len(trajectory), timing)
    plans.start(0, trajectory, carry_start_s, robot.INITIAL_CUBE_POS_WORLD)
    first = int(round(carry_start_s / robot.CONTROL_DT_S))
    positions = np.tile(robot.INITIAL_CUBE_POS_WORLD, (len(steps), 1))
    for k, t in enumerate(steps):
        if t >= first:
            positions[k] = plans.position(t * robot.CONTROL_DT_S, slice(None))[0]
    if on_table:
        positions[:, 2] = robot.INITIAL_CUBE_POS_WORLD[2]
    return positions


def camera_capture_steps(n_steps: int) -> np.ndarray:
    """(n_steps,) the capture step of the frame the camera reports at each step:
    ``⌊(t − delay) / period⌋ · period`` (the first frame before any has arrived)."""
    captured = np.maximum(np.arange(n_steps) - robot.CAMERA_DELAY_STEPS, 0)
    return captured // CAMERA_PERIOD_STEPS * CAMERA_PERIOD_STEPS


def camera_seen_plan(
    trajectory: Trajectory,
    timing: CarryTiming,
    carry_start_s: float,
    n_steps: int,
    on_table: bool = False,
) -> np.ndarray:
    """(n_steps, 3) what the camera reports of a cube that follows the plan exactly; the
    plan is evaluated at the frames' capture steps only."""
    captured = camera_capture_steps(n_steps)
    frames = np.unique(captured)
    positions = planned_positions_world_m(trajectory, timing, carry_start_s, frames, on_table)
    return positions[np.searchsorted(frames, captured)]


def plan_cost(
    seeds: Sequence[int],
    timing: CarryTiming,
    carry_start_s: float,
    n_steps: int = robot.EPISODE_STEPS,
    on_table: bool = False,
) -> list[CostBreakdown]:
    """The plan-only cost of ``sample_trajectory(seed)`` for each seed, in the bins of an
    evaluation report (startup, transit xy and z, steady xy and z)."""
    breakdowns = []
    for seed in seeds:
        trajectory = sample_trajectory(seed)
        seen = camera_seen_plan(trajectory, timing, carry_start_s, n_steps, on_table)
        goals = trajectory.goals_of_steps(0, n_steps)
        trace = EpisodeTrace(seen, goals, step_costs(goals, seen))
        breakdowns.append(cost_breakdown(trace, trajectory))
    return breakdowns


def plan_cost_table(breakdowns: Sequence[CostBreakdown], title: str) -> str:
    """Markdown: the mean of each bin over the episodes, and the total."""
    names = ("startup", "transit_xy", "transit_z", "steady_xy", "steady_z", "total")
    means = [np.mean([getattr(b, name) for b in breakdowns]) for name in names]
    return "\n".join(
        [
            f"**{title}** (mean over {len(breakdowns)} trajectories)",
            "",
            "| startup | transit xy | transit z | steady xy | steady z | total |",
            "|---:|---:|---:|---:|---:|---:|",
            "| " + " | ".join(f"{m:.0f}" for m in means) + " |",
            "",
        ]
    )
