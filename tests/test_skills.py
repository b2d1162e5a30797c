"""Cube estimate, carry plan and the grasp-and-carry state machine in a short episode."""

import numpy as np
import pytest

import trifinger_hrl
from trifinger_hrl import robot
from trifinger_hrl.control.cube_estimate import CubeStateEstimator
from trifinger_hrl.control.quintic import quintic_path
from trifinger_hrl.platform.safety import SIMULATION_SAFETY
from trifinger_hrl.runtime.episode import run_episode
from trifinger_hrl.skills.carry_plan import CarryPlans, CarryTiming, segment_duration_s
from trifinger_hrl.skills.grasp_and_carry import APPROACH, PHASES, Phase, SkillConfig
from trifinger_hrl.task import parse_trajectory

TRAJECTORY = parse_trajectory(
    [[0, [0.0, 0.0, 0.07]], [5000, [0.05, -0.03, 0.08]], [9000, [0.0, 0.04, 0.05]]]
)


def test_estimator_follows_the_fingertips_between_frames():
    estimator = CubeStateEstimator()
    tips = np.array([[0.0, 0.04, 0.05], [0.04, 0.0, 0.05], [-0.04, 0.0, 0.05]])
    cube_offset = np.array([0.0, -0.0133, 0.0])  # cube centre relative to the tip centroid
    velocity = np.array([0.1, 0.0, 0.05])  # the grasp moves at 0.1 m/s in x
    frame_pos, frame_stamp = None, None
    for t in range(1000):
        moving_tips = tips + velocity * t * robot.CONTROL_DT_S
        if t % 100 == robot.CAMERA_DELAY_STEPS:  # a frame captured 90 steps ago arrives
            captured = tips + velocity * (t - robot.CAMERA_DELAY_STEPS) * robot.CONTROL_DT_S
            frame_pos, frame_stamp = captured.mean(axis=0) + cube_offset, float(t)
        if frame_pos is None:
            frame_pos, frame_stamp = moving_tips.mean(axis=0) + cube_offset, 0.0
        estimate = one_update(estimator, t, frame_pos, frame_stamp, moving_tips, t > 200)
    truth = moving_tips.mean(axis=0) + cube_offset
    np.testing.assert_allclose(estimate, truth, atol=1e-4)
    # the delayed camera alone would be ~9 mm behind
    assert np.linalg.norm(frame_pos - truth) > 0.008
    assert np.array_equal(
        one_update(estimator, 1000, frame_pos, frame_stamp, moving_tips, False), frame_pos
    )


def one_update(estimator, t, frame_pos, stamp, tips, held, confidence=1.0):
    """``estimator.update`` of a one-episode estimator, on one episode's arrays."""
    return estimator.update(
        t,
        np.asarray(frame_pos)[None],
        np.array([stamp]),
        tips[None],
        np.array([held]),
        np.array([confidence]),
    )[0]


