"""What bounds an episode's start: the first seconds of batched MuJoCo episodes, measured.

``measure_startup`` runs the first ``n_steps`` of N episodes in lockstep and reports, per
episode, what the issue of a fast start asks to see:

- **times** [s]: the grasp's start (the approach legs are done), the carry's start (the
  grasp holds), the first touch (a fingertip's push sensor reads at least ``TOUCH_N``)
  and the end of the startup: the cube within ``REACH_M`` of the active goal
  (``evaluation.analysis``'s definition);
- **startup cost**: the official cost summed up to that end (all of the window when it
  is not reached, then a lower bound);
- **joint speed**: the largest ``|q̇|`` of any joint before the grasp starts [rad/s];
- **touch speed**: the fingertip's speed when it first touches [m/s] (``J q̇``, from the
  closed-form kinematics);
- **saturation**: the share of approach ticks with a joint at the torque limit;
- **camera lag at the first lift**: from the carry's start to the first camera frame
  that shows the cube ``LIFT_SEEN_M`` above its resting height [s]: how late the
  controller can see the lift.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.control.finger_chain import ClosedFormKinematics
from trifinger_hrl.control.joint_control import tip_velocities
from trifinger_hrl.diagnostics.grasp_trace import TOUCH_N
from trifinger_hrl.evaluation.analysis import cost_breakdown, startup_end_step
from trifinger_hrl.evaluation.rollout import seeded_batch_loop
from trifinger_hrl.platform.mujoco_batch import push_force_N
from trifinger_hrl.runtime.batch import SATURATED_TORQUE_NM, Tick
from trifinger_hrl.skills.grasp_and_carry import APPROACH, Phase

REACH_M = 0.01  # the startup ends when the cube is this close to the goal
LIFT_SEEN_M = 0.005  # a camera frame this far above the resting height shows the lift
DEFAULT_STEPS = 5000


@dataclass(frozen=True)
class Startup:
    """One episode's start; a time is NaN where it did not happen within the window."""

    seed: int
    grasp_s: float
    carry_s: float
    touch_s: float
    reached_s: float
    cost: float  # summed official cost to ``reached_s`` (or the whole window)
    peak_joint_speed_radps: float  # before the grasp
    touch_speed_mps: float  # the touching tip's speed at its first touch (NaN: none)
    saturated_fraction: float  # approach ticks with a joint at the limit
    lift_seen_after_s: float  # from the carry's start to a frame showing the lift


