"""Drops, recovery times and time not carrying from a policy's phase changes."""

import pytest

from trifinger_hrl.evaluation.recovery import recovery_stats


def test_an_episode_without_drops_only_misses_the_first_grasp():
    changes = [(0.0, "approach"), (1.4, "grasp"), (1.7, "carry")]
    stats = recovery_stats(changes, episode_s=120.0)
    assert stats.drops == 0 and stats.recovery_s == () and stats.unrecovered == 0
    assert stats.not_carrying_s == pytest.approx(1.7)
    assert stats.max_recovery_s is None


def test_each_drop_is_timed_until_carrying_again():
    changes = [
        (0.0, "approach"),
        (1.4, "grasp"),
        (1.7, "carry"),
        (30.0, "release"),
        (31.0, "approach"),
        (32.4, "grasp"),
        (32.7, "carry"),
        (80.0, "release"),
        (80.5, "approach"),
        (81.9, "grasp"),
        (82.2, "carry"),
    ]
    stats = recovery_stats(changes, episode_s=120.0)
    assert stats.drops == 2 and stats.unrecovered == 0
    assert stats.recovery_s == pytest.approx((2.7, 2.2))
    assert stats.max_recovery_s == pytest.approx(2.7)
    assert stats.not_carrying_s == pytest.approx(1.7 + 2.7 + 2.2)


def test_a_drop_the_episode_never_recovers_from_is_counted():
    changes = [(0.0, "approach"), (1.7, "carry"), (100.0, "release"), (101.0, "approach")]
    stats = recovery_stats(changes, episode_s=120.0)
    assert stats.drops == 1 and stats.unrecovered == 1 and stats.recovery_s == ()
    assert stats.not_carrying_s == pytest.approx(1.7 + 20.0)


def test_a_policy_without_phases_never_carries():
    stats = recovery_stats([], episode_s=10.0)
    assert stats.drops == 0 and stats.not_carrying_s == pytest.approx(10.0)
