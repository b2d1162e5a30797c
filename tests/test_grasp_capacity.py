"""The holdable-mass LP: its optimum obeys every constraint, and it moves the right way."""

import json

import numpy as np
import pytest

from trifinger_hrl import robot
from trifinger_hrl.control.grasp_capacity import GRAVITY_MPS2, holdable_mass
from trifinger_hrl.control.grasp_qp import grasp_matrix
from trifinger_hrl.control.kinematics import TriFingerKinematics
from trifinger_hrl.diagnostics.capacity_map import capacity_markdown, capacity_table
from trifinger_hrl.geometry import rot_z
from trifinger_hrl.planner.contact_space import contacts_from_action

CENTER = np.array([0.0, 0.0, 0.065])


@pytest.fixture(scope="module")
def kin():
    return TriFingerKinematics()


def face_centres(center):
    contacts = contacts_from_action(np.zeros(6), 0.0)
    points, outward = contacts.in_world(center, rot_z(0.0))
    return points, -outward


def test_inverse_kinematics_reaches_the_contacts(kin):
    points, inward = face_centres(CENTER)
    targets = points - 0.0095 * inward
    q = kin.inverse(targets)
    np.testing.assert_allclose(kin.tip_positions(q), targets, atol=1e-6)
    assert np.all(q >= robot.JOINT_POS_LOW_RAD) and np.all(q <= robot.JOINT_POS_HIGH_RAD)


def test_the_optimum_holds_the_weight_within_the_cones_and_the_motors(kin):
    points, inward = face_centres(CENTER)
    mu = 0.4
    capacity = holdable_mass(kin, points, inward, CENTER, mu)
    weight_N = capacity.holdable_mass_kg * GRAVITY_MPS2
    assert capacity.tip_pos_error_m < 1e-6
    wrench = grasp_matrix(points, CENTER) @ capacity.forces_world_N.ravel()
    np.testing.assert_allclose(wrench, [0, 0, weight_N, 0, 0, 0], atol=1e-6)
    q = kin.inverse(points - 0.0095 * inward)
    jacobians, gravity = kin.tip_jacobians(q), kin.gravity(q)
    torque = np.einsum("fij,fi->fj", jacobians, capacity.forces_world_N).ravel() + gravity
    assert np.all(np.abs(torque) <= robot.TORQUE_LIMIT_NM + 1e-6)
    assert np.abs(torque).max() == pytest.approx(robot.TORQUE_LIMIT_NM, abs=1e-6)  # a motor binds
    for force, normal in zip(capacity.forces_world_N, inward, strict=True):
        normal_part = force @ normal
        assert normal_part >= -1e-9
        assert np.linalg.norm(force - normal_part * normal) <= np.sqrt(2) * mu * normal_part + 1e-6


def test_less_friction_holds_less_and_the_nominal_cube_is_held_at_the_centre(kin):
    points, inward = face_centres(CENTER)
    masses = [holdable_mass(kin, points, inward, CENTER, mu).holdable_mass_kg for mu in (0.5, 0.25)]
    assert masses[0] > masses[1]
    assert masses[0] > robot.CUBE_MASS_KG  # the nominal cube can be lifted at all


def test_the_table_reports_every_friction_and_height():
    rows = capacity_table(search=0)
    assert len(rows) == 9
    for row in rows:
        assert 0 < row.reachable <= row.positions
        assert row.min_g <= row.median_g <= row.max_g
        assert all(0.0 <= f <= 1.0 for f in row.holdable_fraction)
        assert list(row.holdable_fraction) == sorted(row.holdable_fraction, reverse=True)
    assert "| tip–cube μ |" in capacity_markdown(rows)


def _report(tmp_path, dynamics: str, segments: list[tuple[tuple, int]]):
    episode = {
        "seed": 3,
        "segments": [
            {"goal_index": k, "goal_world_m": list(goal), "drops": drops}
            for k, (goal, drops) in enumerate(segments)
        ],
    }
    path = tmp_path / f"{dynamics}.json"
    path.write_text(json.dumps({"dynamics": dynamics, "episodes": [episode]}))
    return path


def test_segment_margins_are_the_capacity_at_each_goal_over_the_episodes_cube(tmp_path, kin):
    from trifinger_hrl.diagnostics.segment_margin import margin_table, segment_margins
    from trifinger_hrl.evaluation.dynamics import episode_dynamics

    centre, edge = (0.0, 0.0, 0.065), (0.0, 0.15, 0.0335)
    unreachable = (0.0, -0.25, 0.05)  # outside the arena: the tips cannot get there
    path = _report(tmp_path, "perturbed", [(centre, 0), (edge, 2), (unreachable, 1)])
    margins = segment_margins(path)
    draw = episode_dynamics("perturbed", 3)
    mu = draw.cube_friction * draw.tip_friction
    contacts = contacts_from_action(np.zeros(6), 0.0)
    for m, goal in zip(margins[:2], (centre, edge), strict=True):
        points, outward = contacts.in_world(np.array(goal), rot_z(0.0))
        expected = holdable_mass(kin, points, -outward, np.array(goal), mu).holdable_mass_kg
        assert m.margin == pytest.approx(expected / draw.cube_mass_kg)
        assert m.tip_cube_mu == pytest.approx(mu)
    assert margins[2].margin == 0.0  # not reached: no grip at all
    assert margins[0].margin > margins[1].margin  # the edge right above the table is weaker
    table = margin_table(margins, "t")
    assert "| 0 – 1 | 1 | 1 | 1.00 |" in table and "| all | 3 | 3 | 1.00 |" in table
    nominal = segment_margins(_report(tmp_path, "nominal", [(centre, 0)]))[0]
    assert nominal.cube_mass_kg == robot.CUBE_MASS_KG and nominal.tip_cube_mu == 0.5


def test_segment_margins_refuse_a_report_without_segments(tmp_path):
    from trifinger_hrl.diagnostics.segment_margin import MarginReportError, segment_margins

    old = tmp_path / "old.json"
    old.write_text(json.dumps({"dynamics": "nominal", "episodes": [{"seed": 0}]}))
    with pytest.raises(MarginReportError, match="no goal segments"):
        segment_margins(old)
    with pytest.raises(MarginReportError, match="not an evaluation report"):
        segment_margins(tmp_path / "missing.json")
