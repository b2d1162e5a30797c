"""The MuJoCo backend keeps the simulator platform's contract and matches its physics."""

import pickle

import numpy as np
import pytest

from trifinger_hrl import robot
from trifinger_hrl.experiments import calibration
from trifinger_hrl.official import TriFingerPlatform, move_cube
from trifinger_hrl.planner.policies import load_policy
from trifinger_hrl.platform import make_platform
from trifinger_hrl.platform.mujoco_model import MujocoPhysics
from trifinger_hrl.platform.mujoco_sim import MujocoTriFingerPlatform
from trifinger_hrl.platform.randomized import NOMINAL, DynamicsSample
from trifinger_hrl.platform.safety import SIMULATION_SAFETY
from trifinger_hrl.runtime.episode import run_episode

BACKENDS = ("pybullet", "mujoco")


def dropped_cube_platform(kind: str):
    """A platform whose cube starts 10 cm up, so that its pose changes every step."""
    pose = move_cube.Pose(position=[0.0, 0.0, 0.1])
    if kind == "pybullet":
        return TriFingerPlatform(visualization=False, initial_object_pose=pose)
    return MujocoTriFingerPlatform(initial_object_pose=pose)


@pytest.mark.parametrize("kind", BACKENDS)
def test_time_indices_and_robot_observations(kind):
    platform = make_platform(kind)
    with pytest.raises(ValueError):
        platform.get_current_timeindex()
    action = platform.Action(position=robot.JOINT_POS_DEFAULT_RAD + 0.2)
    assert np.all(platform.Action().torque == 0) and np.all(np.isnan(platform.Action().position))
    t = platform.append_desired_action(action)
    assert t == 0 and platform.get_current_timeindex() == 0
    after = platform.get_robot_observation(t + 1)  # the state once action t has acted
    with pytest.raises(ValueError):
        platform.get_robot_observation(t + 2)
    t = platform.append_desired_action(action)
    assert t == 1
    np.testing.assert_array_equal(platform.get_robot_observation(t).position, after.position)
    assert platform.get_timestamp_ms(t) == pytest.approx(1.0)
    applied = platform.get_applied_action(t)
    assert np.all(np.abs(applied.torque) <= 0.396 + 1e-12)  # the step asks for ~3 N·m


@pytest.mark.parametrize("kind", BACKENDS)
def test_camera_pose_is_ten_hertz_and_ninety_steps_late(kind):
    platform = dropped_cube_platform(kind)
    hold = platform.Action(position=calibration.FINGERS_UP_RAD)
    true_z, camera_z, stamps = [], [], []
    for _ in range(400):
        true_z.append(calibration._true_cube_pose(platform)[0][2])
        t = platform.append_desired_action(hold)
        camera = platform.get_camera_observation(t)
        camera_z.append(camera.object_pose.position[2])
        stamps.append(camera.cameras[0].timestamp)
    camera_z, stamps = np.array(camera_z), np.array(stamps, dtype=float)
    # Frames are taken at t = 0, 100, 200, … and published 90 steps later; the first
    # one (t = 0) shows the initial pose with the initial timestamp 0.
    changes = np.flatnonzero(np.diff(stamps)) + 1
    np.testing.assert_array_equal(changes, [190, 290, 390])
    for t in changes:
        frame_t = t - 90
        assert stamps[t] == pytest.approx(frame_t / 1000)
        assert camera_z[t] == pytest.approx(true_z[frame_t], abs=1e-9)
        assert camera_z[t - 1] == pytest.approx(true_z[frame_t - 100], abs=1e-9)
    assert true_z[150] < 0.09  # the cube did fall meanwhile


def test_the_backends_agree_on_the_camera_schedule():
    schedules = []
    for kind in BACKENDS:
        platform = dropped_cube_platform(kind)
        hold = platform.Action(position=calibration.FINGERS_UP_RAD)
        stamps = []
        for _ in range(300):
            t = platform.append_desired_action(hold)
            stamps.append(platform.get_camera_observation(t).cameras[0].timestamp)
        schedules.append(stamps)
    assert schedules[0] == schedules[1]


