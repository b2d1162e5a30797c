"""The batched MuJoCo platform is N scalar MuJoCo platforms, bit for bit."""

import dataclasses

import numpy as np
import pytest

from trifinger_hrl import robot
from trifinger_hrl.platform import make_platform
from trifinger_hrl.platform.mujoco_batch import PUSH_SENSOR_NO_CONTACT, BatchedMujocoPlatform
from trifinger_hrl.platform.randomized import DynamicsSample

SAMPLES = (
    DynamicsSample(
        cube_mass_kg=0.08,
        cube_friction=0.7,
        tip_friction=0.55,
        joint_damping_Nms_per_rad=0.0,
        latency_steps=0,
        camera_delay_steps=70,
        position_noise_std_m=0.002,
        noise_seed=11,
    ),
    DynamicsSample(
        cube_mass_kg=0.11,
        cube_friction=0.9,
        tip_friction=0.35,
        joint_damping_Nms_per_rad=0.015,
        latency_steps=2,
        camera_delay_steps=110,  # ≥ 100: frames are taken off the 10 Hz grid
        position_noise_std_m=0.001,
        noise_seed=12,
    ),
    DynamicsSample(
        cube_mass_kg=0.094,
        cube_friction=0.6,
        tip_friction=0.5,
        joint_damping_Nms_per_rad=0.005,
        latency_steps=3,
        camera_delay_steps=100,
        position_noise_std_m=0.0,
        noise_seed=13,
    ),
)
# finger 0 sweeps its tip through the cube (it moves ~2 cm), finger 1 half-way
SWEEP_RAD = np.concatenate([[0.3, -0.4, 0.4], [0.15, -0.2, 0.2], [0.0, 0.0, 0.0]])


ROBOT_FIELDS = ("position", "velocity", "torque", "tip_force")
CAMERA_FIELDS = ("position", "orientation", "timestamp", "confidence")
RECORD_KEYS = tuple(
    [tag + field for tag in ("", "next_") for field in ROBOT_FIELDS]
    + [tag + field for tag in ("noisy_", "true_") for field in CAMERA_FIELDS]
)


