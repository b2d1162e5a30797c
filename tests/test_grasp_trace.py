"""The grasp trace's tables: carries from phase changes, the turn angle, and what each
goal switch is counted as, on a hand-made trace; the command on a short batch."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cli_helpers import assert_bad_input, cli
from trifinger_hrl.diagnostics.grasp_trace import (
    GraspTrace,
    carries_from_phases,
    moves,
    trace_markdown,
    turned_deg,
)


def test_turned_deg_is_the_rotation_angle_whatever_the_quaternion_sign():
    a = Rotation.from_euler("z", 10, degrees=True).as_quat()
    b = (Rotation.from_euler("x", 60, degrees=True) * Rotation.from_quat(a)).as_quat()
    assert turned_deg(a, a) == pytest.approx(0.0, abs=1e-5)
    assert turned_deg(a, b) == pytest.approx(60.0)
    assert turned_deg(a, -b) == pytest.approx(60.0)


def test_carries_end_at_the_next_phase_and_a_release_is_a_drop():
    changes = [
        (0.0, "approach"),
        (1.4, "grasp"),
        (1.7, "carry"),
        (30.0, "release"),
        (31.0, "approach"),
        (32.4, "grasp"),
        (32.7, "carry"),
    ]
    assert carries_from_phases(changes, 120.0) == ((1.7, 30.0, True), (32.7, 120.0, False))


def _hand_made_trace() -> GraspTrace:
    """One episode, goals switching at 0, 10 and 20 s, carried from 1 s to a drop at
    20.5 s; the cube turns 60° about x at 8 s; the lone finger (2) is out of touch
    from 8.5 s to 9.5 s."""
    every, samples = 5, 25_000 // 5
    time_s = np.arange(samples) * every * 1e-3
    start = Rotation.identity().as_quat()
    turned = Rotation.from_euler("x", 60, degrees=True).as_quat()
    orientation = np.where((time_s >= 8.0)[:, None], turned, start)[:, None, :]
    force = np.ones((samples, 1, 3))
    force[(time_s >= 8.5) & (time_s < 9.5), 0, 2] = 0.0
    lone = np.zeros((samples, 1, 3), dtype=bool)
    lone[:, 0, 2] = True
    goals = np.array([[[0.0, 0.0, 0.05], [0.1, 0.0, 0.05], [0.1, 0.13, 0.08]]])
    return GraspTrace(
        (7,),
        every,
        orientation,
        force,
        lone,
        goals,
        np.array([[0.0, 10.0, 20.0]]),
        (((1.0, 20.5, True),),),
    )


def test_each_goal_switch_gets_its_turn_lone_touch_and_drops():
    first, second = moves(_hand_made_trace())
    assert first.switch_s == 10.0 and second.switch_s == 20.0
    assert first.turned_deg == pytest.approx(60.0) and second.turned_deg == pytest.approx(60.0)
    assert first.lone_out_share == pytest.approx(1.0) and second.lone_out_share == 0.0
    assert (first.drop_in_move, first.drop_before_next) == (False, False)
    assert (second.drop_in_move, second.drop_before_next) == (True, True)
    assert first.length_m == pytest.approx(0.1)
    assert second.goal_radius_m == pytest.approx(np.hypot(0.1, 0.13))
    assert second.from_height_m == pytest.approx(0.05)
    # the lone finger is finger 2, whose base is at 210°: the goals lie at 0° and 52.4°
    assert first.lone_side_deg == pytest.approx(150.0)
    assert second.lone_side_deg == pytest.approx(210.0 - np.degrees(np.arctan2(0.13, 0.1)))


def test_the_tables_count_the_switches():
    text = trace_markdown(_hand_made_trace(), "hand-made")
    assert "1 episodes, 1 drops; 2 goal switches reached while carrying, 0.50 of them" in text
    assert "| 50–180 ° | 2 | 0.50 | 0.50 |" in text
    assert "| 0.5–1 | 1 | 0.00 |" in text  # the first switch: lone out all the time
    assert "| 0–0.01 | 1 | 1.00 |" in text
    further = text.split("goal further out: angle")[1]
    assert "| 120–180 ° | 2 | 0.50 |" in further  # both goals are 0.1 m out or more


@pytest.mark.slow
def test_the_command_writes_its_tables_and_rejects_bad_input(tmp_path):
    out = tmp_path / "trace"
    proc = cli("grasp-trace", "--n", "2", "--steps", "1500", "--no-progress", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "2 episodes" in proc.stdout
    assert (out / "grasp_trace.md").read_text().startswith("# Grasp trace: default")
    with np.load(out / "grasp_trace.npz") as saved:
        assert saved["orientation_xyzw"].shape == (300, 2, 4)
    assert_bad_input(cli("grasp-trace", "--n", "0"), "≥ 1")
    assert_bad_input(cli("grasp-trace", "--policy", "nope"), "unknown policy")
