"""Domain randomization: draws stay in range and really change the simulator."""

import dataclasses
import re

import numpy as np
import pybullet
import pytest

from trifinger_hrl import robot
from trifinger_hrl.platform.command import JointCommand, to_platform_action
from trifinger_hrl.platform.factory import make_platform
from trifinger_hrl.platform.randomized import (
    HOLDABLE_RANDOMIZATION,
    NOMINAL,
    PERTURBED_DYNAMICS,
    TRAINING_RANDOMIZATION,
    DynamicsRanges,
    cube_mass_and_mu,
)


@pytest.mark.parametrize("ranges", [TRAINING_RANDOMIZATION, PERTURBED_DYNAMICS])
def test_draws_stay_within_their_ranges(ranges):
    rng = np.random.default_rng(0)
    samples = [ranges.sample(rng) for _ in range(300)]

    def within(values, bounds, scale=1.0):
        values = np.array(values)
        return np.all(values >= bounds[0] * scale - 1e-12) and np.all(
            values <= bounds[1] * scale + 1e-12
        )

    assert within([s.cube_mass_kg for s in samples], ranges.cube_mass_scale, robot.CUBE_MASS_KG)
    assert within([s.cube_friction for s in samples], ranges.cube_friction_scale)
    assert within([s.tip_friction for s in samples], ranges.tip_friction_scale, 0.5)
    assert within([s.joint_damping_Nms_per_rad for s in samples], ranges.joint_damping_Nms_per_rad)
    latency = {s.latency_steps for s in samples}
    delay = {s.camera_delay_steps for s in samples}
    assert min(latency) >= ranges.latency_steps[0] and max(latency) <= ranges.latency_steps[1]
    assert min(delay) >= ranges.camera_delay_steps[0]
    assert max(delay) <= ranges.camera_delay_steps[1]
    if ranges is TRAINING_RANDOMIZATION:  # the whole range is used, ends included
        assert latency == {0, 1, 2, 3} and min(delay) == 70 and max(delay) == 110


def test_holdable_cubes_have_a_tip_cube_friction_of_0_3_to_0_6():
    rng = np.random.default_rng(0)
    contacts = [cube_mass_and_mu(HOLDABLE_RANDOMIZATION.sample(rng)) for _ in range(2000)]
    mass_kg, mu = np.array(contacts).T
    assert 0.3 - 1e-12 <= mu.min() < 0.32 and 0.58 < mu.max() <= 0.6 + 1e-12
    assert mass_kg.max() <= 1.4 * robot.CUBE_MASS_KG + 1e-12
    # the shipped planners' ranges reach the cubes that cannot be held
    training = [cube_mass_and_mu(TRAINING_RANDOMIZATION.sample(rng)) for _ in range(2000)]
    assert np.array(training)[:, 1].min() < 0.2


def test_bad_ranges_are_rejected():
    with pytest.raises(ValueError, match="cube_mass_scale"):
        DynamicsRanges(cube_mass_scale=(1.2, 0.8))
    with pytest.raises(ValueError, match="position_noise_std_m"):
        DynamicsRanges(position_noise_std_m=-0.001)


def test_sample_changes_the_pybullet_world():
    sample = dataclasses.replace(
        TRAINING_RANDOMIZATION.sample(np.random.default_rng(1)),
        cube_mass_kg=0.11,
        cube_friction=0.7,
        tip_friction=0.4,
        joint_damping_Nms_per_rad=0.015,
        camera_delay_steps=75,
    )
    platform = make_platform("pybullet", sample)
    finger = platform.simfinger
    client = finger._pybullet_client_id
    mass, friction = pybullet.getDynamicsInfo(platform.cube._object_id, -1, client)[:2]
    assert mass == pytest.approx(0.11) and friction == pytest.approx(0.7)
    for link in finger.pybullet_tip_link_indices:
        assert pybullet.getDynamicsInfo(finger.finger_id, link, client)[1] == pytest.approx(0.4)
    assert platform._camera_delay_steps == 75


def _joint_speed_after_push(damping_Nms_per_rad: float) -> float:
    sample = dataclasses.replace(
        NOMINAL.sample(np.random.default_rng(0)), joint_damping_Nms_per_rad=damping_Nms_per_rad
    )
    platform = make_platform("pybullet", sample)
    torque = np.zeros(9)
    torque[0] = 0.2
    for _ in range(100):
        t = platform.append_desired_action(to_platform_action(platform, JointCommand(torque)))
    return abs(platform.get_robot_observation(t).velocity[0])


def test_joint_damping_slows_the_fingers():
    """PyBullet's joint-info table keeps the URDF value, so check the motion itself."""
    free, damped = _joint_speed_after_push(0.0), _joint_speed_after_push(0.02)
    assert damped < 0.95 * free


def test_latency_delays_the_applied_action():
    sample = dataclasses.replace(NOMINAL.sample(np.random.default_rng(0)), latency_steps=3)
    platform = make_platform("pybullet", sample)
    torques = [np.full(9, 0.01 * (i + 1)) for i in range(6)]
    applied = []
    for torque in torques:
        t = platform.append_desired_action(to_platform_action(platform, JointCommand(torque)))
        applied.append(np.asarray(platform.get_desired_action(t).torque))
    for i in range(3):  # the first three ticks hold
        np.testing.assert_allclose(applied[i], 0.0)
    for i in range(3, 6):
        np.testing.assert_allclose(applied[i], torques[i - 3])


