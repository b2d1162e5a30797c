"""Parity with ``trifinger_simulation``'s own trajectory validator, on Python objects.

The official cases are those of trifinger_simulation's
``tests/test_tasks_move_cube_on_trajectory.py`` (``test_validate_trajectory``,
``test_json_numpy``, ``good_goal.json``, ``bad_goal.json``), which are not installed
with the package, rebuilt here. The rest are the forms the official tools produce
(``mct.sample_goal()`` gives ``(int, np.ndarray)`` pairs), numpy scalar types, and the
edges of the goal space. Every case goes straight (no JSON) through ``load_trajectory``
and ``policy.reset`` of every known policy, and must get the official verdict: the
project accepts what ``mct.validate_goal`` accepts and rejects what it rejects.

The project's goal space is the validator's own (``test_goal_space_is_the_official_one``),
so no accepted official case is left out for lying outside the arena. The project is
stricter only where the validator lets nonsense through; those cases are in
``STRICTER`` with the reason, and must fail with the one-line error.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from trifinger_hrl import known_policies, load_policy, robot
from trifinger_hrl.official import mct
from trifinger_hrl.task import InvalidTrajectoryError, load_trajectory, load_trajectory_set

MAX_R = mct.move_cube._max_cube_com_distance_to_center
MIN_Z = mct.move_cube._min_height
MAX_Z = mct.move_cube._max_height

# trifinger_simulation's test_validate_trajectory "good" trajectory.
OFFICIAL_GOOD = [
    (0, (0, 0, 0.05)),
    (100, (0.1, 0, 0.1)),
    (200, (0.02, 0.02, 0.05)),
    (300, (0.04, 0.01, 0.07)),
]

# name -> trajectory as Python objects; the expected verdict is mct.validate_goal's.
CASES: dict[str, object] = {
    # --- trifinger_simulation's test_validate_trajectory, in order
    "official good": OFFICIAL_GOOD,
    "official first t != 0": [(1, (0, 0, 0.05)), *OFFICIAL_GOOD[1:]],
    "official two goals at the same step": [
        (0, (0, 0, 0.05)),
        (100, (0.1, 0, 0.1)),
        (100, (0.02, 0.02, 0.05)),
        (300, (0.04, 0.01, 0.07)),
    ],
    "official bad order": [
        (0, (0, 0, 0.05)),
        (200, (0.02, 0.02, 0.05)),
        (100, (0.1, 0, 0.1)),
        (300, (0.04, 0.01, 0.07)),
    ],
    "official empty": [],
    "official two coordinates": [(0, (0, 0)), (100, (0.1, 0, 0.1))],
    "official z = 0": [(0, (0, 0, 0)), (100, (0.1, 0, 0.1))],
    "official x = 1": [(0, (0, 0, 0.05)), (100, (1, 0, 0.1))],
    # --- test_json_numpy's trajectory, and good_goal.json / bad_goal.json as dicts
    "official numpy positions": [(t, np.array(g)) for t, g in OFFICIAL_GOOD],
    "official good_goal.json": {"goal": [[t, list(g)] for t, g in OFFICIAL_GOOD]},
    "official bad_goal.json": {"the_goal_below_has_bad_format": 42, "goal": [[0, 0, 0.05]]},
    # --- what the official tools produce, and numpy scalar types
    "sample_goal form": [(0, np.array([-0.056, 0.067, 0.056])), (30000, np.zeros(3) + 0.05)],
    "tuple of tuples": tuple((t, tuple(g)) for t, g in OFFICIAL_GOOD),
    "list of lists": [[t, list(g)] for t, g in OFFICIAL_GOOD],
    "numpy int64 times": [(np.int64(t), g) for t, g in OFFICIAL_GOOD],
    "numpy int32 and uint16 times": [(np.int32(0), (0, 0, 0.05)), (np.uint16(7), (0, 0, 0.06))],
    "numpy float32 positions": [
        (t, np.array(g, dtype=np.float32)) for t, g in OFFICIAL_GOOD if t != 100
    ],
    "numpy scalar coordinates": [(0, [np.float64(0.01), np.float32(0.0), np.int64(0) + 0.05])],
    "numpy integer coordinates": [(0, (0, 0, 0.05)), (10, np.array([0, 0, 0]))],
    "whole float time": [(0, (0, 0, 0.05)), (100.0, (0, 0, 0.06))],
    "negative zero time": [(-0.0, (0, 0, 0.05))],
    # --- edges of the goal space
    "on the arena edge": [(0, (MAX_R, 0, 0.05)), (1, (0, -MAX_R, 0.05))],
    "just outside the arena edge": [(0, (np.nextafter(MAX_R, 1), 0, 0.05))],
    "lowest and highest goal": [(0, (0, 0, MIN_Z)), (1, (0, 0, MAX_Z))],
    "just too low": [(0, (0, 0, np.nextafter(MIN_Z, 0)))],
    "just too high": [(0, (0, 0, np.nextafter(MAX_Z, 1)))],
    "infinite coordinate": [(0, (0, 0, 0.05)), (1, np.array([0, 0, np.inf]))],
    # --- malformed objects the validator refuses too
    "three-item step": [(0, (0, 0, 0.05), 1)],
    "no position": [(0, (0, 0, 0.05)), (10, None)],
    "position is a string": [(0, "abc")],
    "string coordinates": [(0, ("a", "b", "c"))],
    "four coordinates": [(0, np.array([0, 0, 0.05, 1]))],
    "column-vector position": [(0, np.array([[0], [0], [0.05]]))],
    "one-row position": [(0, np.array([[0, 0, 0.05]]))],
    "string time": [(0, (0, 0, 0.05)), ("10", (0, 0, 0.05))],
    "bool coordinates out of the arena": [(0, (True, False, 0.05))],
}

# Accepted by mct.validate_goal, rejected here on purpose: name -> (trajectory, reason).
STRICTER: dict[str, tuple[object, str]] = {
    "NaN coordinate": (
        [(0, (0, np.nan, 0.05))],
        "every comparison with NaN is False, so the validator passes it; the cost is NaN",
    ),
    "NaN time": (
        [(0, (0, 0, 0.05)), (np.nan, (0, 0, 0.05))],
        "NaN <= previous t is False; a goal must start at a step",
    ),
    "fractional time": (
        [(0, (0, 0, 0.05)), (1.5, (0, 0, 0.05))],
        "steps are whole ticks (the official type is int); no tick 1.5 exists",
    ),
    "float32 on the top edge": (
        [(0, np.array([0, 0, 0.1], dtype=np.float32))],
        "float32(0.1) is 0.1000000015 m; the validator compares it in float32 and passes"
        " it, yet refuses the same trajectory once written by its own trajectory_to_json",
    ),
    "bool coordinate": (
        [(0, (0, False, 0.05))],
        "a bool is not a coordinate (JSON true is a typo, not 1 m)",
    ),
    "bool time": (
        [(np.False_, (0, 0, 0.05))],
        "a bool is not a step index",
    ),
}


def official_accepts(trajectory: object) -> bool:
    """``mct.validate_goal``'s verdict (on the ``"goal"`` entry for a ``goal.json`` dict)."""
    data = trajectory["goal"] if isinstance(trajectory, dict) else trajectory
    try:
        mct.validate_goal(data)
    except Exception:  # ValueError, InvalidGoalError, TypeError, ...: any refusal
        return False
    return True


