"""A slow re-grasp search beside the tick: a late answer leaves the planner's contacts in
place, a simulated answer counts only after its declared latency, and an answer for
another pose is dropped."""

import time

import numpy as np
import pytest

from trifinger_hrl.planner.contact_space import contacts_from_action
from trifinger_hrl.planner.deferred_search import (
    MAX_MOVE_M,
    DeferredSearch,
    SimulatedLatency,
    WorkerProcess,
)
from trifinger_hrl.skills.grasp_and_carry import CubeView

PLANNED = contacts_from_action(np.zeros(6), 0.0)
STRONGEST = contacts_from_action(np.full(6, 0.5), 0.0)


def view(x_m=0.0, yaw_rad=0.0, t=0):
    return CubeView(t, np.array([x_m, 0.0, 0.0325]), yaw_rad, np.zeros(3))


def strongest(planned, view):
    return STRONGEST


def slow_search(planned, view):
    time.sleep(0.5)
    return STRONGEST


def failing_search(planned, view):
    raise RuntimeError("the linear programme failed")


def make_slow():
    return slow_search


def make_failing():
    return failing_search


def test_a_simulated_answer_counts_only_after_its_declared_latency():
    search = DeferredSearch(SimulatedLatency(strongest, latency_s=0.5), n=2)
    search.start(1, PLANNED, view(), time_s=10.0)
    assert search.take(0, view(), 11.0) is None  # another episode: nothing pending
    assert search.take(1, view(), 10.4) is None  # too early: the planner's contacts
    assert search.take(1, view(), 11.0) is None  # a take spends the search
    search.start(1, PLANNED, view(), time_s=10.0)
    assert search.take(1, view(), 10.5) is STRONGEST
    assert search.started.tolist() == [0, 2] and search.taken.tolist() == [0, 1]
    assert search.late.tolist() == [0, 1]  # the take at 10.4 s
    with pytest.raises(ValueError, match="latency_s"):
        SimulatedLatency(strongest, latency_s=-1.0)


def test_an_answer_for_another_pose_is_dropped():
    search = DeferredSearch(SimulatedLatency(strongest, latency_s=0.0))
    for now in (view(x_m=1.5 * MAX_MOVE_M), view(yaw_rad=0.3), view(yaw_rad=-1.5)):
        search.start(0, PLANNED, view(yaw_rad=0.0), 0.0)
        assert search.take(0, now, 1.0) is None
    search.start(0, PLANNED, view(), 0.0)
    assert search.take(0, view(x_m=0.5 * MAX_MOVE_M, yaw_rad=0.1), 1.0) is STRONGEST
    assert search.moved[0] == 3 and search.late[0] == 0


def test_a_worker_that_answers_late_leaves_the_planners_contacts_and_never_blocks():
    search = DeferredSearch(WorkerProcess(make_slow))
    try:
        start = time.perf_counter()
        search.start(0, PLANNED, view(), 0.0)
        assert search.take(0, view(), 0.001) is None  # the search still runs
        assert time.perf_counter() - start < 0.25  # neither call waited for it
        search.start(0, PLANNED, view(), 0.0)
        deadline = time.monotonic() + 30.0
        while not search._pending[0].future.done() and time.monotonic() < deadline:
            time.sleep(0.05)
        answer = search.take(0, view(), 1.0)  # the worker's copy of STRONGEST
        assert answer is not None and answer.faces == STRONGEST.faces
        np.testing.assert_array_equal(answer.points_cube_m, STRONGEST.points_cube_m)
    finally:
        search.close()


def test_a_worker_whose_search_fails_gives_no_answer():
    search = DeferredSearch(WorkerProcess(make_failing))
    try:
        search.start(0, PLANNED, view(), 0.0)
        future = search._pending[0].future
        deadline = time.monotonic() + 30.0
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert future.done() and search.take(0, view(), 1.0) is None
    finally:
        search.close()