@pytest.mark.slow
def test_mujoco_episodes_are_deterministic(trajectory):
    results = [
        run_episode(
            load_policy("heuristic"),
            trajectory,
            make_platform("mujoco"),
            3000,
            safety_config=SIMULATION_SAFETY,
        )
        for _ in range(2)
    ]
    assert results[0].score == results[1].score
    np.testing.assert_array_equal(
        results[0].trace.cube_pos_world_m, results[1].trace.cube_pos_world_m
    )


@pytest.mark.slow
@pytest.mark.parametrize("kind", BACKENDS)
def test_the_heuristic_grasps_and_lifts_on_both_backends(kind, trajectory):
    result = run_episode(
        load_policy("heuristic"),
        trajectory,
        make_platform(kind),
        6000,
        safety_config=SIMULATION_SAFETY,
    )
    cube_z_m = result.trace.cube_pos_world_m[:, 2]
    goal_z_m = result.trace.goal_world_m[5000, 2]
    assert cube_z_m[5000:].min() > goal_z_m - 0.005  # lifted by 5 s and held
    assert result.drops == 0


def test_mujoco_action_log_has_the_official_layout(tmp_path, trajectory):
    platform = make_platform("mujoco")
    run_episode(
        load_policy("heuristic"), trajectory, platform, 200, safety_config=SIMULATION_SAFETY
    )
    path = tmp_path / "log.p"
    platform.store_action_log(str(path))
    log = pickle.loads(path.read_bytes())
    assert [entry["t"] for entry in log["actions"]] == list(range(200))
    assert log["actions"][0]["robot_observation"].position.shape == (9,)
    assert log["final_object_pose"]["t"] == 199
    quiet = MujocoTriFingerPlatform(keep_action_log=False)
    with pytest.raises(RuntimeError, match="keep_action_log"):
        quiet.store_action_log(str(tmp_path / "none.p"))


@pytest.mark.slow
def test_calibration_holds_at_rest():
    """Gravity sag, PD response, rest height and table friction match PyBullet."""
    sag = {kind: calibration.gravity_sag_mrad(kind) for kind in BACKENDS}
    np.testing.assert_allclose(sag["mujoco"], sag["pybullet"], atol=0.1)
    steps = {kind: calibration.pd_step(kind) for kind in BACKENDS}
    assert np.sqrt(((steps["mujoco"] - steps["pybullet"]) ** 2).mean()) < 0.003  # rad
    rest = {kind: calibration.cube_rest_height_mm(kind) for kind in BACKENDS}
    assert rest["mujoco"] == pytest.approx(rest["pybullet"], abs=0.1)
    slip = {kind: calibration.table_slip_force_N(kind) for kind in BACKENDS}
    assert slip["mujoco"] == pytest.approx(slip["pybullet"], rel=0.05)


def test_randomized_mujoco_platform_has_the_drawn_physics():
    sample = DynamicsSample(
        cube_mass_kg=0.11,
        cube_friction=0.7,
        tip_friction=0.4,
        joint_damping_Nms_per_rad=0.01,
        latency_steps=2,
        camera_delay_steps=100,
        position_noise_std_m=0.0,
    )
    platform = make_platform("mujoco", sample, keep_action_log=False)
    model = platform._platform.model
    cube = model.body("cube").id
    assert model.body_mass[cube] == pytest.approx(0.11)
    tip_geom = platform._platform._idx.tip_geoms[0]
    assert model.geom_friction[tip_geom, 0] == pytest.approx(0.7 * 0.4)  # the pair's μ
    assert model.dof_damping[0] == pytest.approx(0.01)
    assert platform._platform.camera_delay_steps == 100
    with pytest.raises(ValueError, match="known: pybullet, mujoco"):
        make_platform("gazebo", NOMINAL.sample(np.random.default_rng(0)))


def test_physics_defaults_are_pybullets_coefficients():
    physics = MujocoPhysics()
    assert physics.cube_friction * physics.tip_friction == pytest.approx(0.5)
    assert physics.cube_friction * physics.table_friction == pytest.approx(1.0)
    assert physics.cube_mass_kg == robot.CUBE_MASS_KG