@pytest.fixture(scope="module")
def policies():
    """One of every known policy (the shipped SAC planners load in about 1 s each)."""
    return {name: load_policy(name) for name in known_policies()}


def project_accepts(trajectory: object, policies) -> bool:
    """The project's verdict, the same through ``load_trajectory`` and every ``reset``."""
    try:
        loaded = load_trajectory(trajectory)
    except InvalidTrajectoryError as err:
        assert "\n" not in str(err)
        for policy in policies.values():
            with pytest.raises(InvalidTrajectoryError, match=f"^{re.escape(str(err))}$"):
                policy.reset(trajectory)
        return False
    for policy in policies.values():
        policy.reset(trajectory)
        assert policy.trajectory.to_official() == loaded.to_official()
    return True


def test_goal_space_is_the_official_one():
    assert robot.GOAL_MAX_XY_RADIUS_M == MAX_R
    assert robot.GOAL_MIN_HEIGHT_M == MIN_Z
    assert robot.GOAL_MAX_HEIGHT_M == MAX_Z


@pytest.mark.parametrize("name", list(CASES))
def test_project_agrees_with_the_official_validator(name, policies):
    trajectory = CASES[name]
    assert project_accepts(trajectory, policies) == official_accepts(trajectory)


def test_official_good_cases_keep_their_values():
    for name in ["official good", "official numpy positions", "numpy float32 positions"]:
        trajectory = CASES[name]
        loaded = load_trajectory(trajectory)
        assert loaded.start_steps.tolist() == [t for t, _ in trajectory]
        expected = np.array([np.asarray(g, dtype=float) for _, g in trajectory])
        np.testing.assert_array_equal(loaded.goals_world_m, expected)