def test_the_policy_takes_the_search_only_once_its_latency_has_passed():
    from trifinger_hrl import robot
    from trifinger_hrl.planner.learned import ContactPlannerPolicy
    from trifinger_hrl.platform.arrays import CameraFrames
    from trifinger_hrl.skills.grasp_and_carry import SkillConfig
    from trifinger_hrl.task import sample_trajectory

    config = SkillConfig(regrasp_candidates=8, regrasp_search_latency_s=0.46)
    policy = ContactPlannerPolicy(None, config)
    policy.reset(sample_trajectory(0))
    camera = CameraFrames(np.array([[0.12, 0.05, 0.0325]]), np.array([[0.0, 0.0, 0.0, 1.0]]),
                          np.zeros(1), np.ones(1))  # fmt: skip
    # the cube near the arena's edge, where the planned contacts are out of reach
    planned = contacts_from_action(np.zeros(6), 0.0)
    searched = policy.search.clock.search(
        planned, CubeView(0, camera.position_m[0], 0.0, np.zeros(3))
    )
    assert not np.array_equal(searched.points_cube_m, planned.points_cube_m)  # it finds better

    def chosen(t):
        """The re-grasp's contacts when the approach begins at tick ``t``, after a drop
        seen on tick 1 000 (its search starts on the next)."""
        policy.skills.drops[0] = 1
        policy._search_due[0] = True
        policy._start_searches(1_001, camera)
        cube = CubeView(t, camera.position_m[0].copy(), 0.0, np.zeros(3))
        return policy._choose_contacts(0, cube)

    late = chosen(1_001 + int(0.45 / robot.CONTROL_DT_S))
    np.testing.assert_array_equal(late.points_cube_m, planned.points_cube_m)
    in_time = chosen(1_001 + int(0.46 / robot.CONTROL_DT_S))
    np.testing.assert_array_equal(in_time.points_cube_m, searched.points_cube_m)
    assert policy.search.started[0] == 2 and policy.search.taken[0] == 1
    # before any drop, the planner's contacts, and no search runs
    policy.skills.drops[0] = 0
    first = policy._choose_contacts(0, CubeView(0, camera.position_m[0], 0.0, np.zeros(3)))
    np.testing.assert_array_equal(first.points_cube_m, planned.points_cube_m)


def test_the_search_follows_the_cube_until_it_rests():
    search = DeferredSearch(SimulatedLatency(strongest, latency_s=0.5), n=2)
    search.follow(0, PLANNED, view(), 0.0)  # nothing pending: nothing starts
    assert not search.pending.any() and search.restarted[0] == 0
    search.start(0, PLANNED, view(), time_s=10.0)
    search.follow(0, PLANNED, view(x_m=0.5 * MAX_MOVE_M), 10.1)  # near: the same search
    assert search.restarted[0] == 0
    search.follow(0, PLANNED, view(x_m=1.5 * MAX_MOVE_M), 10.2)  # it rolled: search again
    assert search.restarted[0] == 1 and search.pending.tolist() == [True, False]
    assert search.take(0, view(x_m=1.5 * MAX_MOVE_M), 10.6) is None  # 0.5 s from 10.2 s
    assert not search.pending[0] and search.late[0] == 1
    search.start(0, PLANNED, view(), time_s=10.0)
    search.follow(0, PLANNED, view(yaw_rad=0.3), 10.1)
    assert search.take(0, view(yaw_rad=0.3), 10.6) is STRONGEST  # for the pose it rests at
    assert search.moved[0] == 0 and search.taken[0] == 1


def test_the_policy_follows_only_confident_finite_frames():
    from trifinger_hrl.planner.learned import ContactPlannerPolicy
    from trifinger_hrl.platform.arrays import CameraFrames
    from trifinger_hrl.skills.grasp_and_carry import SkillConfig
    from trifinger_hrl.task import sample_trajectory

    policy = ContactPlannerPolicy(None, SkillConfig(regrasp_candidates=4))
    policy.reset(sample_trajectory(0))
    quat = np.array([[0.0, 0.0, 0.0, 1.0]])

    def frame(x_m, captured_s, confidence=1.0):
        return CameraFrames(
            np.array([[x_m, 0.0, 0.0325]]), quat, np.full(1, captured_s), np.full(1, confidence)
        )

    policy._search_due[0] = True
    policy._start_searches(1_000, frame(0.0, 0.9))
    policy._follow_searches(1_001, frame(0.1, 1.0, confidence=0.2))  # unsure: not followed
    policy._follow_searches(1_101, frame(np.nan, 1.1))  # lost: not followed
    assert policy.search.restarted[0] == 0
    policy._follow_searches(1_201, frame(0.05, 1.2))
    policy._follow_searches(1_202, frame(0.05, 1.2))  # the same frame: nothing new
    assert policy.search.restarted[0] == 1
    np.testing.assert_allclose(policy.search._pending[0].view.position_world_m[0], 0.05)