def action(k: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The (N, 9) torques and targets of tick ``k``: a hold, then sweeps with torques.

    Episode 1 is torque-controlled (no targets) for ticks 700–799 and episode 2 has no
    target for finger 2 in ticks 500–899; both then send some torques of −0.0. So do
    episodes 0 (no targets) and 3 (none for finger 2) at tick 0, where q̇ = 0 leaves the
    sign of a zero torque visible.
    """
    position = np.tile(robot.JOINT_POS_DEFAULT_RAD, (n, 1))
    torque = np.zeros((n, robot.N_JOINTS))
    if k == 0:
        position[0] = np.nan
        torque[0] = -0.0
        if n > 3:
            position[3, 6:] = np.nan
            torque[3] = -0.0
    if k < 100:
        return torque, position
    for i in range(n):
        u = 0.5 - 0.5 * np.cos(2 * np.pi * (k - 100 + 150 * i) / 1000)
        position[i] += SWEEP_RAD * u
        torque[i] = 0.03 * np.sin(np.arange(robot.N_JOINTS) + k / 40 + i)
    if n > 1 and 700 <= k < 800:
        position[1] = np.nan
        torque[1, ::3] = -0.0
    if n > 2 and 500 <= k < 900:
        position[2, 6:] = np.nan
        torque[2, 6:8] = -0.0
    return torque, position


def camera_seen(k: int) -> bool:
    """Whether tick ``k`` reads the camera (not for 250 ticks: frames pass unseen)."""
    return not 400 <= k < 650


def scalar_record(samples, n_ticks: int) -> dict:
    """Per tick and episode, what scalar ``make_platform("mujoco", …)`` platforms report."""
    platforms = [make_platform("mujoco", sample, keep_action_log=False) for sample in samples]
    record = {key: [] for key in RECORD_KEYS}
    n = len(samples)
    for k in range(n_ticks):
        torque, position = action(k, n)
        rows = {key: [] for key in RECORD_KEYS}
        for i, platform in enumerate(platforms):
            t = platform.append_desired_action(platform.Action(torque[i], position[i]))
            for tag, when in (("", t), ("next_", t + 1)):
                observation = platform.get_robot_observation(when)
                rows[tag + "position"].append(observation.position)
                rows[tag + "velocity"].append(observation.velocity)
                rows[tag + "torque"].append(observation.torque)
                rows[tag + "tip_force"].append(observation.tip_force)
            if camera_seen(k):
                noisy = platform.get_camera_observation(t)
                true = noisy if samples[i] is None else platform.get_true_camera_observation(t)
                for tag, camera in (("noisy_", noisy), ("true_", true)):
                    pose = camera.filtered_object_pose
                    rows[tag + "position"].append(pose.position)
                    rows[tag + "orientation"].append(pose.orientation)
                    rows[tag + "timestamp"].append(camera.cameras[0].timestamp)
                    rows[tag + "confidence"].append(pose.confidence)
        for key, values in rows.items():
            if values:
                record[key].append(np.array(values, dtype=float))
    return {key: np.array(values) for key, values in record.items()}


def batch_record(samples, n_ticks: int, rows=slice(None)) -> dict:
    """The same record from one ``BatchedMujocoPlatform`` (given ``rows`` of the actions)."""
    platform = BatchedMujocoPlatform(samples[rows])
    record = {key: [] for key in RECORD_KEYS}
    for k in range(n_ticks):
        torque, position = action(k, len(samples))
        t = platform.step(torque[rows], position[rows])
        assert t == k == platform.t
        for tag, when in (("", t), ("next_", t + 1)):
            observation = platform.robot_observation(when)
            record[tag + "position"].append(observation.position_rad)
            record[tag + "velocity"].append(observation.velocity_radps)
            record[tag + "torque"].append(observation.torque_Nm)
            record[tag + "tip_force"].append(observation.tip_force)
        if camera_seen(k):
            cameras = (platform.camera_observation(t), platform.true_camera_observation(t))
            for tag, camera in zip(("noisy_", "true_"), cameras, strict=True):
                record[tag + "position"].append(camera.position_m)
                record[tag + "orientation"].append(camera.orientation_xyzw)
                record[tag + "timestamp"].append(camera.timestamp_s)
                record[tag + "confidence"].append(camera.confidence)
    return {key: np.array(values) for key, values in record.items()}


def assert_bitwise_equal(expected: dict, actual: dict) -> None:
    """Equal bit for bit (the signs of zeros included), else the first differing tick."""
    for key in RECORD_KEYS:
        a, b = expected[key], actual[key]
        assert a.shape == b.shape, (key, a.shape, b.shape)
        same = a.view(np.uint64) == b.view(np.uint64)
        if not same.all():
            tick, episode = np.argwhere(~same)[0][:2]
            pytest.fail(f"{key} differs first at tick {tick}, episode {episode}")


def test_each_episode_is_the_scalar_platform_bit_for_bit():
    samples = (*SAMPLES, None)
    n_ticks = 1500
    expected = scalar_record(samples, n_ticks)
    actual = batch_record(samples, n_ticks)
    assert_bitwise_equal(expected, actual)
    # the run did exercise contacts, a moving cube, new frames and noise
    assert (actual["next_tip_force"] > PUSH_SENSOR_NO_CONTACT + 1e-3).any()
    true = actual["true_position"]
    assert np.ptp(true[:, 0, :2], axis=0).max() > 0.005
    assert len(np.unique(actual["true_timestamp"][:, 1])) >= 10
    noise = actual["noisy_position"] - true
    assert np.all(noise[:, 2] == 0) and np.all(noise[:, 3] == 0)  # σ = 0, nominal
    assert np.abs(noise[:, 0]).max() > 1e-4


def test_an_episode_does_not_depend_on_its_batch():
    twin = dataclasses.replace(SAMPLES[1], latency_steps=1, noise_seed=5)
    samples = (SAMPLES[0], None, SAMPLES[1], twin)  # the twins share one model
    platform = BatchedMujocoPlatform(samples)
    assert platform.models[2] is platform.models[3]
    assert platform.models[0] is not platform.models[2]
    assert len({id(d) for d in platform.datas}) == 4
    n_ticks = 400
    together = batch_record(samples, n_ticks)
    for i in range(len(samples)):
        alone = batch_record(samples, n_ticks, slice(i, i + 1))
        assert_bitwise_equal(alone, {key: value[:, i : i + 1] for key, value in together.items()})


def test_observations_keep_their_values_and_time_indices_are_checked():
    platform = BatchedMujocoPlatform((SAMPLES[1], None))
    with pytest.raises(ValueError, match="less than zero"):
        platform.robot_observation(-1)
    first = platform.robot_observation(0)  # before any step: the initial state
    np.testing.assert_array_equal(first.position_rad[1], robot.JOINT_POS_DEFAULT_RAD)
    np.testing.assert_array_equal(first.torque_Nm, 0.0)
    camera = platform.camera_observation(0)
    kept = {name: getattr(camera, name).copy() for name in ("position_m", "timestamp_s")}
    for k in range(300):
        t = platform.step(*action(k, 2))
    assert t == 299
    with pytest.raises(ValueError, match="current step or the next"):
        platform.robot_observation(t + 2)
    with pytest.raises(ValueError, match="current step or the next"):
        platform.camera_observation(t - 1)
    for name, value in kept.items():
        np.testing.assert_array_equal(getattr(camera, name), value)
    observation = platform.robot_observation(t)
    with pytest.raises(ValueError, match="read-only"):
        observation.position_rad[0, 0] = 1.0
    assert platform.get_timestamp_ms(t) == pytest.approx(299.0)


def test_actions_of_the_wrong_shape_or_not_finite_are_refused():
    platform = BatchedMujocoPlatform((None, None))
    torque = np.zeros((2, 9))
    position = np.tile(robot.JOINT_POS_DEFAULT_RAD, (2, 1))
    with pytest.raises(ValueError, match=r"shape \(2, 9\).*got \(2, 8\) and \(2, 9\)"):
        platform.step(torque[:, :8], position)
    with pytest.raises(ValueError, match=r"shape \(2, 9\).*got \(2, 9\) and \(9,\)"):
        platform.step(torque, position[0])
    with pytest.raises(ValueError, match="one row per episode"):
        platform.step(torque[:1], position[:1])
    bad = torque.copy()
    bad[1, 4] = np.nan
    with pytest.raises(ValueError, match=r"torque_Nm must be finite.*episode\(s\) \[1\]"):
        platform.step(bad, position)
    bad[1, 4] = np.inf
    with pytest.raises(ValueError, match="torque_Nm must be finite"):
        platform.step(bad, position)
    target = position.copy()
    target[0, 2] = -np.inf
    with pytest.raises(ValueError, match=r"position_rad .* inf in episode\(s\) \[0\]"):
        platform.step(torque, target)
    assert platform.t == -1  # nothing was applied
    target[0] = np.nan  # NaN: no target, allowed
    assert platform.step(torque, target) == 0
    with pytest.raises(ValueError, match="at least one episode"):
        BatchedMujocoPlatform(())
