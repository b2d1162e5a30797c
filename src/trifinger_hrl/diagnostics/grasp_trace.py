"""What the grasp does before the cube is lost: a sampled trace of batched MuJoCo episodes.

``record_grasp_trace`` runs N episodes in lockstep and keeps, every ``every`` ticks, the
cube's true orientation (the scored camera pose), each fingertip's push-sensor force and
which finger is the lone one (``GraspAndCarry.unopposed_fingers``); the skills' phase
changes give the exact carry and drop times. Four tables read it at each goal switch
``s`` whose cube was being carried 1.5 s before it (before the move to the new goal
begins):

- **turn**: the angle the cube turned from 0.5 s into its carry to ``s − 1.5 s`` (carries
  of at least 3 s by then), against a drop in the move (detected in ``[s − 1, s + 2)`` s)
  and before the next switch (``[s − 1, s + 9)`` s);
- **move**: the move's drop rate by its length, the new goal's distance from the arena's
  centre, and the old goal's height;
- **lone touch**: the share of ``[s − 1.5, s − 0.5)`` s in which the lone finger read
  under ``TOUCH_N`` (out of touch), against the move's drop rate;
- **lone side**: the angle between the new goal's heading from the arena's centre and
  the lone finger's base, for goals within and beyond ``EDGE_RADIUS_M``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.atomic import write_text_atomic
from trifinger_hrl.evaluation.rollout import seeded_batch_loop
from trifinger_hrl.planner.contact_space import FINGER_BASE_HEADING_RAD
from trifinger_hrl.platform.mujoco_batch import push_force_N
from trifinger_hrl.runtime.batch import Tick
from trifinger_hrl.skills.grasp_and_carry import Phase

TOUCH_N = 0.1  # a fingertip reading less than this is out of touch [N]
CHECK_BEFORE_SWITCH_S = 1.5  # the move to a new goal starts at most this early
TURN_BINS_DEG = (0.0, 10.0, 20.0, 35.0, 50.0, 180.0)
LENGTH_BINS_M = (0.0, 0.05, 0.10, 0.15, 0.20, 0.40)
RADIUS_BINS_M = (0.0, 0.04, 0.08, 0.10, 0.12, 0.20)
HEIGHT_BINS_M = (0.0, 0.04, 0.06, 0.08, 0.12)
LONE_OUT_BINS = (0.0, 0.01, 0.5, 1.0)
SIDE_BINS_DEG = (0.0, 60.0, 120.0, 180.0)
EDGE_RADIUS_M = 0.10


@dataclass(frozen=True)
class GraspTrace:
    """Samples every ``every`` ticks of ``n`` episodes; times in [s]."""

    seeds: tuple[int, ...]
    every: int
    orientation_xyzw: np.ndarray  # (S, n, 4) the scored camera orientation
    tip_force_N: np.ndarray  # (S, n, 3) push-sensor force
    lone: np.ndarray  # (S, n, 3) bool: the finger nothing presses against
    goals_world_m: np.ndarray  # (n, G, 3)
    switch_s: np.ndarray  # (n, G) when each goal becomes active
    carries_s: tuple[tuple[tuple[float, float, bool], ...], ...]  # (start, end, dropped)

    def sample(self, time_s: float) -> int:
        step = int(round(time_s / robot.CONTROL_DT_S))
        return int(np.clip(step // self.every, 0, len(self.orientation_xyzw) - 1))

    def drops_s(self, episode: int) -> np.ndarray:
        return np.array([end for _, end, dropped in self.carries_s[episode] if dropped])

    def carry_at(self, episode: int, time_s: float) -> tuple[float, float, bool] | None:
        for carry in self.carries_s[episode]:
            if carry[0] <= time_s < carry[1]:
                return carry
        return None


def record_grasp_trace(
    seeds: Sequence[int],
    dynamics: str = "nominal",
    policy: str = "default",
    settings: tuple[str, ...] = (),
    n_steps: int = robot.EPISODE_STEPS,
    every: int = 5,
    progress: bool = False,
) -> GraspTrace:
    """Run the episodes of ``seeds`` as one MuJoCo batch and sample them."""
    n = len(seeds)
    samples = -(-n_steps // every)
    orientation = np.zeros((samples, n, 4))
    force = np.zeros((samples, n, 3))
    lone = np.zeros((samples, n, 3), dtype=bool)

    def record(tick: Tick) -> None:
        if tick.t % every:
            return
        row = tick.t // every
        orientation[row] = tick.platform.true_camera_observation(tick.t).orientation_xyzw
        force[row] = push_force_N(tick.robots.tip_force)
        lone[row] = tick.policy.skills.unopposed_fingers

    loop = seeded_batch_loop(seeds, policy, settings, dynamics, n_steps, on_tick=record)
    loop.run(progress=progress)
    batch_policy, trajectories = loop.batch_policy, loop.trajectories
    end_s = n_steps * robot.CONTROL_DT_S
    carries = tuple(carries_from_phases(batch_policy.phase_changes_of(i), end_s) for i in range(n))
    return GraspTrace(
        tuple(seeds),
        every,
        orientation,
        force,
        lone,
        np.array([tr.goals_world_m for tr in trajectories]),
        np.array([tr.start_steps for tr in trajectories]) * robot.CONTROL_DT_S,
        carries,
    )


def carries_from_phases(phase_changes, end_s: float) -> tuple[tuple[float, float, bool], ...]:
    """(start, end, ended in a drop) of each carry, from ``(time [s], phase name)`` changes
    (``phase_changes_of``; a drop is a release, as in ``recovery``)."""
    carries, start = [], None
    for time_s, phase in phase_changes:
        if phase == Phase.CARRY.value:
            start = time_s
        elif start is not None:
            carries.append((start, time_s, phase == Phase.RELEASE.value))
            start = None
    if start is not None:
        carries.append((start, end_s, False))
    return tuple(carries)


def turned_deg(a_xyzw: np.ndarray, b_xyzw: np.ndarray) -> float:
    """The angle [deg] of the rotation from orientation ``a`` to ``b``."""
    a, b = np.asarray(a_xyzw, dtype=float), np.asarray(b_xyzw, dtype=float)
    cos_half = abs(float(a @ b)) / (np.linalg.norm(a) * np.linalg.norm(b))
    return float(np.degrees(2.0 * np.arccos(min(1.0, cos_half))))


@dataclass(frozen=True)
class Move:
    """One goal switch reached while carrying, and what came of it."""

    episode: int
    switch_s: float
    length_m: float
    goal_radius_m: float
    from_height_m: float
    turned_deg: float | None  # None: carried less than 3 s before the check
    lone_out_share: float | None  # None: no lone finger
    lone_side_deg: float | None  # goal heading − lone finger's base heading; None: not one
    drop_in_move: bool
    drop_before_next: bool


def moves(trace: GraspTrace) -> list[Move]:
    """Every goal switch whose cube was carried ``CHECK_BEFORE_SWITCH_S`` before it."""
    found = []
    for i in range(len(trace.seeds)):
        drops = trace.drops_s(i)
        for k in range(1, trace.switch_s.shape[1]):
            switch = float(trace.switch_s[i, k])
            check = switch - CHECK_BEFORE_SWITCH_S
            carry = trace.carry_at(i, check)
            if carry is None:
                continue
            at_check = trace.sample(check)
            turned = None
            if check - carry[0] >= 3.0:
                turned = turned_deg(
                    trace.orientation_xyzw[trace.sample(carry[0] + 0.5), i],
                    trace.orientation_xyzw[at_check, i],
                )
            lone_mask = trace.lone[at_check, i]
            share = None
            if lone_mask.any():
                rows = slice(at_check, trace.sample(switch - 0.5))
                force = trace.tip_force_N[rows, i][:, lone_mask]
                share = float((force < TOUCH_N).mean())
            old, new = trace.goals_world_m[i, k - 1], trace.goals_world_m[i, k]
            side = None
            if lone_mask.sum() == 1:
                turn = math.atan2(new[1], new[0]) - FINGER_BASE_HEADING_RAD[lone_mask][0]
                side = abs(math.degrees(math.remainder(turn, 2.0 * math.pi)))
            found.append(
                Move(
                    i,
                    switch,
                    float(np.linalg.norm(new - old)),
                    float(np.linalg.norm(new[:2])),
                    float(old[2]),
                    turned,
                    share,
                    side,
                    bool(np.any((drops >= switch - 1.0) & (drops < switch + 2.0))),
                    bool(np.any((drops >= switch - 1.0) & (drops < switch + 9.0))),
                )
            )
    return found


def _binned(title: str, unit: str, values, found: list[Move], edges, both: bool = False):
    """A table of the moves whose value lies in each bin ``[lo, hi)`` (the last one with
    its top) and their drop rates."""
    header = f"| {title} | moves | drop in the move |"
    lines = [header + (" drop before the next switch |" if both else "")]
    lines.append("|---|---:|---:|" + ("---:|" if both else ""))
    unit = f" {unit}" if unit else ""
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        top = hi == edges[-1]
        chosen = [
            m
            for m, v in zip(found, values, strict=True)
            if v is not None and (lo <= v < hi or (top and v == hi))
        ]
        if not chosen:
            continue
        in_move = np.mean([m.drop_in_move for m in chosen])
        row = f"| {lo:g}–{hi:g}{unit} | {len(chosen)} | {in_move:.2f} |"
        if both:
            row += f" {np.mean([m.drop_before_next for m in chosen]):.2f} |"
        lines.append(row)
    return "\n".join(lines)


def trace_markdown(trace: GraspTrace, title: str) -> str:
    """The four tables of the module docstring."""
    found = moves(trace)
    drops = sum(len(trace.drops_s(i)) for i in range(len(trace.seeds)))
    rate = np.mean([m.drop_in_move for m in found]) if found else float("nan")
    parts = [
        f"# {title}",
        "",
        f"{len(trace.seeds)} episodes, {drops} drops; {len(found)} goal switches reached "
        f"while carrying, {rate:.2f} of them with a drop in the move.",
        "",
        "## The cube's turn since its carry began (carries of 3 s or more)",
        "",
        _binned("turned", "°", [m.turned_deg for m in found], found, TURN_BINS_DEG, both=True),
        "",
        "## The moves",
        "",
        _binned("move length", "m", [m.length_m for m in found], found, LENGTH_BINS_M),
        "",
        _binned("new goal's radius", "m", [m.goal_radius_m for m in found], found, RADIUS_BINS_M),
        "",
        _binned("old goal's height", "m", [m.from_height_m for m in found], found, HEIGHT_BINS_M),
        "",
        f"## The lone finger out of touch (under {TOUCH_N:g} N), 1.5 s to 0.5 s before a switch",
        "",
        _binned("share of the time", "", [m.lone_out_share for m in found], found, LONE_OUT_BINS),
        "",
        "## The new goal's heading against the lone finger's base",
        "",
    ]
    for name, beyond in ((f"goal within {EDGE_RADIUS_M:g} m", False), ("goal further out", True)):
        chosen = [m for m in found if (m.goal_radius_m >= EDGE_RADIUS_M) == beyond]
        sides = [m.lone_side_deg for m in chosen]
        parts += [_binned(f"{name}: angle", "°", sides, chosen, SIDE_BINS_DEG), ""]
    return "\n".join(parts)


def write_trace(trace: GraspTrace, out_dir: Path, title: str) -> str:
    """``grasp_trace.md`` (returned) and ``grasp_trace.npz`` in ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    text = trace_markdown(trace, title)
    write_text_atomic(out_dir / "grasp_trace.md", text)
    np.savez_compressed(
        out_dir / "grasp_trace.npz",
        seeds=np.array(trace.seeds),
        orientation_xyzw=trace.orientation_xyzw,
        tip_force_N=trace.tip_force_N,
        lone=trace.lone,
        goals_world_m=trace.goals_world_m,
        switch_s=trace.switch_s,
    )
    return text
