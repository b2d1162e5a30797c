"""Drops, recovery times and time not carrying from a policy's phase changes; when drops came."""

import dataclasses

import numpy as np
import pytest

from trifinger_hrl.diagnostics.drop_timing import DropTimingError, drop_timing, timing_table
from trifinger_hrl.evaluation.analysis import CostBreakdown, SegmentRecord
from trifinger_hrl.evaluation.recovery import recovery_stats
from trifinger_hrl.evaluation.report import EpisodeReport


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


def _episode(phase_changes, goal_starts_s, index=0):
    """An episode report with these phase changes and goals switching at these times."""
    segments = tuple(
        SegmentRecord(k, (0.0, 0.0, 0.07), None if k == 0 else 0.07, int(s * 1000), 10_000, 0.0, 0)
        for k, s in enumerate(goal_starts_s)
    )
    return EpisodeReport(
        index=index,
        seed=index,
        score=0.0,
        steps=120_000,
        paper_reward=0.0,
        replay_verified=None,
        replay_score=None,
        replay_message="",
        wall_s=0.0,
        replay_wall_s=0.0,
        commands_over_limits=0,
        drops=0,
        cost=CostBreakdown(0.0, 0.0, 0.0, 0.0, 0.0),
        action_log="",
        plot="",
        segments=segments,
        recovery=recovery_stats(phase_changes, episode_s=120.0),
    )


def test_drops_are_told_apart_by_when_they_came():
    changes = [
        (0.0, "approach"),
        (1.7, "carry"),
        (35.6, "release"),  # 5.6 s into goal 1: a carry
        (36.1, "approach"),
        (38.0, "carry"),
        (38.4, "release"),  # 0.4 s after carrying again: a re-lift, and a repeat at goal 1
        (38.9, "approach"),
        (41.0, "carry"),
        (45.0, "release"),  # 5 s into goal 2, 4 s after carrying again: a carry
        (45.5, "approach"),
        (47.5, "carry"),
        (50.3, "release"),  # 0.3 s after the switch to goal 3: a move
        (50.8, "approach"),
        (59.8, "carry"),
        (60.2, "release"),  # both a re-lift and just after a switch: a re-lift comes first
        (60.7, "approach"),
    ]
    timing = drop_timing([_episode(changes, (0.0, 30.0, 40.0, 50.0, 60.0))])
    assert (timing.carry, timing.relift, timing.move, timing.repeats) == (2, 2, 1, 1)
    assert timing.drops == 5 and timing.episodes == 1
    table = timing_table(timing, "t")
    assert "| on a re-lift (within 1 s of carrying again after a drop) | 2 | 2.00 | 40 % |" in table
    assert "| all | 5 | 5.00 | 100 % |" in table


def test_drop_timing_needs_segments_and_recovery():
    old = dataclasses.replace(_episode([(0.0, "approach")], (0.0,)), recovery=None)
    with pytest.raises(DropTimingError, match="run the evaluation again"):
        drop_timing([old])


def test_two_runs_are_paired_by_seed_and_a_small_difference_is_a_tie():
    from trifinger_hrl.evaluation.paired import (
        PairingError,
        comparison_table,
        paired_comparison,
        seed_ranges,
    )

    def episode(seed):
        return _episode([(0.0, "approach")], [0.0], seed)

    def run(scores, drops=0, first_seed=0):
        return [
            dataclasses.replace(episode(first_seed + i), score=s, drops=drops)
            for i, s in enumerate(scores)
        ]

    base = run([-1000.0, -2000.0, -3000.0, -4000.0])
    # the new run in another order, one seed more: only seeds 0–3 pair up
    better = list(reversed(run([-900.0, -1890.0, -2910.0, -3880.0, -50.0], drops=1)))
    comparison = paired_comparison(base, better)
    assert comparison.seeds == (0, 1, 2, 3)
    assert comparison.difference == pytest.approx(105.0)  # 100, 110, 90, 120
    assert comparison.difference_se == pytest.approx(np.std([100, 110, 90, 120], ddof=1) / 2)
    assert comparison.verdict == "better"
    assert comparison.new.drops_per_episode == 1.0 and comparison.base.worst == -4000.0
    assert comparison.drops_difference == 1.0 and comparison.drops_difference_se == 0.0
    assert "paired drops per episode (new − base): +1.00 ± 0.00" in comparison_table(
        comparison, "a", "b"
    )
    noisy = run([-500.0, -2500.0, -2900.0, -4100.0])  # +500, −500, +100, −100
    assert paired_comparison(base, noisy).verdict == "tie"
    assert "tie" in comparison_table(paired_comparison(base, noisy), "a", "b")
    assert seed_ranges([1000, 3, 0, 1, 1001, 2, 7]) == "0–3, 7, 1000–1001"
    with pytest.raises(PairingError, match="share 0 trajectory seed"):
        paired_comparison(base, run([-1.0, -2.0], first_seed=10))
    with pytest.raises(PairingError, match="appears twice"):
        paired_comparison(base + base[:1], better)
