"""``trifinger-hrl plan-cost``: the cost of a cube that follows its carry plan exactly."""

import numpy as np
import pytest

from trifinger_hrl import robot
from trifinger_hrl.diagnostics.plan_cost import (
    camera_capture_steps,
    camera_seen_plan,
    plan_cost,
    planned_positions_world_m,
)
from trifinger_hrl.skills.carry_plan import CarryTiming
from trifinger_hrl.task import parse_trajectory


def test_the_camera_shows_each_10_hz_frame_90_steps_after_its_capture():
    captured = camera_capture_steps(1000)
    assert (captured[:190] == 0).all()  # the frame of step 0 until the next one arrives
    assert captured[190] == 100 and captured[289] == 100 and captured[290] == 200


def test_the_cube_rests_until_the_carry_then_reaches_each_goal_by_its_switch():
    goal = [0.05, 0.0, 0.08]
    trajectory = parse_trajectory([(0, goal), (3000, [0.0, 0.05, 0.05])])
    positions = planned_positions_world_m(trajectory, CarryTiming(), 0.7, np.arange(5000))
    np.testing.assert_array_equal(positions[:700], np.tile(robot.INITIAL_CUBE_POS_WORLD, (700, 1)))
    np.testing.assert_allclose(positions[2200], goal, atol=1e-12)  # arrived, not yet off
    np.testing.assert_allclose(positions[-1], [0.0, 0.05, 0.05], atol=1e-12)


def test_faster_carries_cost_less_and_a_cube_at_its_goal_costs_nothing():
    slow, fast = (
        plan_cost([0, 1], CarryTiming(peak_accel_mps2=a, peak_speed_mps=v), 0.7)
        for a, v in ((0.5, 0.25), (1.0, 0.35))
    )
    for s, f in zip(slow, fast, strict=True):
        assert f.transit_xy + f.transit_z < s.transit_xy + s.transit_z
        assert s.steady_xy + s.steady_z == pytest.approx(0.0, abs=10.0)  # no tracking error
    still = parse_trajectory([(0, robot.INITIAL_CUBE_POS_WORLD.tolist())])
    seen = camera_seen_plan(still, CarryTiming(), 0.0, 3000)
    np.testing.assert_allclose(seen, np.tile(robot.INITIAL_CUBE_POS_WORLD, (3000, 1)))


def test_along_the_table_the_plan_keeps_its_path_at_rest_height():
    trajectory = parse_trajectory([(0, [0.05, 0.0, 0.08]), (3000, [0.0, 0.05, 0.05])])
    steps = np.arange(0, 5000, 10)
    lifted = planned_positions_world_m(trajectory, CarryTiming(), 0.7, steps)
    table = planned_positions_world_m(trajectory, CarryTiming(), 0.7, steps, on_table=True)
    np.testing.assert_array_equal(table[:, :2], lifted[:, :2])
    assert (table[:, 2] == robot.INITIAL_CUBE_POS_WORLD[2]).all()
    (lifted_cost,), (table_cost,) = (
        plan_cost([3], CarryTiming(), 0.7, on_table=on) for on in (False, True)
    )
    assert table_cost.steady_z > 10 * lifted_cost.steady_z  # the height error stays
    assert table_cost.total > lifted_cost.total


def test_the_command_prints_the_bins_and_refuses_bad_input(capsys):
    from trifinger_hrl.cli import EXIT_BAD_INPUT, main

    assert main(["plan-cost", "--n", "1", "--set", "timing.peak_accel_mps2=1"]) == 0
    out = capsys.readouterr().out
    assert "timing.peak_accel_mps2=1" in out and "| startup | transit xy |" in out
    assert main(["plan-cost", "--n", "1", "--on-table"]) == 0
    assert "along the table" in capsys.readouterr().out
    assert main(["plan-cost", "--n", "0"]) == EXIT_BAD_INPUT
    assert main(["plan-cost", "--carry-start-s", "40"]) == EXIT_BAD_INPUT
    assert main(["plan-cost", "--set", "timing.peak_accel_mps2=-1"]) == EXIT_BAD_INPUT