def measure_startup(
    seeds: Sequence[int],
    policy: str = "default",
    settings: tuple[str, ...] = (),
    dynamics: str = "nominal",
    n_steps: int = DEFAULT_STEPS,
    progress: bool = False,
) -> list[Startup]:
    """The first ``n_steps`` of the episodes of ``seeds``, as one MuJoCo batch."""
    n = len(seeds)
    kinematics = ClosedFormKinematics()
    joint_speed = np.zeros((n_steps, n))
    saturated = np.zeros((n_steps, n), dtype=bool)
    approaching = np.zeros((n_steps, n), dtype=bool)
    touch_t = np.full(n, -1)
    touch_speed = np.full(n, np.nan)
    camera_z = np.full((n_steps, n), np.nan)

    def record(tick: Tick) -> None:
        t, robots = tick.t, tick.robots
        joint_speed[t] = np.abs(robots.velocity_radps).max(axis=1)
        saturated[t] = (np.abs(robots.torque_Nm) >= SATURATED_TORQUE_NM).any(axis=1)
        approaching[t] = tick.policy.skills.phase == APPROACH
        camera_z[t] = tick.camera.position_m[:, 2]
        force_N = push_force_N(robots.tip_force)
        first = (touch_t < 0) & (force_N >= TOUCH_N).any(axis=1)
        if first.any():
            rows = np.flatnonzero(first)
            _, jacobians = kinematics.tips_and_jacobians(robots.position_rad[rows])
            speeds = np.linalg.norm(tip_velocities(jacobians, robots.velocity_radps[rows]), axis=2)
            touching = force_N[rows] >= TOUCH_N
            touch_speed[rows] = np.where(touching, speeds, 0.0).max(axis=1)
            touch_t[rows] = t

    loop = seeded_batch_loop(seeds, policy, settings, dynamics, n_steps, on_tick=record)
    loop.run(progress=progress)
    results = loop.results()
    batch_policy, trajectories = loop.batch_policy, loop.trajectories
    dt = robot.CONTROL_DT_S
    rest_z = 0.5 * robot.CUBE_WIDTH_M
    startups = []
    for i, seed in enumerate(seeds):
        changes = batch_policy.phase_changes_of(i)
        grasp_s = _first(changes, Phase.GRASP.value)
        carry_s = _first(changes, Phase.CARRY.value)
        reached = startup_end_step(results[i].trace, REACH_M)
        breakdown = cost_breakdown(results[i].trace, trajectories[i], reach_m=REACH_M)
        before_grasp = slice(0, n_steps if np.isnan(grasp_s) else int(round(grasp_s / dt)))
        lift_seen = np.nan
        if not np.isnan(carry_s):
            after = np.flatnonzero(camera_z[int(round(carry_s / dt)) :, i] >= rest_z + LIFT_SEEN_M)
            lift_seen = after[0] * dt if len(after) else np.nan
        approach_ticks = approaching[:, i]
        startups.append(
            Startup(
                seed=seed,
                grasp_s=grasp_s,
                carry_s=carry_s,
                touch_s=touch_t[i] * dt if touch_t[i] >= 0 else np.nan,
                reached_s=np.nan if reached is None else reached * dt,
                cost=breakdown.startup,
                peak_joint_speed_radps=float(joint_speed[before_grasp, i].max()),
                touch_speed_mps=float(touch_speed[i]),
                saturated_fraction=float(saturated[approach_ticks, i].mean())
                if approach_ticks.any()
                else 0.0,
                lift_seen_after_s=lift_seen,
            )
        )
    return startups


def _first(phase_changes, phase: str) -> float:
    times = [time_s for time_s, name in phase_changes if name == phase]
    return times[0] if times else np.nan


def startup_table(startups: Sequence[Startup], title: str) -> str:
    """Means over the episodes (with the count where a time is missing), as markdown."""

    def mean(values, scale=1.0, digits=2):
        values = np.array(values, dtype=float)
        ok = values[np.isfinite(values)]
        if not len(ok):
            return "–"
        text = f"{ok.mean() * scale:.{digits}f} (max {ok.max() * scale:.{digits}f})"
        return text if len(ok) == len(values) else f"{text}, {len(values) - len(ok)} missing"

    rows = [
        f"# {title}",
        "",
        f"{len(startups)} episodes; mean (max) over them.",
        "",
        "| figure | value |",
        "|---|---|",
        f"| grasp starts [s] | {mean([s.grasp_s for s in startups])} |",
        f"| first touch [s] | {mean([s.touch_s for s in startups])} |",
        f"| carry starts [s] | {mean([s.carry_s for s in startups])} |",
        f"| cube within {REACH_M * 100:.0f} cm of the goal [s] | "
        f"{mean([s.reached_s for s in startups])} |",
        f"| startup cost | {mean([s.cost for s in startups], digits=0)} |",
        f"| peak joint speed before the grasp [rad/s] | "
        f"{mean([s.peak_joint_speed_radps for s in startups])} |",
        f"| fingertip speed at first touch [m/s] | "
        f"{mean([s.touch_speed_mps for s in startups], digits=3)} |",
        f"| approach ticks at the torque limit [%] | "
        f"{mean([s.saturated_fraction for s in startups], 100.0, 1)} |",
        f"| carry start to a frame showing the lift [s] | "
        f"{mean([s.lift_seen_after_s for s in startups])} |",
    ]
    return "\n".join(rows) + "\n"
