"""``identify``'s motors: command latency and torque tracking, on synthetic logs whose
latency and gains are known."""

import numpy as np
import pytest

from trifinger_hrl import robot
from trifinger_hrl.diagnostics.identify_motors import identify_motors

KP = np.array([15.0, 15.0, 9.0] * 3)
KD = np.array([0.58, 1.08, 0.54] * 3)
GAIN = np.array([1.0, 0.95, 1.05] * 3)


def motor_log(latency_ticks=3, n_steps=20_000, seed=0, targets=True, noise_Nm=0.002):
    """Joints that wander smoothly, commands of feed-forward torque and targets near the
    joints; the applied torque follows the command ``1 + latency_ticks`` rows later."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_steps)

    def wander(scale):
        phases = rng.uniform(0, 2 * np.pi, (3, 9))
        periods = np.array([2.1, 5.3, 11.9])[:, None] * 1000
        return scale * np.sin(2 * np.pi * t[:, None, None] / periods + phases).sum(axis=1)

    q = robot.JOINT_POS_DEFAULT_RAD + wander(0.03)
    dq = np.gradient(q, axis=0) * 1000
    sent = wander(0.03)
    target = q + wander(0.004) if targets else np.full((n_steps, 9), np.nan)
    lag = 1 + latency_ticks
    applied = np.zeros((n_steps, 9))
    pd = KP * np.nan_to_num(target[:-lag] - q[lag:]) if targets else 0.0
    applied[lag:] = GAIN * sent[:-lag] + pd - KD * dq[lag:]
    applied += rng.normal(0.0, noise_Nm, applied.shape)
    return {
        "robot_position": q,
        "robot_velocity": dq,
        "robot_torque": applied,
        "command_torque": sent,
        "command_position": target,
    }


def test_a_known_latency_and_known_gains_are_recovered():
    found = identify_motors([motor_log()])
    assert found.latency_s.value == pytest.approx(0.003)
    for estimates, truth in (
        (found.torque_gain, GAIN[:3]),
        (found.position_gain_Nm_per_rad, KP[:3]),
        (found.velocity_gain_Nms_per_rad, KD[:3]),
    ):
        for estimate, value in zip(estimates, truth, strict=True):
            assert estimate.low <= value <= estimate.high
            assert estimate.value == pytest.approx(value, rel=0.02)
    assert found.tracking_error_Nm == pytest.approx(0.002, rel=0.1)
    assert "| k_p [N·m/rad] | 15.00" in found.markdown()


def test_a_torque_only_log_has_no_position_gain():
    found = identify_motors([motor_log(latency_ticks=0, targets=False, seed=1)])
    assert found.latency_s.value == 0.0
    assert all(e.value is None for e in found.position_gain_Nm_per_rad)
    assert found.torque_gain[1].value == pytest.approx(0.95, rel=0.02)


def test_a_short_or_broken_log_is_not_identifiable():
    found = identify_motors([motor_log(n_steps=100)])
    assert found.latency_s.value is None and found.tracking_error_Nm is None
    assert "not identifiable" in found.markdown()
    log = motor_log(seed=2)
    log["robot_torque"][5_000:6_000] = np.nan
    log["command_torque"][9_000:9_010] = np.inf
    assert identify_motors([log]).latency_s.value == pytest.approx(0.003)
