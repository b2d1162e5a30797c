"""Re-grasps after a drop take the strongest contacts (``regrasp_candidates``)."""

import numpy as np
import pytest

from trifinger_hrl.control.grasp_capacity import contacts_capacity
from trifinger_hrl.control.kinematics import TriFingerKinematics
from trifinger_hrl.planner.config import SettingError
from trifinger_hrl.planner.contact_space import contacts_from_action
from trifinger_hrl.planner.policies import load_policy
from trifinger_hrl.planner.strong_regrasp import StrongestContacts
from trifinger_hrl.skills.grasp_and_carry import CubeView

# a cube on the table near the arena's edge, where the face centres are weak
EDGE = CubeView(0, np.array([-0.089, 0.079, 0.034]), 0.2, np.array([-0.08, 0.09, 0.09]))


def _capacity_kg(contacts, view=EDGE):
    capacity = contacts_capacity(
        TriFingerKinematics(), contacts, view.position_world_m, view.yaw_rad, 0.4
    )
    return capacity.holdable_mass_kg if capacity.reached else 0.0


def test_the_strongest_reachable_contacts_are_chosen():
    chooser = StrongestContacts(12, friction_coefficient=0.4)
    planned = contacts_from_action(np.zeros(6), EDGE.yaw_rad)  # the face centres
    chosen = chooser.choose(planned, EDGE)
    options = [planned] + [contacts_from_action(a, EDGE.yaw_rad) for a in chooser.candidate_actions]
    capacities = [_capacity_kg(c) for c in options]
    assert _capacity_kg(chosen) == max(capacities) > capacities[0]
    assert any(c == 0.0 for c in capacities)  # some candidates are out of reach: never chosen
    # the candidates are fixed: a second chooser makes the same choice
    assert np.array_equal(
        chosen.points_cube_m, StrongestContacts(12, 0.4).choose(planned, EDGE).points_cube_m
    )


def test_the_planner_keeps_its_contacts_until_the_first_drop(trajectory):
    policy = load_policy("heuristic", ("regrasp_candidates=12",))
    policy.reset(trajectory)
    planned = contacts_from_action(np.zeros(6), EDGE.yaw_rad)
    first = policy._choose_contacts(0, EDGE)
    assert np.array_equal(first.points_cube_m, planned.points_cube_m)
    policy.skills.drops[0] = 1
    no_search = policy._choose_contacts(0, EDGE)  # no search ran for this re-grasp
    assert np.array_equal(no_search.points_cube_m, planned.points_cube_m)
    latency_s = policy.config.regrasp_search_latency_s
    policy.search.start(0, planned, EDGE, time_s=-latency_s)  # its answer is due at EDGE.t
    regrasp = policy._choose_contacts(0, EDGE)
    assert _capacity_kg(regrasp) > _capacity_kg(planned)
    default = load_policy("heuristic")
    default.reset(trajectory)
    default.skills.drops[0] = 1
    assert np.array_equal(default._choose_contacts(0, EDGE).points_cube_m, planned.points_cube_m)


def test_a_negative_candidate_count_is_refused():
    with pytest.raises(SettingError, match="regrasp_candidates must be ≥ 0"):
        load_policy("heuristic", ("regrasp_candidates=-1",))