def test_position_noise_has_its_sigma_unclipped_and_is_fixed_within_a_frame():
    sigma_m = 0.002
    sample = dataclasses.replace(
        NOMINAL.sample(np.random.default_rng(0)), position_noise_std_m=sigma_m
    )
    platform = make_platform("pybullet", sample)
    hold = to_platform_action(platform, JointCommand.hold())
    noise = {}
    for _ in range(6000):
        t = platform.append_desired_action(hold)
        seen = platform.get_camera_observation(t)
        true = platform.get_true_camera_observation(t)
        offset = seen.filtered_object_pose.position - true.filtered_object_pose.position
        noise.setdefault(true.cameras[0].timestamp, set()).add(tuple(np.round(offset, 12)))
    assert all(len(offsets) == 1 for offsets in noise.values())  # one draw per frame
    draws = np.array([next(iter(o)) for o in noise.values()])  # (frames, 3)
    assert len(draws) >= 59
    # σ per axis: the sample std of ~180 values is within 25 % of σ (a 4-sigma band)
    assert abs(draws.std() / sigma_m - 1.0) < 0.25
    # unclipped: a clip at σ would cap |offset| at σ; N(0, σ²) exceeds it for ~32 % of values
    assert np.mean(np.abs(draws) > sigma_m) > 0.15


def test_perturbed_episodes_draw_by_trajectory_seed():
    """Every policy meets the same perturbation on the same trajectory."""
    from trifinger_hrl.evaluation.evaluate import make_episode_platform

    def mass(seed):
        platform = make_episode_platform("perturbed", seed)
        return platform.sample.cube_mass_kg

    assert mass(3) == mass(3)
    assert mass(3) != mass(4)
    low, high = PERTURBED_DYNAMICS.cube_mass_scale
    assert low * robot.CUBE_MASS_KG <= mass(5) <= high * robot.CUBE_MASS_KG
    with pytest.raises(ValueError, match="dynamics must be one of nominal, perturbed or a"):
        make_episode_platform("windy", 0)


def test_a_ranges_file_reads_back_what_was_written(tmp_path):
    from trifinger_hrl.evaluation.dynamics import episode_dynamics
    from trifinger_hrl.platform.randomized import load_ranges, resolve_ranges

    path = tmp_path / "dr.json"
    ranges = dataclasses.replace(HOLDABLE_RANDOMIZATION, latency_steps=(2, 4))
    path.write_text(ranges.to_json())
    assert load_ranges(path) == ranges and resolve_ranges(str(path)) == ranges
    assert resolve_ranges("holdable") == HOLDABLE_RANDOMIZATION
    # each seed draws from the file's ranges, the same draw every time
    first, again = episode_dynamics(str(path), 7), episode_dynamics(str(path), 7)
    assert first == again and 2 <= first.latency_steps <= 4
    assert episode_dynamics(str(path), 8) != first


@pytest.mark.parametrize(
    "text, message",
    [
        (None, "cannot read the ranges file"),
        ("{not json", "not JSON"),
        ("[1, 2]", "must hold a JSON object"),
        ('{"cube_mass_scale": [1, 2]}', "fields missing: cube_friction_scale"),
        ("EXTRA", "unknown: colour"),
        ("MASS=[1.2, 0.8]", "cube_mass_scale must be a range"),
        ('MASS="heavy"', "cube_mass_scale must be a [low, high] pair"),
        ("LATENCY=[0.5, 2]", "latency_steps must be a [low, high] pair"),
        ("NOISE=[0.001]", "position_noise_std_m must be a number"),
    ],
)
def test_a_bad_ranges_file_gets_a_one_line_error_naming_it(tmp_path, text, message):
    import json

    from trifinger_hrl.platform.randomized import RangesFileError, load_ranges

    path = tmp_path / "dr.json"
    good = json.loads(TRAINING_RANDOMIZATION.to_json())
    if text == "EXTRA":
        text = json.dumps({**good, "colour": "red"})
    elif text is not None and "=" in text and not text.startswith("{"):
        key, value = text.split("=", 1)
        field = {"MASS": "cube_mass_scale", "LATENCY": "latency_steps"}.get(
            key, "position_noise_std_m"
        )
        text = json.dumps({**good, field: json.loads(value)})
    if text is not None:
        path.write_text(text)
    with pytest.raises(RangesFileError, match=re.escape(message)) as error:
        load_ranges(path)
    assert str(path) in str(error.value) and "\n" not in str(error.value)


def test_evaluate_and_train_refuse_a_bad_ranges_file_before_any_episode(tmp_path, capsys):
    from trifinger_hrl.cli import EXIT_BAD_INPUT, main

    bad = tmp_path / "dr.json"
    bad.write_text('{"cube_mass_scale": [1, 2]}')
    args = ["--n", "1", "--no-replay", "--workers", "1", "--out", str(tmp_path / "e")]
    assert main(["evaluate", "--dynamics", str(bad), *args]) == EXIT_BAD_INPUT
    assert "fields missing" in capsys.readouterr().err
    assert main(["evaluate", "--dynamics", "windy", *args]) == EXIT_BAD_INPUT
    assert "or a ranges file" in capsys.readouterr().err
    out = tmp_path / "run"
    assert main(["train", "--dr-ranges", str(bad), "--out", str(out)]) == EXIT_BAD_INPUT
    assert "fields missing" in capsys.readouterr().err
    assert not (tmp_path / "e").exists() and not out.exists()