def test_pd_gains_and_torque_safety_are_simfingers():
    from trifinger_hrl.platform import mujoco_batch

    finger = make_platform("pybullet").simfinger
    np.testing.assert_array_equal(mujoco_batch.PD_KP, finger.position_gains)
    np.testing.assert_array_equal(mujoco_batch.PD_KD, finger.velocity_gains)
    np.testing.assert_array_equal(mujoco_batch.SAFETY_KD, finger.safety_kd)
    assert mujoco_batch.MAX_MOTOR_TORQUE_NM == finger.max_motor_torque


def test_fingertip_sites_are_pinocchios_fingertips():
    import mujoco

    from trifinger_hrl.control.kinematics import TriFingerKinematics

    platform = MujocoTriFingerPlatform(keep_action_log=False)
    kinematics = TriFingerKinematics()
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(robot.JOINT_POS_LOW_RAD, robot.JOINT_POS_HIGH_RAD)
        platform.data.qpos[:9] = q
        mujoco.mj_kinematics(platform.model, platform.data)
        np.testing.assert_allclose(
            platform.tip_positions_world_m(), kinematics.tip_positions(q), atol=1e-6
        )


def _mesh_tip_in_site_frame() -> np.ndarray:
    """Finger 0's fingertip mesh vertices in its tip-site frame [m] (the mesh-tip model)."""
    import mujoco

    from trifinger_hrl.platform.mujoco_model import build_model

    model, idx = build_model(MujocoPhysics(tip_shape="mesh"))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    geom, site = idx.tip_geoms[0], idx.tip_sites[0]
    assert model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_MESH
    mesh = model.geom_dataid[geom]
    start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
    verts_world = (
        model.mesh_vert[start : start + count] @ data.geom_xmat[geom].reshape(3, 3).T
        + data.geom_xpos[geom]
    )
    return (verts_world - data.site_xpos[site]) @ data.site_xmat[site].reshape(3, 3)


def test_capsule_fingertip_covers_the_mesh_fingertip():
    """The capsule's hemisphere and side are the mesh's, to 0.1 mm; its top is rounded."""
    import mujoco

    from trifinger_hrl.platform.mujoco_model import (
        TIP_GEOM_NAMES,
        TIP_RADIUS_M,
        TIP_TOP_M,
        build_model,
    )

    verts = _mesh_tip_in_site_frame()
    assert verts[:, 2].min() == pytest.approx(-TIP_RADIUS_M, abs=1e-4)  # the hemisphere
    assert verts[:, 2].max() == pytest.approx(TIP_TOP_M, abs=1e-4)
    model, _ = build_model(MujocoPhysics(tip_shape="capsule"))
    tips = [model.geom(name) for name in TIP_GEOM_NAMES]
    assert all(tip.type[0] == mujoco.mjtGeom.mjGEOM_CAPSULE for tip in tips)
    half_length = tips[0].size[1]
    # distance of each mesh vertex from the capsule's axis segment, z ∈ [0, 2 · half_length]
    axis_z = np.clip(verts[:, 2], 0.0, 2 * half_length)
    distance = np.linalg.norm(verts - np.c_[np.zeros((len(verts), 2)), axis_z], axis=1)
    below_top = verts[:, 2] <= 2 * half_length
    assert distance[below_top].max() == pytest.approx(TIP_RADIUS_M, abs=1e-4)
    with pytest.raises(ValueError, match="tip_shape"):
        build_model(MujocoPhysics(tip_shape="sphere"))


def _excluded_geom_pairs(model, excluded_bodies):
    """The geom pairs of different bodies in ``excluded_bodies`` (world: the table and wall)."""
    geoms_of = {}
    for g in range(model.ngeom):
        geoms_of.setdefault(model.body(model.geom_bodyid[g]).name, []).append(g)
    return [(g1, g2) for a, b in excluded_bodies for g1 in geoms_of[a] for g2 in geoms_of[b]]