@pytest.mark.parametrize("name", list(STRICTER))
def test_project_is_stricter_only_on_nonsense(name, policies):
    trajectory, _reason = STRICTER[name]
    assert official_accepts(trajectory)
    with pytest.raises(InvalidTrajectoryError, match=r"^step \d+: [^\n]+$"):
        load_trajectory(trajectory)
    assert not project_accepts(trajectory, policies)


def test_sampled_trajectories_are_accepted_as_python_objects(policies):
    mct.seed(0)
    for _ in range(42):  # as many as trifinger_simulation's test_validate_sampling
        trajectory = mct.sample_goal()
        assert isinstance(trajectory[0][1], np.ndarray)
        assert official_accepts(trajectory)
        assert project_accepts(trajectory, policies)
        loaded = load_trajectory(trajectory)
        mct.validate_goal(loaded.to_official())
        assert loaded.to_official() == [(t, g.tolist()) for t, g in trajectory]


def test_sample_goal_resets_every_known_policy(policies):
    """The issue's three lines, for every policy name."""
    assert {"heuristic", "sac", "sac-nodr", "sac-mujoco", "default"} <= set(policies)
    mct.seed(16)
    for policy in policies.values():
        policy.reset(mct.sample_goal())
        assert len(policy.trajectory) == 10


def test_official_json_text_and_files_agree_with_the_objects(tmp_path):
    mct.seed(1)
    trajectories = [mct.sample_goal() for _ in range(3)]
    expected = [load_trajectory(t).to_official() for t in trajectories]

    text = mct.trajectory_to_json(trajectories[0])
    assert load_trajectory(text).to_official() == expected[0]
    plain = tmp_path / "trajectory.json"
    plain.write_text(text)
    assert load_trajectory(plain).to_official() == expected[0]
    assert load_trajectory(str(plain)).to_official() == expected[0]

    goal_json = tmp_path / "goal.json"
    goal_json.write_text(json.dumps({"goal": trajectories[0]}, cls=mct.NumpyEncoder))
    assert load_trajectory(goal_json).to_official() == expected[0]
    assert load_trajectory(mct.json_goal_from_config(goal_json)).to_official() == expected[0]

    many = tmp_path / "many.json"
    many.write_text(mct.trajectory_to_json(trajectories))
    assert [t.to_official() for t in load_trajectory_set(many)] == expected


def test_a_loaded_trajectory_passes_through():
    loaded = load_trajectory(OFFICIAL_GOOD)
    assert load_trajectory(loaded) is loaded