def test_estimator_ignores_frames_tracked_with_low_confidence():
    tips = np.array([[0.0, 0.04, 0.05], [0.04, 0.0, 0.05], [-0.04, 0.0, 0.05]])
    cube = tips.mean(axis=0)
    misdetected = cube + np.array([0.03, 0.0, 0.0])
    clean, flawed = CubeStateEstimator(), CubeStateEstimator()
    for t in range(600):
        stamp = float(t // 100)
        bad = stamp == 3.0  # the fourth frame is a misdetection
        frame = misdetected if bad else cube
        expected = one_update(clean, t, cube, stamp, tips, t > 150)
        estimate = one_update(flawed, t, frame, stamp, tips, t > 150, 0.3 if bad else 1.0)
        np.testing.assert_allclose(estimate, expected, atol=1e-12)
        assert not (bad and flawed.new_frame[0])
    np.testing.assert_allclose(flawed.camera_position[0], cube)


def test_carry_plan_is_half_way_when_the_camera_sees_the_switch():
    timing = CarryTiming(anticipation_s=0.14)
    plans = CarryPlans(2, len(TRAJECTORY), timing)
    plans.start(1, TRAJECTORY, 1.0, np.array([0.0, 0.0, 0.0325]))
    assert np.isfinite(plans.begin_s[1]).sum() == 3  # three segments
    first_end_s = plans.begin_s[1, 0] + plans.duration_s[1, 0]

    def reference(time_s):
        return plans.evaluate(time_s, [1])[0][0]

    np.testing.assert_allclose(reference(first_end_s + 0.1), TRAJECTORY.goals_world_m[0])
    midpoint_s = plans.begin_s[1, 1] + plans.duration_s[1, 1] / 2
    assert midpoint_s == pytest.approx(5.0 - 0.14)
    np.testing.assert_allclose(
        reference(midpoint_s), TRAJECTORY.goals_world_m[:2].mean(axis=0), atol=1e-12
    )
    d = np.linalg.norm(TRAJECTORY.goals_world_m[1] - TRAJECTORY.goals_world_m[0])
    assert plans.duration_s[1, 1] == pytest.approx(
        max(0.5, 1.875 * d / timing.peak_speed_mps, np.sqrt(5.7735 * d / timing.peak_accel_mps2))
    )
    assert segment_duration_s(np.zeros(3), np.zeros(3), timing) == timing.min_duration_s
    np.testing.assert_allclose(reference(100.0), TRAJECTORY.goals_world_m[2])
    # a plan started later, from elsewhere, runs on its own
    plans.start(0, TRAJECTORY, 6.0, np.array([0.05, 0.05, 0.0325]))
    np.testing.assert_allclose(plans.evaluate(6.0, [0])[0][0], [0.05, 0.05, 0.0325])


def test_a_plans_position_alone_is_the_position_of_its_full_evaluation():
    plans = CarryPlans(3, len(TRAJECTORY))
    for episode, (start_s, x) in enumerate([(0.5, 0.0), (2.0, 0.05), (7.5, -0.04)]):
        plans.start(episode, TRAJECTORY, start_s, np.array([x, 0.02, 0.0325]))
    for time_s in np.arange(0.0, 12.0, 0.037):
        for episodes in (slice(None), [1], np.array([0, 2])):
            position = plans.position(time_s, episodes)
            assert np.array_equal(position, plans.evaluate(time_s, episodes)[0])


@pytest.mark.parametrize("distance_m", [0.02, 0.08, 0.3])
def test_carry_segments_keep_to_the_speed_and_acceleration_bounds(distance_m):
    timing = CarryTiming(peak_speed_mps=0.25, peak_accel_mps2=0.5, min_duration_s=0.1)
    end = np.array([distance_m, 0.0, 0.0])
    duration_s = segment_duration_s(np.zeros(3), end, timing)
    times_s = np.linspace(0.0, duration_s, 20001)
    _, velocity, acceleration = quintic_path(
        np.zeros((1, 3)), end[None], np.array([duration_s]), np.zeros(1), times_s[:, None]
    )
    peak_speed, peak_accel = np.abs(velocity[..., 0]).max(), np.abs(acceleration[..., 0]).max()
    assert peak_speed <= timing.peak_speed_mps + 1e-9
    assert peak_accel <= timing.peak_accel_mps2 + 1e-9
    # the tighter bound is met with equality: the segment is no slower than it must be
    tight = max(peak_speed / timing.peak_speed_mps, peak_accel / timing.peak_accel_mps2)
    assert tight == pytest.approx(1.0, abs=1e-6)


def test_skill_config_rejects_unknown_mode():
    with pytest.raises(ValueError, match="carry_mode"):
        SkillConfig(carry_mode="telekinesis")


@pytest.mark.slow
@pytest.mark.parametrize("policy_name", ["heuristic-position", "heuristic-force"])
def test_heuristic_grasps_lifts_and_follows_goals(policy_name):
    policy = trifinger_hrl.load_policy(policy_name)
    phases = set()
    result = run_episode(
        policy,
        TRAJECTORY,
        trifinger_hrl.make_platform("pybullet"),
        n_steps=12000,
        on_tick=lambda tick: phases.add(PHASES[policy.skills.phase[0]]),
        safety_config=SIMULATION_SAFETY,
    )
    assert {Phase.APPROACH, Phase.GRASP, Phase.CARRY} <= phases
    faults = result.interventions
    assert faults.bad_command == faults.policy_error == faults.tracking_lost == 0
    cube = result.trace.cube_pos_world_m
    # lifted to the first goal, then carried to the second and the third
    assert np.linalg.norm(cube[4500] - TRAJECTORY.goals_world_m[0]) < 0.01
    assert np.linalg.norm(cube[8500] - TRAJECTORY.goals_world_m[1]) < 0.01
    assert np.linalg.norm(cube[-1] - TRAJECTORY.goals_world_m[2]) < 0.01
    hold = run_episode(
        trifinger_hrl.load_policy("hold"),
        TRAJECTORY,
        trifinger_hrl.make_platform("pybullet"),
        12000,
        safety_config=SIMULATION_SAFETY,
    )
    assert result.score > 3 * hold.score  # scores are negative: far less cost than holding


def test_settings_override_nested_fields_and_reject_bad_ones():
    from trifinger_hrl.planner.config import SettingError

    policy = trifinger_hrl.load_policy("heuristic", ["timing.anticipation_s=0.3", "grasp_s=0.5"])
    assert policy.skills.config.timing.anticipation_s == 0.3
    assert policy.skills.config.grasp_s == 0.5
    for word, value in [("false", False), ("0", False), ("True", True), ("yes", True)]:
        config = trifinger_hrl.load_policy("heuristic", [f"lone_on_hinge={word}"]).skills.config
        assert config.lone_on_hinge is value
    for bad, needle in [
        ("lone_on_hinge=maybe", "is not a bool"),
        ("nope=1", "'nope' is not one of"),
        ("timing.anticipation_s=soon", "is not a float"),
        ("carry_mode=teleport", "carry_mode must be one of"),
        ("grasp_s", "name=value"),
        ("timing=1", "cannot be set"),
    ]:
        with pytest.raises(SettingError, match=needle):
            trifinger_hrl.load_policy("heuristic", [bad])
    with pytest.raises(ValueError, match="takes no skill settings"):
        trifinger_hrl.load_policy("hold", ["grasp_s=1"])


class _Pose:
    def __init__(self, position):
        self.position = np.asarray(position, dtype=float)
        self.orientation = np.array([0.0, 0.0, 0.0, 1.0])
        self.confidence = 1.0


class _Camera:
    def __init__(self, timestamp_s):
        self.timestamp = timestamp_s


class _CameraObservation:
    def __init__(self, position, timestamp_s):
        self.object_pose = self.filtered_object_pose = _Pose(position)
        self.cameras = [_Camera(timestamp_s)]


class _RobotObservation:
    position = robot.JOINT_POS_DEFAULT_RAD
    velocity = np.zeros(robot.N_JOINTS)


def _approach_again_after_release_s(noise_m: float) -> float:
    """Scripted: a released cube at rest, 10 Hz frames with ``noise_m`` σ; time to re-approach."""
    skills = trifinger_hrl.load_policy("heuristic").skills  # TP contacts
    skills.reset(TRAJECTORY)
    rng = np.random.default_rng(0)
    frame = robot.INITIAL_CUBE_POS_WORLD
    skills.step(0, _RobotObservation(), _CameraObservation(frame, 0.0))
    tips = skills.kinematics.tip_positions(robot.JOINT_POS_DEFAULT_RAD[None])[0]
    skills._start_release(0, 0.0, tips)  # as on a detected drop
    for t in range(1, 5000):
        if t % 100 == 0:  # a new frame
            frame = robot.INITIAL_CUBE_POS_WORLD + rng.normal(0.0, noise_m, 3)
        skills.step(t, _RobotObservation(), _CameraObservation(frame, t // 100 * 0.1))
        if skills.phase[0] == APPROACH:
            return t * robot.CONTROL_DT_S
    return float("inf")


def test_the_state_machine_through_a_drop_without_a_simulator():
    """Scripted observations: approach → grasp → carry → (the cube falls) release →
    approach → grasp → carry.

    The fingers stay at the default joints; the camera reports the cube where the grasp
    holds it until t = 4 s, then 4 cm lower (dropped), with the camera's 90-step delay.
    The legs are fixed (no speed bound), so that the phases start at known times.
    """
    skills = trifinger_hrl.load_policy("heuristic", ["approach_tip_speed_mps=0"]).skills
    config = skills.config
    skills.reset(TRAJECTORY)
    cube = robot.INITIAL_CUBE_POS_WORLD.copy()
    for t in range(6000):
        captured_s = max(t - robot.CAMERA_DELAY_STEPS, 0) // 100 * 0.1  # the frame's time
        frame = cube if captured_s < 4.0 else cube - np.array([0.0, 0.0, 0.04])
        skills.step(t, _RobotObservation(), _CameraObservation(frame, captured_s))
    phases = [(round(time_s, 3), phase) for time_s, phase in skills.phase_changes[0]]
    approach_s = sum(config.approach_leg_s)
    assert [phase for _, phase in phases] == [
        Phase.APPROACH,
        Phase.GRASP,
        Phase.CARRY,
        Phase.RELEASE,
        Phase.APPROACH,
        Phase.GRASP,
        Phase.CARRY,
    ]
    assert phases[1][0] == pytest.approx(approach_s, abs=0.002)
    assert phases[2][0] == pytest.approx(approach_s + config.grasp_s, abs=0.002)
    # the 4 s frame arrives 90 steps late; the offset filter (α = 0.5) takes half of its
    # 4 cm, less than lost_contact_m, so the drop is seen on the next frame
    first_s = 4.0 + robot.CAMERA_DELAY_STEPS / 1000
    assert phases[3][0] == pytest.approx(first_s + 0.1, abs=0.002)
    assert skills.drops[0] == 1
    # the fallen cube is still in the next frames: approach once the back-off is over
    assert phases[4][0] - phases[3][0] == pytest.approx(config.release_s, abs=0.11)
    # and grasp it again where it lies, after the same legs
    assert phases[5][0] - phases[4][0] == pytest.approx(approach_s, abs=0.002)


def test_a_released_cube_is_approached_again_even_with_noisy_frames():
    config = SkillConfig()
    # clean frames agree at once: approach when the back-off ends
    clean_s = _approach_again_after_release_s(0.0)
    assert config.release_s <= clean_s <= config.release_s + 0.1
    # σ = 4 mm frames never agree within 1 mm: the settle time-out decides
    noisy_s = _approach_again_after_release_s(0.004)
    assert noisy_s == pytest.approx(config.release_s + config.settle_timeout_s, abs=0.002)


@pytest.mark.parametrize(
    "settings, drops",
    [
        ((), 0),  # the unopposed finger presses lightly: the cube is held
        # the grasp before: every finger pressed alike, and the others' friction went into
        # balancing the lone finger instead of holding the cube, which slid out on the first lift
        (("qp.unopposed_min_normal_force_N=1.0", "unopposed_squeeze_depth_m=0.004"), 1),
    ],
)
def test_a_heavy_cube_is_held_on_its_first_lift(settings, drops):
    """Regression: cube ×1.4 (132 g), MuJoCo, the unseen trajectory seed 200 (goal at the edge)."""
    import dataclasses

    from trifinger_hrl.platform import make_platform
    from trifinger_hrl.platform.randomized import NOMINAL
    from trifinger_hrl.task import sample_trajectory

    sample = dataclasses.replace(
        NOMINAL.sample(np.random.default_rng(0)), cube_mass_kg=1.4 * robot.CUBE_MASS_KG
    )
    platform = make_platform("mujoco", sample, keep_action_log=False)
    trajectory = sample_trajectory(200)
    policy = trifinger_hrl.load_policy("heuristic", settings)
    result = run_episode(policy, trajectory, platform, 4000, safety_config=SIMULATION_SAFETY)
    assert result.drops == drops
    if drops == 0:
        cube = result.trace.cube_pos_world_m[-1]
        assert np.linalg.norm(cube - trajectory.goals_world_m[0]) < 0.01


@pytest.mark.parametrize(
    "settings, drops",
    [
        ((), 0),  # the 14 cm lift to the first goal keeps to 0.5 m/s² and lasts 1.28 s
        # without the acceleration bound it lasts 1.06 s, and the cube is lost twice
        (("timing.peak_accel_mps2=1e9",), 2),
    ],
)
def test_a_perturbed_cube_is_held_on_a_short_lift(settings, drops):
    """Regression: trajectory seed 6 with its perturbed dynamics (cube ×1.09, friction ×0.77,
    σ = 2 mm), MuJoCo, the first 7 s; its first goal is at the arena's edge.

    It was found with the fingertips as meshes and the slow start; with the fast start
    (the default since) it shows with the default capsule fingertips too."""
    from trifinger_hrl.evaluation.dynamics import episode_dynamics
    from trifinger_hrl.platform.mujoco_model import physics_of
    from trifinger_hrl.platform.mujoco_sim import MujocoTriFingerPlatform
    from trifinger_hrl.platform.randomized import RandomizedPlatform
    from trifinger_hrl.task import sample_trajectory

    dynamics = episode_dynamics("perturbed", 6)
    simulator = MujocoTriFingerPlatform(
        camera_delay_steps=dynamics.camera_delay_steps,
        physics=physics_of(dynamics),
        keep_action_log=False,
    )
    platform = RandomizedPlatform(simulator, dynamics)
    trajectory = sample_trajectory(6)
    policy = trifinger_hrl.load_policy("sac", settings)
    result = run_episode(policy, trajectory, platform, 7000, safety_config=SIMULATION_SAFETY)
    assert result.drops == drops


#: the start before the fast one (approach legs 0.7, 0.4, 0.3 s, grasp 0.3 s)
SLOW_START = ("approach_leg_s=0.7,0.4,0.3", "grasp_s=0.3", "approach_tip_speed_mps=0")


@pytest.mark.parametrize(
    ("angle_deg", "settings"), [(30, SLOW_START), (270, SLOW_START), (270, ()), (180, ())]
)
def test_a_cube_resting_against_the_arena_wall_is_grasped_and_carried(angle_deg, settings):
    """The cube placed 15 cm out, where the wall pushes it 3.5 mm inwards and it rests
    against it (a corner at 19.1 cm), the goal in the centre: the approach (the same path
    as after a drop) reaches its faces, and the cube is carried to the goal (MuJoCo).
    The fast start's legs without the speed bound (``approach_tip_speed_mps=0``) lose the first
    grasp at 270° and 180°; bounded by the fingertip speed (the default), its long first
    leg takes longer and the grasp holds."""
    from trifinger_hrl.official import move_cube
    from trifinger_hrl.platform.mujoco_sim import MujocoTriFingerPlatform

    angle = np.deg2rad(angle_deg)
    start = [0.15 * np.cos(angle), 0.15 * np.sin(angle), robot.CUBE_WIDTH_M / 2]
    platform = MujocoTriFingerPlatform(initial_object_pose=move_cube.Pose(position=start))
    goal = np.array([0.0, 0.0, 0.06])
    trajectory = parse_trajectory([(0, goal.tolist())])
    policy = trifinger_hrl.load_policy("default", settings)
    result = run_episode(policy, trajectory, platform, 5000, safety_config=SIMULATION_SAFETY)
    assert result.drops == 0 and policy.status == Phase.CARRY.value
    assert np.linalg.norm(result.trace.cube_pos_world_m[-1] - goal) < 0.01


def test_a_tip_speed_bound_lengthens_only_the_legs_that_would_exceed_it():
    """Each leg lasts ``max(approach_leg_s, 1.875 d / v)``: no fingertip's quintic peaks
    above ``v``, and a short leg keeps its time."""
    from trifinger_hrl.control.finger_chain import ClosedFormKinematics
    from trifinger_hrl.skills.grasp_and_carry import GraspAndCarry

    config = SkillConfig(approach_leg_s=(0.25, 0.15, 0.1), approach_tip_speed_mps=0.6)
    skills = GraspAndCarry(lambda i, view: None, config, ClosedFormKinematics())
    start = np.zeros((3, 3, 3))
    end = start.copy()
    end[0, :, 0] = [0.2, 0.1, 0.0]  # leg 1: the farthest tip goes 20 cm
    end[1, 0, 1] = 0.03  # leg 2: 3 cm, 0.094 s at 0.6 m/s, under its 0.15 s
    end[2, 2, 2] = 0.04  # leg 3: 4 cm, 0.125 s, over its 0.1 s
    legs_s = skills._leg_durations_s(start, end)
    np.testing.assert_allclose(legs_s, [1.875 * 0.2 / 0.6, 0.15, 1.875 * 0.04 / 0.6])
    off_config = SkillConfig(approach_tip_speed_mps=0.0)
    off = GraspAndCarry(lambda i, view: None, off_config, ClosedFormKinematics())
    np.testing.assert_array_equal(off._leg_durations_s(start, end), off_config.approach_leg_s)
    with pytest.raises(ValueError, match="approach_tip_speed_mps"):
        SkillConfig(approach_tip_speed_mps=-0.1)


@pytest.mark.parametrize("on_hinge", [False, True])
def test_the_lone_finger_goes_onto_the_hinge_only_when_asked(on_hinge):
    """The skills' fingertip targets use the chosen contacts, or, with ``lone_on_hinge``,
    the lone finger (finger 0, on +y) moved to the height of the pair's hinge."""
    from trifinger_hrl.control.finger_chain import ClosedFormKinematics
    from trifinger_hrl.planner.contact_space import contacts_from_action
    from trifinger_hrl.skills.grasp_and_carry import GraspAndCarry

    chosen = contacts_from_action(np.array([0.0, 0.5, 0.0, 0.6, 0.0, -0.3]), 0.0)
    config = SkillConfig(lone_on_hinge=on_hinge)
    skills = GraspAndCarry(lambda i, view: chosen, config, ClosedFormKinematics())
    skills.reset(TRAJECTORY)
    skills.step(0, _RobotObservation(), _CameraObservation(robot.INITIAL_CUBE_POS_WORLD, 0.0))
    heights = skills._tip_offsets[0, :, 2]  # fingertip target − cube centre, z [m]
    pair = chosen.points_cube_m[1:, 2]
    np.testing.assert_allclose(heights[1:], pair, atol=1e-12)  # the pair where it was chosen
    expected = pair.mean() if on_hinge else chosen.points_cube_m[0, 2]
    assert heights[0] == pytest.approx(expected, abs=1e-12)


def test_a_grasp_held_still_reuses_its_forces_and_they_equal_a_fresh_solve(monkeypatch):
    """The QP runs every ``qp_period_ticks``; an unchanged wrench is not solved again, and
    the forces kept are bit for bit those a solve would give."""
    from trifinger_hrl.control.grasp_qp import solve_grasp_forces
    from trifinger_hrl.skills import grasp_and_carry

    solved = []  # the wrench of every grasp solved

    def counted_solve(problems, wrenches):
        solved.extend(wrenches.copy())
        return solve_grasp_forces(problems, wrenches)

    monkeypatch.setattr(grasp_and_carry, "solve_grasp_forces", counted_solve)
    policy = trifinger_hrl.load_policy("heuristic")
    skills = policy.skills
    period = skills.config.qp_period_ticks
    qp_ticks, checked = [], []

    def after_tick(tick):
        if skills.phase[0] == grasp_and_carry.CARRY and skills._qp_due_t[0] == tick.t + period:
            qp_ticks.append(tick.t)  # this tick's QP ran
            wrench = skills._forces_wrench[0]
            fresh = solve_grasp_forces([skills._qp_problems[0]], wrench[None])[0]
            checked.append(np.array_equal(fresh, skills._forces[0]))

    run_episode(
        policy,
        TRAJECTORY,
        trifinger_hrl.make_platform("mujoco"),
        n_steps=5000,  # the first carry ends about 2.2 s in; the cube is then held still
        on_tick=after_tick,
        safety_config=SIMULATION_SAFETY,
    )
    assert len(qp_ticks) > 100 and all(checked)
    assert 20 < len(solved) < len(qp_ticks) / 2  # the carry's moves solve, the hold does not
    assert all(not np.array_equal(a, b) for a, b in zip(solved, solved[1:], strict=False))
