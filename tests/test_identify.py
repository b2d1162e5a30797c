"""``identify``: the camera's and the tracker's figures from tick logs, checked on
synthetic logs whose truth is known."""

import numpy as np
import pytest

from trifinger_hrl import robot
from trifinger_hrl.control.finger_chain import ClosedFormKinematics
from trifinger_hrl.diagnostics.identify import IdentifyError, identify

NOISE_STD_M = np.array([0.002, 0.003, 0.0015])
DELAY_STEPS = 90
MISDETECT_EVERY = 50  # one frame in 50 (2 %) 3 cm off
DROPOUTS_S = ((30.0, 31.0), (45.0, 46.0))


def synthetic_log(n_steps=60_000, seed=0, noise=NOISE_STD_M, misdetect=True, dropouts=True):
    """A tick log of a camera watching a cube: a frame every 100 steps, published
    ``DELAY_STEPS`` later. For 3 s the cube rests on the table while the fingers
    approach; then it is carried, rigidly offset from the fingertips' centroid, while
    the joints swing slowly."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_steps)
    swing = 0.2 * np.sin(2 * np.pi * t / 20_000)[:, None]
    q = robot.JOINT_POS_DEFAULT_RAD + swing
    velocity = np.gradient(q, axis=0) * 1000
    n_frames = n_steps // 100
    capture = np.arange(n_frames) * 100
    carried = capture >= 3000
    true = np.tile([0.0, 0.0, 0.0325], (n_frames, 1))
    centroid = ClosedFormKinematics().tip_positions(q[capture[carried]]).mean(axis=1)
    true[carried] = centroid + [0.0, 0.0, -0.02]
    seen_pos = true + rng.normal(0.0, 1.0, (n_frames, 3)) * noise
    confidence = np.ones(n_frames)
    if misdetect:
        bad = np.arange(7, n_frames, MISDETECT_EVERY)
        angle = rng.uniform(0, 2 * np.pi, len(bad))
        seen_pos[bad, 0] += 0.03 * np.cos(angle)
        seen_pos[bad, 1] += 0.03 * np.sin(angle)
        confidence[bad] = 0.3
    log_pos = np.zeros((n_steps, 3))
    log_stamp = np.zeros(n_steps)
    log_conf = np.zeros(n_steps)
    for k in range(n_frames):
        rows = slice(capture[k] + DELAY_STEPS, n_steps)
        log_pos[rows], log_stamp[rows] = seen_pos[k], capture[k] / 1000
        log_conf[rows] = confidence[k]
    if dropouts:
        for start, end in DROPOUTS_S:
            lost = (t >= start * 1000 + DELAY_STEPS) & (t < end * 1000 + DELAY_STEPS)
            log_conf[lost] = 0.0
    status = np.where(t < 3000 + DELAY_STEPS, 0, 1).astype(np.int16)
    return {
        "t": t,
        "robot_position": q,
        "robot_velocity": velocity,
        "object_position": log_pos,
        "object_timestamp": log_stamp,
        "object_confidence": log_conf,
        "status": status,
        "status_names": np.array(["approach", "carry"]),
    }


def test_the_figures_of_a_known_tracker_are_recovered():
    found = identify([synthetic_log()])
    assert found.frame_period_s.value == pytest.approx(0.1)
    assert found.delay_s.value == pytest.approx(DELAY_STEPS / 1000)
    for estimate, truth in zip(found.noise_std_m, NOISE_STD_M, strict=True):
        assert estimate.value == pytest.approx(truth, rel=0.25)
        assert estimate.low <= truth <= estimate.high
    rate = found.misdetection_rate
    assert 0.02 / 1.5 <= rate.value <= 0.02 * 1.5 and rate.low <= 0.02 <= rate.high
    assert found.misdetection_size_m.value == pytest.approx(0.03, rel=0.25)
    assert found.dropouts == 2
    assert found.dropout_mean_s.value == pytest.approx(1.0, abs=0.11)
    markdown = found.markdown()
    assert "| noise σ, y [mm] | 3." in markdown and "| dropouts | 2 |" in markdown


def test_a_clean_tracker_has_no_misdetections_and_no_dropouts():
    found = identify([synthetic_log(misdetect=False, dropouts=False, seed=1)])
    assert found.misdetection_rate.value == 0.0 and found.dropouts == 0
    assert found.misdetection_size_m.value is None and "fewer than 3" in (
        found.misdetection_size_m.not_identifiable
    )
    assert found.dropout_mean_s.value is None


def test_two_logs_pool_their_frames():
    one = identify([synthetic_log(seed=2)])
    both = identify([synthetic_log(seed=2), synthetic_log(seed=3)])
    assert both.frames == 2 * one.frames and both.logs == 2
    assert both.noise_std_m[0].samples > one.noise_std_m[0].samples


def test_a_log_without_frames_is_refused_and_a_short_one_is_not_identifiable():
    log = synthetic_log(n_steps=3000)
    log["object_confidence"][:] = 0.0
    with pytest.raises(IdentifyError, match="no usable camera frame"):
        identify([log])
    short = identify([synthetic_log(n_steps=600, dropouts=False, misdetect=False)])
    assert short.frame_period_s.value is None and "fewer than 10" in (
        short.frame_period_s.not_identifiable
    )
    assert all(e.value is None for e in short.noise_std_m)
    assert "not identifiable" in short.markdown()


def test_nan_rows_are_skipped_not_counted():
    log = synthetic_log(seed=4, dropouts=False)
    log["object_position"][5_000:5_400] = np.nan  # four frames' worth of broken poses
    log["robot_position"][40_000:40_050] = np.nan  # and broken joint readings
    found = identify([log])
    assert found.dropouts == 1 and found.dropout_mean_s.value is None  # one gap, no mean
    for estimate, truth in zip(found.noise_std_m, NOISE_STD_M, strict=True):
        assert estimate.value == pytest.approx(truth, rel=0.25)


def test_the_command_writes_the_report_and_refuses_a_missing_log(tmp_path, capsys):
    from trifinger_hrl.cli import EXIT_BAD_INPUT, main
    from trifinger_hrl.runtime.tick_log import LOG_FIELDS

    log = synthetic_log(n_steps=20_000, seed=5)
    n = len(log["t"])
    full = {name: log.get(name, np.zeros((n, 9))) for name in LOG_FIELDS}
    np.savez(tmp_path / "run_log.npz", **full)
    assert main(["identify", str(tmp_path / "run_log.npz"), "--out", str(tmp_path / "id")]) == 0
    assert "| frame period [ms] | 100.0" in (tmp_path / "id" / "identify.md").read_text()
    assert (tmp_path / "id" / "identify.json").is_file()
    # no torques in this log: the motors and the mass are not identifiable, and the
    # ranges keep the training ones for them, but take the camera's delay
    from trifinger_hrl.platform.randomized import TRAINING_RANDOMIZATION, load_ranges

    report = (tmp_path / "id" / "identify.md").read_text()
    assert "latency beyond the loop's one tick [ms]: not identifiable" in report
    ranges = load_ranges(tmp_path / "id" / "dr.json")
    assert ranges.camera_delay_steps == (DELAY_STEPS - 10, DELAY_STEPS + 10)
    assert ranges.cube_mass_scale == TRAINING_RANDOMIZATION.cube_mass_scale
    assert ranges.latency_steps == TRAINING_RANDOMIZATION.latency_steps
    assert "- cube_mass_scale: the training range" in report
    capsys.readouterr()
    assert main(["identify", str(tmp_path / "none.npz")]) == EXIT_BAD_INPUT
    assert "log not found" in capsys.readouterr().err