def _bodies_within(model, body_pairs, distance_m, n_samples, seed=0):
    """The pairs of ``body_pairs`` that come within ``distance_m`` of each other at some
    of ``n_samples`` joint configurations drawn over the joint limits (and 0.05 rad
    beyond).

    The distance is MuJoCo's own contact distance, from a copy of the model that tests
    only ``body_pairs``, with a margin of ``distance_m``: any contact it makes is a pair
    that close. (``mj_geomDistance`` reads 0 for some mesh pairs that are centimetres
    apart, so it cannot serve here.)"""
    import copy

    import mujoco

    from trifinger_hrl.platform.mujoco_model import assign_collision_bits

    probe = copy.deepcopy(model)
    probe.geom_margin[:] = distance_m
    probe.geom_gap[:] = 0.0
    partners = [0] * probe.nbody
    for a, b in body_pairs:
        a, b = probe.body(a).id, probe.body(b).id
        partners[a] |= 1 << b
        partners[b] |= 1 << a
    assign_collision_bits(probe, partners)
    data = mujoco.MjData(probe)
    rng = np.random.default_rng(seed)
    near = set()
    for _ in range(n_samples):
        data.qpos[:9] = rng.uniform(robot.JOINT_POS_LOW_RAD - 0.05, robot.JOINT_POS_HIGH_RAD + 0.05)
        mujoco.mj_fwdPosition(probe, data)
        for c in data.contact[: data.ncon]:
            bodies = (probe.geom_bodyid[c.geom1], probe.geom_bodyid[c.geom2])
            near.add(tuple(sorted(probe.body(b).name for b in bodies)))
    return near


def test_bodies_left_out_of_collisions_stay_a_centimetre_apart():
    """No pair MuJoCo skips comes within 1 cm (contacts need a pair closer than its
    margin, 2 mm), and the same probe does find two fingers' lower links that close."""
    from trifinger_hrl.platform.mujoco_model import NEVER_TOUCHING_BODIES, build_model

    model, _ = build_model()
    assert _bodies_within(model, NEVER_TOUCHING_BODIES, 0.01, 1500) == set()
    lower_links = ("finger_lower_link_0", "finger_lower_link_120")
    assert _bodies_within(model, [lower_links], 0.01, 300) == {lower_links}


def test_collision_filter_skips_exactly_the_excluded_pairs_and_changes_nothing(monkeypatch):
    import mujoco

    from trifinger_hrl.platform import mujoco_model

    model, idx = mujoco_model.build_model()
    excluded = set(_excluded_geom_pairs(model, mujoco_model.NEVER_TOUCHING_BODIES))
    for g1 in range(model.ngeom):
        for g2 in range(g1 + 1, model.ngeom):
            if model.geom_bodyid[g1] == model.geom_bodyid[g2]:
                continue
            tested = bool(
                model.geom_contype[g1] & model.geom_conaffinity[g2]
                or model.geom_contype[g2] & model.geom_conaffinity[g1]
            )
            assert tested == ((g1, g2) not in excluded and (g2, g1) not in excluded)
    monkeypatch.setattr(mujoco_model, "_filter_collisions", lambda model, excluded: None)
    unfiltered, _ = mujoco_model.build_model()
    assert np.all(unfiltered.geom_contype == 1)
    # the fingers swing while the cube falls onto the table: the same states, bit for bit
    datas = [mujoco.MjData(m) for m in (model, unfiltered)]
    rng = np.random.default_rng(1)
    for d, m in zip(datas, (model, unfiltered), strict=True):
        d.qpos[idx.cube_qpos + 2] = 0.1
        mujoco.mj_forward(m, d)
    for _ in range(20):
        torque = rng.uniform(-robot.TORQUE_LIMIT_NM, robot.TORQUE_LIMIT_NM, robot.N_JOINTS)
        for _ in range(25):
            for d, m in zip(datas, (model, unfiltered), strict=True):
                d.qfrc_applied[idx.joints] = torque
                mujoco.mj_step(m, d)
    assert datas[0].ncon > 0
    np.testing.assert_array_equal(datas[0].qpos, datas[1].qpos)
    np.testing.assert_array_equal(datas[0].qvel, datas[1].qvel)
