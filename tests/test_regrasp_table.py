"""Re-grasp contacts looked up in the shipped table (``regrasp_table``)."""

import numpy as np
import pytest

from trifinger_hrl.planner.config import SettingError
from trifinger_hrl.planner.contact_space import contacts_from_action
from trifinger_hrl.planner.policies import load_policy
from trifinger_hrl.planner.regrasp_table import (
    TABLE_HEIGHT_M,
    RegraspTable,
    RegraspTableError,
    shipped_table,
)
from trifinger_hrl.planner.strong_regrasp import StrongestContacts
from trifinger_hrl.skills.grasp_and_carry import CubeView
from trifinger_hrl.training.regrasp_table import RegraspGrid, build_table, column_capacity_kg


def _toy_table(capacity_kg: np.ndarray) -> RegraspTable:
    """A 2 × 2 × 2 grid around the arena centre with the given (2, 2, 2, K) capacities."""
    count = capacity_kg.shape[-1]
    actions = np.linspace(-0.5, 0.5, count * 6).reshape(count, 6)
    axis = np.array([-0.01, 0.01])
    return RegraspTable(axis, axis, np.array([-0.1, 0.1]), actions, capacity_kg, 0.4)


def _view(x=0.0, y=0.0, yaw=0.0):
    return CubeView(0, np.array([x, y, TABLE_HEIGHT_M]), yaw, np.zeros(3))


def test_the_shipped_table_holds_what_the_search_computes():
    table = shipped_table()
    chooser = StrongestContacts(len(table.candidate_actions), table.friction_coefficient)
    assert np.array_equal(table.candidate_actions, chooser.candidate_actions)
    # a central node and one near the arena's edge, where some candidates are out of reach
    for x_m, y_m, yaw_index in ((0.0, 0.0, 0), (-0.1, 0.08, 7)):
        i, j = int(np.argmin(abs(table.x_m - x_m))), int(np.argmin(abs(table.y_m - y_m)))
        yaw = table.yaw_rad[yaw_index]
        expected = column_capacity_kg(
            table.x_m[i], table.y_m[j], np.array([yaw]), len(chooser.candidate_actions), 0.4
        )[0]
        np.testing.assert_allclose(table.capacity_kg[i, j, yaw_index], expected, atol=2e-4)
        assert expected.max() > 0.1
    assert table.capacity_kg[0, 0].max() == 0.0  # the grid's corner lies outside the arena


def test_a_small_build_matches_the_search_node_by_node():
    grid = RegraspGrid(half_extent_m=0.04, step_m=0.04, yaw_nodes=2, max_radius_m=0.04)
    table = build_table(grid, count=3)
    assert table.capacity_kg.shape == (3, 3, 2, 3)
    chooser = StrongestContacts(3, 0.4)
    for i, j in ((1, 1), (1, 2)):
        for k, yaw in enumerate(table.yaw_rad):
            view = _view(table.x_m[i], table.y_m[j], yaw)
            expected = [
                chooser.capacity_kg(contacts_from_action(a, yaw), view)
                for a in chooser.candidate_actions
            ]
            np.testing.assert_allclose(table.capacity_kg[i, j, k], expected)
    assert not table.capacity_kg[0, 0].any()  # (−0.04, −0.04) is beyond max_radius_m: left at 0


def test_the_lookup_takes_the_candidate_strongest_at_its_weakest_node():
    capacity = np.zeros((2, 2, 2, 3))
    capacity[..., 0] = 0.30
    capacity[1, 1, 1, 0] = 0.0  # strongest, but out of reach at one node
    capacity[..., 1] = 0.15
    capacity[..., 2] = 0.10
    table = _toy_table(capacity)
    assert table.best_candidate(np.zeros(3), 0.0) == 1
    planned = contacts_from_action(np.zeros(6), 0.0)
    chosen = table.choose(planned, _view(0.005, -0.003, 0.05))
    expected = contacts_from_action(table.candidate_actions[1], 0.05)
    np.testing.assert_array_equal(chosen.points_cube_m, expected.points_cube_m)
    # outside the grid, or where no candidate holds anything: the planner's contacts
    assert table.choose(planned, _view(x=0.02)) is planned
    assert _toy_table(np.zeros((2, 2, 2, 3))).choose(planned, _view()) is planned


def test_the_policy_looks_up_its_contacts_only_after_a_drop(trajectory):
    policy = load_policy("heuristic", ("regrasp_table=true",))
    policy.reset(trajectory)
    view = _view(-0.089, 0.079, 0.2)
    planned = contacts_from_action(np.zeros(6), view.yaw_rad)
    assert np.array_equal(policy._choose_contacts(0, view).points_cube_m, planned.points_cube_m)
    policy.skills.drops[0] = 1
    table = shipped_table()
    best = table.best_candidate(view.position_world_m, view.yaw_rad)
    regrasp = policy._choose_contacts(0, view)
    expected = contacts_from_action(table.candidate_actions[best], view.yaw_rad)
    assert np.array_equal(regrasp.points_cube_m, expected.points_cube_m)
    assert not np.array_equal(regrasp.points_cube_m, planned.points_cube_m)
    with pytest.raises(SettingError, match="pick one"):
        load_policy("heuristic", ("regrasp_table=true", "regrasp_candidates=8"))


def test_a_table_file_that_cannot_be_used_is_refused_clearly(tmp_path):
    with pytest.raises(RegraspTableError, match="no re-grasp table"):
        RegraspTable.load(tmp_path / "missing.npz")
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a table")
    with pytest.raises(RegraspTableError, match="not a re-grasp table"):
        RegraspTable.load(garbage)
    table = _toy_table(np.full((2, 2, 2, 3), 0.125))  # exact in float16
    saved = tmp_path / "table.npz"
    table.save(saved)
    assert np.array_equal(RegraspTable.load(saved).capacity_kg, table.capacity_kg)
    with pytest.raises(RegraspTableError, match="shape"):
        RegraspTable(
            table.x_m, table.y_m, table.yaw_rad, table.candidate_actions[:2], table.capacity_kg, 0.4
        )
    broken = table.capacity_kg.copy()
    broken[0, 0, 0, 0] = np.nan
    with pytest.raises(RegraspTableError, match="not finite"):
        RegraspTable(table.x_m, table.y_m, table.yaw_rad, table.candidate_actions, broken, 0.4)


def test_the_check_and_plot_commands(capsys, tmp_path):
    from trifinger_hrl.cli import main

    assert main(["regrasp-table", "check", "--poses", "2", "--seed", "3"]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("2 random poses") and "look-up" in printed
    assert main(["regrasp-table", "check", "--poses", "0"]) == 2
    assert main(["regrasp-table", "plot", "--out", str(tmp_path / "table.png")]) == 0
    assert (tmp_path / "table.png").read_bytes().startswith(b"\x89PNG")
    assert (
        main(["regrasp-table", "check", "--poses", "2", "--table", str(tmp_path / "none.npz")]) == 2
    )
    assert "no re-grasp table" in capsys.readouterr().err
