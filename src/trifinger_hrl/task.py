"""The official task: goal trajectories, the active goal, per-step cost and score.

A trajectory is a list of ``(t, [x, y, z])``: from step ``t`` on, the cube should be
at ``[x, y, z]`` (world frame, metres). Python objects are taken as the official
tools make them (``mct.sample_goal()`` gives ``(int, numpy array)`` pairs): ``t``
any Python or numpy integer, the position any sequence or numpy array of 3 finite
numbers (never bools). Costs and scores delegate to
``trifinger_simulation.tasks.move_cube_on_trajectory`` so the figures are the
official ones (imported on first use, so that parsing does not load the
simulator)::

    cost(t)  = (‖p_xy − g_xy‖ / 0.39 + |p_z − g_z| / 0.1) / 2
    score    = −Σ_t cost(t)        (p from the camera's filtered_object_pose)
"""

from __future__ import annotations

import json
import math
import numbers
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.errors import TrifingerHrlError

OfficialTrajectory = list[tuple[int, list[float]]]


class InvalidTrajectoryError(TrifingerHrlError, ValueError):
    """A goal trajectory that cannot be used; the message names the step and reason."""


@dataclass(frozen=True)
class Trajectory:
    """A validated goal trajectory.

    Attributes:
        start_steps: step index from which each goal is active, strictly increasing,
            the first is 0.
        goals_world_m: goal positions in the world frame [m], shape (n, 3).
    """

    start_steps: np.ndarray
    goals_world_m: np.ndarray

    def __post_init__(self) -> None:
        self.start_steps.setflags(write=False)
        self.goals_world_m.setflags(write=False)

    def __len__(self) -> int:
        return len(self.start_steps)

    def goal_index(self, t: int) -> int:
        """Index of the goal active at step ``t``."""
        return int(np.searchsorted(self.start_steps, t, side="right")) - 1

    def active_goal(self, t: int) -> np.ndarray:
        """Goal position [m] active at step ``t``."""
        return self.goals_world_m[self.goal_index(t)]

    def goals_of_steps(self, start: int, stop: int) -> np.ndarray:
        """The goal position [m] active at each step ``start … stop − 1``, shape (…, 3)."""
        index = np.searchsorted(self.start_steps, np.arange(start, stop), side="right") - 1
        return self.goals_world_m[index]

    def next_switch_step(self, t: int) -> int | None:
        """First step after ``t`` at which the goal changes, or None."""
        i = self.goal_index(t) + 1
        return int(self.start_steps[i]) if i < len(self) else None

    def to_official(self) -> OfficialTrajectory:
        """The ``[(t, [x, y, z]), ...]`` form used by ``trifinger_simulation``."""
        return [
            (int(t), [float(v) for v in g])
            for t, g in zip(self.start_steps, self.goals_world_m, strict=True)
        ]

    def to_json(self) -> str:
        return json.dumps(self.to_official())


#: What ``load_trajectory`` takes: a ``Trajectory``, a file path, JSON text, or the
#: decoded / Python form (a list or tuple of ``(t, position)``, or ``{"goal": [...]}``).
TrajectorySource = Trajectory | str | os.PathLike | Sequence[object] | Mapping[str, object]


def _show(value: object) -> str:
    """``repr`` on one line (a 2-D numpy array's spans several)."""
    return " ".join(repr(value).split())


