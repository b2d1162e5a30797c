import json

import numpy as np
import pytest

from trifinger_hrl import official as official_modules
from trifinger_hrl import robot
from trifinger_hrl.official import mct, move_cube
from trifinger_hrl.task import (
    InvalidTrajectoryError,
    episode_score,
    load_trajectory,
    load_trajectory_set,
    parse_trajectory,
    sample_trajectory,
    step_costs,
)

GOOD = [[0, [0.0, 0.0, 0.05]], [30000, [0.05, 0.02, 0.08]], [40000, [-0.04, 0.0, 0.0325]]]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("[[0, [0, 0, 0.05]", "not valid JSON"),
        ("[]", "trajectory is empty"),
        ('{"goal": []}', "trajectory is empty"),
        ('{"trajectory": []}', 'no "goal" entry'),
        ('"hello"', "must be a list"),
        ("[[5, [0, 0, 0.05]]]", "step 0: first time must be 0"),
        (
            "[[0, [0, 0, 0.05]], [10, [0, 0, 0.05]], [10, [0, 0, 0.06]]]",
            "step 2: time 10 is not after",
        ),
        (
            "[[0, [0, 0, 0.05]], [20, [0, 0, 0.05]], [10, [0, 0, 0.06]]]",
            "step 2: time 10 is not after",
        ),
        ("[[0, [0, 0, 0.05]], [10, [0, 0]]]", "step 1: goal must be 3 numbers"),
        ("[[0, [0, 0, 0.05, 1]]]", "step 0: goal must be 3 numbers"),
        ("[[0, [0, 0, 0.05]], [10, [0, NaN, 0.05]]]", "step 1: goal coordinate is not finite"),
        ('[[0, [0, 0, 0.05]], [10, [0, "a", 0.05]]]', "step 1: goal coordinate is not a number"),
        ("[[0, [0, 0, 0.05]], [10, [0, true, 0.05]]]", "step 1: goal coordinate is not a number"),
        ('[[0, [0, 0, 0.05]], ["10", [0, 0, 0.05]]]', "step 1: time is not a number"),
        ("[[0, [0, 0, 0.05]], [10.5, [0, 0, 0.05]]]", "step 1: time must be a whole step index"),
        ("[[0, [0, 0, 0.05]], [10]]", "step 1: expected [t, [x, y, z]]"),
        ("[[0, [0.2, 0, 0.05]]]", "step 0: goal [0.2, 0.0, 0.05] is outside the arena"),
        ("[[0, [0, 0, 0.05]], [10, [0, 0, 0.2]]]", "step 1: goal height 0.2 m is outside"),
        ("[[0, [0, 0, 0.01]]]", "step 0: goal height 0.01 m is outside"),
    ],
)
def test_bad_trajectories_are_rejected_with_step_and_reason(text, expected):
    with pytest.raises(InvalidTrajectoryError) as info:
        load_trajectory(text)
    assert expected in str(info.value)


def test_long_json_text_is_not_taken_for_a_path():
    text = sample_trajectory(0).to_json()
    assert len(text) > 300  # longer than any file name may be
    assert load_trajectory(text).to_official() == sample_trajectory(0).to_official()


def test_missing_file_is_named():
    with pytest.raises(InvalidTrajectoryError, match="neither JSON text nor an existing file"):
        load_trajectory("no/such/file.json")


def test_string_file_and_goal_json_forms_agree(tmp_path, goal_json_file):
    plain = tmp_path / "trajectory.json"
    plain.write_text(json.dumps(GOOD))
    from_text = load_trajectory(json.dumps(GOOD))
    from_file = load_trajectory(plain)
    assert from_text.to_official() == from_file.to_official()
    assert len(load_trajectory(goal_json_file)) == 10


def test_accepted_trajectories_pass_the_official_validation():
    for seed in range(5):
        mct.validate_goal(sample_trajectory(seed).to_official())
    mct.validate_goal(parse_trajectory(GOOD).to_official())


def test_sampling_is_seeded():
    a, b, c = sample_trajectory(3), sample_trajectory(3), sample_trajectory(4)
    assert a.to_official() == b.to_official()
    assert a.to_official() != c.to_official()
    assert a.start_steps.tolist() == [
        0,
        *range(robot.FIRST_GOAL_STEPS, robot.EPISODE_STEPS, robot.GOAL_STEPS),
    ]


def test_active_goal_matches_official(trajectory):
    official = trajectory.to_official()
    for t in [0, 1, 29999, 30000, 30001, 45000, 119999, 200000]:
        np.testing.assert_array_equal(trajectory.active_goal(t), mct.get_active_goal(official, t))
    assert trajectory.next_switch_step(0) == 30000
    assert trajectory.next_switch_step(115000) is None


def test_the_cost_reads_official_ranges_that_still_exist():
    """``official`` is the one place that reads trifinger_simulation's private ranges."""
    assert official_modules.COST_RANGE_XY_M == 2 * move_cube._ARENA_RADIUS == 0.39
    assert official_modules.COST_RANGE_Z_M == move_cube._max_height == 0.1


def test_cost_and_score_equal_the_official_functions_bit_for_bit(trajectory):
    rng = np.random.default_rng(0)
    official = trajectory.to_official()
    steps = rng.integers(0, robot.EPISODE_STEPS, 2000)
    positions = rng.uniform(-0.25, 0.25, (2000, 3))
    goals = np.array([trajectory.active_goal(int(t)) for t in steps])
    expected = [
        mct.evaluate_state(official, int(t), p) for t, p in zip(steps, positions, strict=True)
    ]
    assert step_costs(goals, positions).tolist() == expected
    # over whole arrays of steps, as the loops call it
    np.testing.assert_array_equal(
        step_costs(goals.reshape(40, 50, 3), positions.reshape(40, 50, 3)).ravel(), expected
    )
    cube = rng.uniform([-0.1, -0.1, 0.03], [0.1, 0.1, 0.1], (200, 3))
    score = 0.0
    for t, p in enumerate(cube):  # the official replay's accumulation
        score -= mct.evaluate_state(official, t, p)
    assert episode_score(trajectory, cube) == score
    # difficulty-3 formula, by hand, for one point
    goal = trajectory.active_goal(0)
    p = goal + np.array([0.03, 0.04, -0.01])
    assert step_costs(goal, p) == pytest.approx((0.05 / 0.39 + 0.01 / 0.1) / 2)


def test_goals_of_steps_follow_the_official_active_goal(trajectory):
    official = trajectory.to_official()
    goals = trajectory.goals_of_steps(29_990, 30_010)
    expected = [mct.get_active_goal(official, t) for t in range(29_990, 30_010)]
    np.testing.assert_array_equal(goals, expected)


def test_trajectory_set_file(tmp_path, trajectory):
    many = tmp_path / "many.json"
    many.write_text(json.dumps([GOOD, trajectory.to_official()]))
    assert len(load_trajectory_set(many)) == 2
    one = tmp_path / "one.json"
    one.write_text(json.dumps(GOOD))
    assert len(load_trajectory_set(one)) == 1
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps([GOOD, [[3, [0, 0, 0.05]]]]))
    with pytest.raises(InvalidTrajectoryError, match="trajectory 1: step 0: first time must be 0"):
        load_trajectory_set(bad)


def test_trajectory_arrays_are_read_only(trajectory):
    with pytest.raises(ValueError):
        trajectory.goals_world_m[0, 0] = 1.0
