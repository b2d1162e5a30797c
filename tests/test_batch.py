"""Batched episodes: one controller over (N, …) arrays, N MuJoCo episodes in lockstep."""

import numpy as np
import pytest

import trifinger_hrl
from trifinger_hrl import robot
from trifinger_hrl.control.finger_chain import ClosedFormKinematics
from trifinger_hrl.evaluation.dynamics import episode_dynamics
from trifinger_hrl.evaluation.rollout import rollout
from trifinger_hrl.platform.arrays import CameraFrames, JointCommands, RobotStates
from trifinger_hrl.platform.mujoco_batch import BatchedMujocoPlatform
from trifinger_hrl.platform.safety import SIMULATION_SAFETY, SafetyLayer
from trifinger_hrl.runtime.batch import run_batch
from trifinger_hrl.runtime.episode import run_episode
from trifinger_hrl.task import sample_trajectory

STEPS = 2500  # approach (1.4 s), grasp (0.3 s) and the first 0.8 s of carrying


@pytest.fixture(scope="module")
def kinematics():
    return ClosedFormKinematics()


@pytest.mark.parametrize("name", ["heuristic", "sac"])
def test_an_episode_scores_the_same_in_any_batch(name, kinematics):
    """Perturbed dynamics (mass, friction, noise) differ per episode; rows never mix."""
    seeds = [5, 6, 7]
    trajectories = [sample_trajectory(s) for s in seeds]
    samples = [episode_dynamics("perturbed", s) for s in seeds]
    together = run_batch(
        trifinger_hrl.load_policy(name, n=3, kinematics=kinematics),
        trajectories,
        BatchedMujocoPlatform(samples),
        STEPS,
        safety_config=SIMULATION_SAFETY,
    )
    for i in (0, 2):
        alone = run_batch(
            trifinger_hrl.load_policy(name, n=1, kinematics=kinematics),
            trajectories[i : i + 1],
            BatchedMujocoPlatform(samples[i : i + 1]),
            STEPS,
            safety_config=SIMULATION_SAFETY,
        )[0]
        assert together[i].score == alone.score
        assert together[i].phase_changes == alone.phase_changes
        np.testing.assert_array_equal(
            together[i].trace.cube_pos_world_m, alone.trace.cube_pos_world_m
        )
    assert [r.phase_changes[-1][1] for r in together] == ["carry"] * 3


def test_a_batch_scores_as_the_one_episode_loop():
    """Same controller, same physics: the batch and ``run_episode`` differ by rounding."""
    trajectories = [sample_trajectory(s) for s in (1, 2)]
    batch = run_batch(
        trifinger_hrl.load_policy("heuristic", n=2),
        trajectories,
        BatchedMujocoPlatform([None, None]),
        STEPS,
        safety_config=SIMULATION_SAFETY,
    )
    for trajectory, result in zip(trajectories, batch, strict=True):
        alone = run_episode(
            trifinger_hrl.load_policy("heuristic"),
            trajectory,
            trifinger_hrl.make_platform("mujoco", keep_action_log=False),
            STEPS,
            safety_config=SIMULATION_SAFETY,
        )
        assert result.score == pytest.approx(alone.score, rel=1e-9)
        assert result.phase_changes == alone.phase_changes


def _recorded_episode(name: str, steps: int):
    """What the one-episode policy was given and answered each tick of a MuJoCo episode."""
    policy = trifinger_hrl.load_policy(name)
    inputs, answers = [], []
    act_batch = policy.act_batch

    def recording_act_batch(t, robots, camera):
        commands = act_batch(t, robots, camera)
        inputs.append((t, robots, camera))
        answers.append(commands)
        return commands

    policy.act_batch = recording_act_batch
    run_episode(
        policy,
        sample_trajectory(4),
        trifinger_hrl.make_platform("mujoco"),
        steps,
        safety_config=SIMULATION_SAFETY,
    )
    return inputs, answers