def _is_number(value: object) -> bool:
    """A real number, Python or numpy (``int``, ``np.int64``, ``np.float32``, ...), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _as_number(value: object, step: int, what: str) -> float:
    if not _is_number(value):
        raise InvalidTrajectoryError(f"step {step}: {what} is not a number: {_show(value)}")
    number = float(value)
    if not math.isfinite(number):
        raise InvalidTrajectoryError(f"step {step}: {what} is not finite: {_show(value)}")
    return number


def _as_position(value: object, step: int) -> list[float]:
    """``[x, y, z]`` from a sequence or 1-D numpy array of 3 finite numbers."""
    if isinstance(value, np.ndarray):
        items = list(value) if value.ndim == 1 else None
    elif isinstance(value, Sequence) and not isinstance(value, (str, bytes)):
        items = list(value)
    else:
        items = None
    if items is None or len(items) != 3:
        raise InvalidTrajectoryError(
            f"step {step}: goal must be 3 numbers [x, y, z], got {_show(value)}"
        )
    return [_as_number(v, step, "goal coordinate") for v in items]


def parse_trajectory(data: object) -> Trajectory:
    """Validate a list or tuple of ``(t, position)``, or ``{"goal": [...]}`` (JSON or Python).

    ``t`` is a whole, non-negative number (Python or numpy; the first is 0, then
    strictly increasing); ``position`` a sequence or numpy array of 3 finite numbers
    inside the official goal space. Bools are not numbers.

    Raises:
        InvalidTrajectoryError: naming the step index and the reason.
    """
    if isinstance(data, Mapping):
        if "goal" not in data:
            raise InvalidTrajectoryError('trajectory object has no "goal" entry')
        data = data["goal"]
    if not isinstance(data, (list, tuple)):
        raise InvalidTrajectoryError(
            f"trajectory must be a list of [t, [x, y, z]], got {type(data).__name__}"
        )
    if len(data) == 0:
        raise InvalidTrajectoryError("trajectory is empty")

    steps: list[int] = []
    goals: list[list[float]] = []
    for i, entry in enumerate(data):
        if not isinstance(entry, (list, tuple)) or len(entry) != 2:
            raise InvalidTrajectoryError(f"step {i}: expected [t, [x, y, z]], got {_show(entry)}")
        t_raw, goal_raw = entry
        t = _as_number(t_raw, i, "time")
        if t != int(t) or t < 0:
            raise InvalidTrajectoryError(
                f"step {i}: time must be a whole step index, got {_show(t_raw)}"
            )
        if i == 0 and t != 0:
            raise InvalidTrajectoryError(f"step 0: first time must be 0, got {_show(t_raw)}")
        if steps and t <= steps[-1]:
            raise InvalidTrajectoryError(
                f"step {i}: time {int(t)} is not after the previous time {steps[-1]}"
            )
        goal = _as_position(goal_raw, i)
        _check_goal_in_workspace(i, goal)
        steps.append(int(t))
        goals.append(goal)

    return Trajectory(np.asarray(steps, dtype=np.int64), np.asarray(goals, dtype=float))


def _check_goal_in_workspace(step: int, goal: Sequence[float]) -> None:
    x, y, z = goal
    r_xy = math.hypot(x, y)
    if r_xy > robot.GOAL_MAX_XY_RADIUS_M:
        raise InvalidTrajectoryError(
            f"step {step}: goal {list(goal)} is outside the arena "
            f"(xy distance {r_xy:.4f} m > {robot.GOAL_MAX_XY_RADIUS_M:.4f} m)"
        )
    if not robot.GOAL_MIN_HEIGHT_M <= z <= robot.GOAL_MAX_HEIGHT_M:
        raise InvalidTrajectoryError(
            f"step {step}: goal height {z} m is outside "
            f"[{robot.GOAL_MIN_HEIGHT_M}, {robot.GOAL_MAX_HEIGHT_M}] m"
        )


def parse_trajectory_json(text: str) -> Trajectory:
    """Parse and validate a JSON string."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise InvalidTrajectoryError(f"trajectory is not valid JSON: {err}") from None
    return parse_trajectory(data)


def load_trajectory(source: TrajectorySource) -> Trajectory:
    """Load a trajectory from a file, JSON text or Python objects (see ``TrajectorySource``).

    Files and text hold a plain list or ``goal.json``'s ``{"goal": [...]}``; Python
    objects are what the official tools make (``mct.sample_goal()``'s list of
    ``(t, numpy array)``) or a ``Trajectory``. For a string, an existing file path
    wins; anything else must be JSON text.
    """
    if isinstance(source, Trajectory):
        return source
    if not isinstance(source, (str, os.PathLike)):
        return parse_trajectory(source)
    text = os.fspath(source)
    if not isinstance(text, str):
        raise InvalidTrajectoryError(f"trajectory path must be text, got {text!r}")
    path = Path(text)
    if _is_file(path):
        try:
            content = path.read_text()
        except (OSError, UnicodeDecodeError) as err:
            raise InvalidTrajectoryError(f"cannot read trajectory file {path}: {err}") from None
        return parse_trajectory_json(content)
    if not isinstance(source, str) or text.lstrip()[:1] not in ("[", "{", '"'):
        raise InvalidTrajectoryError(
            f"trajectory is neither JSON text nor an existing file: {text!r}"
        )
    return parse_trajectory_json(text)


