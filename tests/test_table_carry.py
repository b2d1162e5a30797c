"""A cube the motors cannot lift: after the short carries, carried along the table."""

import dataclasses

import numpy as np
import pytest

import trifinger_hrl
from trifinger_hrl import robot
from trifinger_hrl.control.finger_chain import ClosedFormKinematics
from trifinger_hrl.platform.mujoco_batch import BatchedMujocoPlatform
from trifinger_hrl.platform.randomized import NOMINAL
from trifinger_hrl.platform.safety import SIMULATION_SAFETY
from trifinger_hrl.runtime.batch import BatchLoop
from trifinger_hrl.task import sample_trajectory

STEPS = 40_000  # the first goal until 30 s, then the second: the cube must move
REST_Z_M = 0.5 * robot.CUBE_WIDTH_M


def run(settings, kinematics):
    """``heuristic`` on trajectory 5 with a 169 g cube at friction ×0.5 (tip–cube μ 0.25,
    beyond the motors' static capacity everywhere): the skills, the camera's cube
    positions and active goals of the last 4 s, and ``on_table`` at every tick."""
    nominal = NOMINAL.sample(np.random.default_rng(0))
    sample = dataclasses.replace(
        nominal, cube_mass_kg=1.8 * robot.CUBE_MASS_KG, cube_friction=0.5 * nominal.cube_friction
    )
    policy = trifinger_hrl.load_policy("heuristic", settings, n=1, kinematics=kinematics)
    trajectory = sample_trajectory(5)
    seen, goals, on_table = [], [], []

    def on_tick(tick):
        on_table.append(bool(policy.skills.on_table[0]))
        if tick.t >= STEPS - 4_000:
            seen.append(tick.camera.position_m[0].copy())
            goals.append(trajectory.goals_world_m[trajectory.goal_index(tick.t)])

    loop = BatchLoop(
        policy,
        [trajectory],
        BatchedMujocoPlatform([sample]),
        STEPS,
        safety_config=SIMULATION_SAFETY,
        on_tick=on_tick,
    )
    loop.run()
    return policy.skills, np.array(seen), np.array(goals), np.array(on_table)


@pytest.fixture(scope="module")
def kinematics():
    return ClosedFormKinematics()


def test_a_cube_that_cannot_be_lifted_is_carried_along_the_table(kinematics):
    lifting, lifted_seen, lifted_goals, _ = run(("table_after_short_carries=0",), kinematics)
    skills, seen, goals, on_table = run(("table_after_short_carries=2",), kinematics)
    assert not lifting.on_table[0] and lifting.drops[0] >= 10  # it tries again and again
    assert skills.drops[0] <= lifting.drops[0] / 2
    # on the table before the goal switch at 30 s, a lift tried at it, the table again
    assert on_table[29_000] and not on_table[30_000] and on_table[-1]
    # under the second goal: its height at rest, its xy close to the goal's
    assert np.abs(seen[:, 2] - REST_Z_M).max() < 0.005
    xy_error_m = np.median(np.linalg.norm(seen[:, :2] - goals[:, :2], axis=1))
    lifted_xy_error_m = np.median(np.linalg.norm(lifted_seen[:, :2] - lifted_goals[:, :2], axis=1))
    assert xy_error_m < 0.005 and xy_error_m < 0.5 * lifted_xy_error_m


def test_long_carries_between_drops_keep_the_lift_and_a_goal_switch_lifts_again():
    """Only carries in a row that each end within ``short_carry_s`` count; the table
    lasts until the next goal switch, and one short carry after it returns to it."""
    skills = trifinger_hrl.load_policy("heuristic", ["table_after_short_carries=2"]).skills
    trajectory = sample_trajectory(5)  # switches at 30 s, 40 s, …
    skills.reset(trajectory)
    tips = np.zeros((3, 3))

    def short_carry(carry_start_s, drop_s):
        skills.phase_start_s[0] = carry_start_s
        skills._start_release(0, drop_s, tips)

    for carry_start_s, drop_s in [(1.0, 2.0), (5.0, 9.0), (10.0, 11.0)]:
        short_carry(carry_start_s, drop_s)
    assert not skills.on_table[0]  # 1 s, then 4 s (resets the count), then 1 s
    short_carry(12.0, 13.5)
    assert skills.on_table[0] and skills._table_until_s[0] == 30.0
    skills._lift_again(29.9, REST_Z_M)
    assert skills.on_table[0]
    skills._lift_again(30.0, REST_Z_M)
    assert not skills.on_table[0]
    short_carry(31.0, 32.0)
    assert skills.on_table[0] and skills._table_until_s[0] == 40.0
