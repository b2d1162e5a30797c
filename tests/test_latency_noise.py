"""Command latency and frame noise over arrays of episodes (``platform.latency_noise``)."""

import numpy as np
import pytest

from trifinger_hrl.platform.latency_noise import CommandLatency, FrameNoise, hold_action


def test_each_episode_applies_the_action_of_its_own_latency_earlier():
    latency = CommandLatency([0, 2, 1])
    hold_torque, hold_position = hold_action()
    for k in range(6):
        torque = np.full((3, 9), float(k)) + np.arange(3)[:, None] * 100.0
        position = -torque
        applied_torque, applied_position = latency.push(k, torque, position)
        for i, lag in enumerate((0, 2, 1)):
            if k < lag:  # nothing appended that long ago: the hold
                np.testing.assert_array_equal(applied_torque[i], hold_torque)
                np.testing.assert_array_equal(applied_position[i], hold_position)
            else:
                assert applied_torque[i, 0] == k - lag + 100.0 * i
                assert applied_position[i, 0] == -(k - lag + 100.0 * i)


def test_no_latency_passes_the_actions_through_and_bad_latency_is_refused():
    latency = CommandLatency([0, 0])
    torque, position = np.ones((2, 9)), np.zeros((2, 9))
    assert not latency.delays and latency.push(0, torque, position)[0] is torque
    with pytest.raises(ValueError, match="≥ 0"):
        CommandLatency([1, -1])


def test_noise_is_one_draw_per_new_frame_from_each_episodes_seed_unclipped():
    noise = FrameNoise([7, None], [0.002, 0.0])
    position = np.zeros((2, 3))
    first = noise.observe(position, np.array([0.0, 0.0]))
    again = noise.observe(position, np.array([0.0, 0.0]))  # the same frame: the same offset
    new = noise.observe(position, np.array([0.1, 0.1]))
    rng = np.random.default_rng(7)
    np.testing.assert_array_equal(first[0], rng.normal(0.0, 0.002, 3))
    np.testing.assert_array_equal(again, first)
    np.testing.assert_array_equal(new[0], rng.normal(0.0, 0.002, 3))
    assert np.all(first[1] == 0.0) and np.all(new[1] == 0.0)  # no seed: no noise
    draws = FrameNoise([3], [0.002])
    offsets = [draws.observe(np.zeros((1, 3)), np.array([t]))[0] for t in range(4000)]
    assert np.std(offsets) == pytest.approx(0.002, rel=0.05)
    assert np.abs(offsets).max() > 3 * 0.002  # not clipped at the usual bounds