def _is_file(path: Path) -> bool:
    """``path.is_file()``, False for strings that cannot be paths (too long, NUL)."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


def sample_trajectory(seed: int) -> Trajectory:
    """The official random trajectory generator, seeded."""
    from trifinger_hrl.official import mct

    mct.seed(int(seed))
    return parse_trajectory(mct.sample_goal())


def step_costs(goal_world_m: np.ndarray, cube_pos_world_m: np.ndarray) -> np.ndarray:
    """The official per-step cost of many steps at once: goals and cube positions [m]
    (…, 3) → costs (…); the one implementation of the score.

    ``cost = (‖Δxy‖ / d_xy + |Δz| / d_z) / 2`` with the official ranges
    ``d_xy, d_z`` (``official.COST_RANGE_XY_M``, ``COST_RANGE_Z_M``): the formula of
    ``move_cube.evaluate_state`` at difficulty 3, bit for bit (tested on random states).
    """
    from trifinger_hrl.official import COST_RANGE_XY_M, COST_RANGE_Z_M

    error = np.asarray(goal_world_m) - np.asarray(cube_pos_world_m)
    xy_m = np.sqrt(error[..., 0] * error[..., 0] + error[..., 1] * error[..., 1])
    z_m = np.abs(error[..., 2])
    return (xy_m / COST_RANGE_XY_M + z_m / COST_RANGE_Z_M) / 2


def episode_score(trajectory: Trajectory, cube_pos_world: np.ndarray) -> float:
    """Official score −Σ cost(t) of camera cube positions, shape (T, 3), step t = row t,
    summed in order as the official replay adds."""
    costs = step_costs(trajectory.goals_of_steps(0, len(cube_pos_world)), cube_pos_world)
    return -sum(costs.tolist())


PAPER_REWARD_WEIGHT = 0.001
PAPER_REWARD_SHARPNESS_PER_M2 = 300.0


def paper_reward(goal_world_m: np.ndarray, cube_pos_world_m: np.ndarray) -> float:
    """The seed paper's reward summed over ticks: ``Σ 0.001·exp(−300‖goal − cube‖²)``.

    At most 0.001 per tick (10 for a 10 s goal, 120 for a full episode).
    """
    squared = np.sum((np.asarray(goal_world_m) - np.asarray(cube_pos_world_m)) ** 2, axis=-1)
    return float(PAPER_REWARD_WEIGHT * np.sum(np.exp(-PAPER_REWARD_SHARPNESS_PER_M2 * squared)))


def load_trajectory_set(path: str | Path) -> list[Trajectory]:
    """Read a JSON file holding one trajectory or a list of trajectories."""
    path = Path(path)
    if not path.is_file():
        raise InvalidTrajectoryError(f"trajectory file not found: {path}")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise InvalidTrajectoryError(f"cannot read trajectories from {path}: {err}") from None
    if isinstance(data, dict) or _looks_like_one_trajectory(data):
        return [parse_trajectory(data)]
    if not isinstance(data, list) or not data:
        raise InvalidTrajectoryError(f"{path}: expected a trajectory or a non-empty list of them")
    trajectories = []
    for i, item in enumerate(data):
        try:
            trajectories.append(parse_trajectory(item))
        except InvalidTrajectoryError as err:
            raise InvalidTrajectoryError(f"{path}: trajectory {i}: {err}") from None
    return trajectories


def _looks_like_one_trajectory(data: object) -> bool:
    """``[[t, [x, y, z]], ...]`` rather than ``[[[t, [x, y, z]], ...], ...]``."""
    try:
        first_time = data[0][0]
    except (TypeError, IndexError, KeyError):
        return False
    return _is_number(first_time)