@pytest.mark.parametrize("name", ["heuristic", "sac"])
def test_batched_controller_answers_as_the_one_episode_policy(name, kinematics):
    """Open loop: the same observations, three rows of them, give the same commands (to
    1e-9 N·m and rad) with closed-form kinematics as pinocchio's one-episode policy."""
    inputs, answers = _recorded_episode(name, STEPS)
    assert len(inputs) == STEPS - 1
    policy = trifinger_hrl.load_policy(name, n=3, kinematics=kinematics)
    policy.reset_batch([sample_trajectory(4)] * 3)

    def rows(arrays):
        return [np.repeat(a, 3, axis=0) for a in arrays]

    for (t, robots, camera), wanted in zip(inputs, answers, strict=True):
        commands = policy.act_batch(
            t,
            RobotStates(*rows((robots.position_rad, robots.velocity_radps))),
            CameraFrames(
                *rows((camera.position_m, camera.orientation_xyzw)),
                *rows((camera.timestamp_s, camera.confidence)),
            ),
        )
        for got, expected in zip(commands.arrays(), wanted.arrays(), strict=True):
            np.testing.assert_allclose(got, np.repeat(expected, 3, axis=0), rtol=0, atol=1e-9)
    assert {phase for _, phase in policy.phase_changes} == {"approach", "grasp", "carry"}


def test_safety_layer_holds_only_the_faulty_episode():
    layer = SafetyLayer(SIMULATION_SAFETY, n=3)
    q = np.tile(robot.JOINT_POS_DEFAULT_RAD, (3, 1))
    q[1, 4] = np.nan  # episode 1's joint sensor failed
    robots = RobotStates(q, np.zeros((3, 9)))
    camera = CameraFrames(
        np.zeros((3, 3)), np.tile([0, 0, 0, 1.0], (3, 1)), np.zeros(3), np.ones(3)
    )
    wanted = JointCommands(np.full((3, 9), 0.5), np.tile(robot.JOINT_POS_DEFAULT_RAD, (3, 1)))
    safe = layer.command_batch(0, robots, camera, lambda t, r, c: wanted)
    np.testing.assert_array_equal(safe.torque_Nm[1], 0.0)  # the safe hold of a bad observation
    np.testing.assert_array_equal(safe.torque_Nm[[0, 2]], robot.TORQUE_LIMIT_NM)  # clipped
    assert layer.counts_of(1).bad_robot_observation == 1
    assert layer.counts_of(0).command_over_limits == layer.counts_of(2).command_over_limits == 1
    assert layer.counts_of(0).bad_robot_observation == 0
    np.testing.assert_array_equal(layer.clipped_ticks[[0, 2]], 1)


def test_rollout_runs_every_episode_in_batches():
    lines = []
    result = rollout("heuristic", episodes=3, batch=2, n_steps=400, seed=10, on_batch=lines.append)
    assert [line.first_seed for line in lines] == [10, 12]
    assert result.seeds == (10, 11, 12) and len(result.results) == 3
    assert all(r.steps == 400 and r.score < 0 for r in result.results)
    assert result.env_steps_per_s > 0
    with pytest.raises(ValueError, match="≥ 1"):
        rollout("heuristic", episodes=0, batch=2)


def test_hold_policy_has_no_batch():
    from trifinger_hrl.planner.policies import UnknownPolicyError

    with pytest.raises(UnknownPolicyError, match="one episode"):
        trifinger_hrl.load_policy("hold", n=2)


def test_grasp_qps_solved_together_equal_those_solved_alone():
    from trifinger_hrl.control.grasp_qp import GraspForceQP, solve_grasp_forces

    qp = GraspForceQP()
    rng = np.random.default_rng(3)
    normals = np.array([[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
    arms = -0.0325 * normals + rng.normal(0.0, 0.003, (4, 3, 3))
    wrenches = np.concatenate([rng.normal([0, 0, 0.92], 0.2, (4, 3)), np.zeros((4, 3))], axis=1)
    problems = [qp.problem(arms[k], normals) for k in range(4)]
    forces = solve_grasp_forces(problems, wrenches)
    for k in range(4):
        alone = solve_grasp_forces([problems[k]], wrenches[k][None])[0]
        np.testing.assert_array_equal(forces[k], alone)
        assert not np.array_equal(forces[k], forces[(k + 1) % 4])  # each its own grasp


def test_mujoco_jobs_are_grouped_into_lockstep_batches():
    from trifinger_hrl.evaluation.evaluate import MAX_BATCH, EpisodeJob, batches

    def job(i, backend="mujoco", policy="sac", settings=()):
        return EpisodeJob(i, i, "", policy, "", False, 100, settings, "nominal", backend)

    assert [len(b) for b in batches([job(i) for i in range(10)], workers=2)] == [5, 5]
    sizes = [len(b) for b in batches([job(i) for i in range(2 * MAX_BATCH + 2)], workers=1)]
    assert sizes == [MAX_BATCH, MAX_BATCH, 2]
    mixed = [job(0), job(1, backend="pybullet"), job(2, policy="hold"), job(3, settings=("a=1",))]
    assert sorted(tuple(j.index for j in b) for b in batches(mixed, workers=1)) == [(0,), (3,)]
