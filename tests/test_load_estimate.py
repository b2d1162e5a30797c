"""The carried mass felt from the joint torques: on synthetic torques of a known mass,
in a closed MuJoCo loop with the nominal and a heavy cube, and past bad rows."""

import dataclasses

import numpy as np
import pytest

import trifinger_hrl
from test_identify_cube import held_log
from trifinger_hrl import robot
from trifinger_hrl.control.finger_chain import ClosedFormKinematics
from trifinger_hrl.control.load_estimate import GRAVITY_MPS2, CarriedMassEstimator
from trifinger_hrl.platform.arrays import RobotObservations
from trifinger_hrl.platform.mujoco_batch import BatchedMujocoPlatform
from trifinger_hrl.platform.randomized import NOMINAL
from trifinger_hrl.platform.safety import SIMULATION_SAFETY
from trifinger_hrl.runtime.batch import BatchLoop
from trifinger_hrl.skills.grasp_and_carry import CARRY
from trifinger_hrl.task import sample_trajectory

QP_TICKS = 10  # these tests feed a sample every 10 ms (the skills: SkillConfig.qp_period_ticks)


def still_log(**kwargs):
    """``held_log`` with the arm still throughout (every sample counts)."""
    log = held_log(**kwargs)
    log["robot_velocity"][:] = 0.0
    return log


@pytest.fixture(scope="module")
def kinematics():
    return ClosedFormKinematics()


def feed(estimator, logs, kinematics, accel_z_mps2=0.0, every=QP_TICKS):
    """Feed ``logs`` (one ``held_log`` per episode, same length) every ``every`` ticks."""
    n = len(logs)
    for k in range(0, len(logs[0]["t"]), every):
        q = np.array([log["robot_position"][k] for log in logs])
        _, jacobians = kinematics.tips_and_jacobians(q)
        estimator.update(
            np.arange(n),
            jacobians,
            np.array([log["robot_velocity"][k] for log in logs]),
            np.array([log["robot_torque"][k] for log in logs]),
            kinematics.gravity(q),
            np.array([log["object_position"][k, 2] for log in logs]),
            np.full(n, accel_z_mps2),
        )


@pytest.mark.parametrize("accel_z_mps2", [0.0, 0.5])
def test_a_known_mass_is_recovered_by_each_row(kinematics, accel_z_mps2):
    """94 g and 169 g side by side; with a vertical acceleration the tips carry more."""
    masses_kg = np.array([0.094, 0.169])
    lift = (GRAVITY_MPS2 + accel_z_mps2) / GRAVITY_MPS2  # m (g₀ + a_z) = m' g₀
    logs = [held_log(m * lift, n_steps=6_000, seed=s) for s, m in enumerate(masses_kg)]
    estimator = CarriedMassEstimator(2, QP_TICKS * robot.CONTROL_DT_S)
    feed(estimator, logs, kinematics, accel_z_mps2)
    np.testing.assert_allclose(estimator.mass_kg, masses_kg, rtol=0.05)
    # the arm's slow moves (500 of every 4 000 ticks) are partly too fast to count
    assert 500 < estimator.samples[0] < 600
    alone = CarriedMassEstimator(1, QP_TICKS * robot.CONTROL_DT_S)
    feed(alone, logs[1:], kinematics, accel_z_mps2)
    assert alone.mass_kg[0] == estimator.mass_kg[1]  # N = 1 is a row of the batch


def test_no_estimate_before_enough_samples_nor_after_a_reset(kinematics):
    estimator = CarriedMassEstimator(1, QP_TICKS * robot.CONTROL_DT_S)
    feed(estimator, [still_log(n_steps=190)], kinematics)
    assert estimator.samples[0] == 19 and np.isnan(estimator.mass_kg[0])
    feed(estimator, [still_log(n_steps=10)], kinematics)
    assert estimator.mass_kg[0] == pytest.approx(0.094, rel=0.05)
    estimator.reset(0)
    assert estimator.samples[0] == 0 and np.isnan(estimator.mass_kg[0])


def test_bad_rows_are_skipped_not_propagated(kinematics):
    """NaN torques or joints, a cube on the table, a singular finger: no sample, no error."""
    logs = [still_log(n_steps=2_000, seed=s) for s in range(3)]
    logs[1]["robot_torque"][500:700, 4] = np.nan
    logs[2]["robot_position"][500:700] = np.nan
    estimator = CarriedMassEstimator(3, QP_TICKS * robot.CONTROL_DT_S)
    feed(estimator, logs, kinematics)
    assert estimator.samples.tolist() == [200, 180, 180]
    np.testing.assert_allclose(estimator.mass_kg, 0.094, rtol=0.03)
    before = estimator.mass_kg.copy()
    q = np.tile(robot.JOINT_POS_DEFAULT_RAD, (3, 1))
    torque = np.zeros((3, robot.N_JOINTS))
    lifted = np.full(3, 0.08)
    estimator.update(  # one row on the table, the others at a singular Jacobian
        np.arange(3),
        np.zeros((3, 3, 3, 3)),
        q * 0,
        torque,
        torque,
        lifted - [0.05, 0, 0],
        0 * q[:, 0],
    )
    np.testing.assert_array_equal(estimator.mass_kg, before)


def test_the_carry_feels_the_nominal_and_a_heavy_cube(kinematics):
    """Closed loop: the heuristic skills carry a 94 g and a 169 g cube (MuJoCo, trajectory
    seed 5); the estimate is there a few tenths of a second after the lift, within 15 %."""
    nominal = NOMINAL.sample(np.random.default_rng(0))
    masses_kg = robot.CUBE_MASS_KG * np.array([1.0, 1.8])
    samples = [dataclasses.replace(nominal, cube_mass_kg=m) for m in masses_kg]
    policy = trifinger_hrl.load_policy("heuristic", n=2, kinematics=kinematics)
    skills = policy.skills
    known_t = np.full(2, -1)
    lifted_t = np.full(2, -1)
    last = []

    def on_tick(tick):
        last[:] = [tick]
        lifted = (lifted_t < 0) & (tick.camera.position_m[:, 2] > 0.5 * robot.CUBE_WIDTH_M + 0.005)
        lifted_t[lifted] = tick.t
        known = (known_t < 0) & np.isfinite(skills.carried_mass_kg)
        known_t[known] = tick.t

    loop = BatchLoop(
        policy,
        [sample_trajectory(5)] * 2,
        BatchedMujocoPlatform(samples),
        3_000,
        safety_config=SIMULATION_SAFETY,
        on_tick=on_tick,
    )
    loop.run()
    assert skills.phase.tolist() == [CARRY, CARRY] and skills.drops.tolist() == [0, 0]
    assert (known_t > lifted_t).all() and (known_t - lifted_t < 1_000).all()
    np.testing.assert_allclose(skills.carried_mass_kg, masses_kg, rtol=0.15)
    assert (skills.carried_mass_samples >= 20).all()

    # a tick with a NaN torque row: that episode takes no sample, the other does
    robots = last[0].robots
    torque = robots.torque_Nm.copy()
    torque[1] = np.nan
    bad = RobotObservations(robots.position_rad, robots.velocity_radps, torque, robots.tip_force)
    before = skills.carried_mass_samples.copy()
    for t in range(loop.k, loop.k + skills.config.qp_period_ticks):
        skills.step_batch(t, bad, last[0].camera)
    assert (skills.carried_mass_samples - before).tolist() == [1, 0]
    assert np.isfinite(skills.carried_mass_kg).all()
