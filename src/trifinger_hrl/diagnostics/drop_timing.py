"""When the cube is lost: each drop of an evaluation against the goal switch before it
and the carry it ended.

A drop's time is when the skills detected it (``RecoveryStats.drop_s``, the start of the
release), which comes after the slip itself by up to a camera frame and its delay. Each
drop falls in the first of these groups that fits:

- **re-lift**: within ``WINDOW_S`` of carrying again after the episode's previous drop
  (the new grasp lost the cube as it lifted it);
- **move**: within ``WINDOW_S`` after a goal switch (the carry between two goals);
- **carry**: any other time.

Repeats are the drops after the first one while the same goal is active.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from trifinger_hrl import robot
from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.evaluation.report import EpisodeReport

WINDOW_S = 1.0


class DropTimingError(TrifingerHrlError, ValueError):
    """A report whose episodes do not record their drops' times."""


@dataclass(frozen=True)
class DropTiming:
    """Drops of a set of episodes, by when they came."""

    episodes: int
    relift: int
    move: int
    carry: int
    repeats: int

    @property
    def drops(self) -> int:
        return self.relift + self.move + self.carry


def drop_timing(episodes: Sequence[EpisodeReport]) -> DropTiming:
    """Count the drops of ``episodes`` (reports with segments and recovery stats)."""
    relift = move = carry = repeats = 0
    for episode in episodes:
        if episode.recovery is None or not episode.segments:
            raise DropTimingError(
                f"episode {episode.index} records no drop times or goal segments "
                "(a report older than they are); run the evaluation again"
            )
        starts_s = [s.start_step * robot.CONTROL_DT_S for s in episode.segments]
        drop_s, recovery_s = episode.recovery.drop_s, episode.recovery.recovery_s
        dropped_in_segment: set[int] = set()
        for i, time_s in enumerate(drop_s):
            # every drop but the last was recovered, so drop i − 1 has its recovery time
            carrying_again_s = drop_s[i - 1] + recovery_s[i - 1] if i else None
            segment = max(k for k, start_s in enumerate(starts_s) if start_s <= time_s)
            if carrying_again_s is not None and time_s - carrying_again_s < WINDOW_S:
                relift += 1
            elif segment > 0 and time_s - starts_s[segment] < WINDOW_S:
                move += 1
            else:
                carry += 1
            repeats += segment in dropped_in_segment
            dropped_in_segment.add(segment)
    return DropTiming(len(episodes), relift, move, carry, repeats)


def timing_table(timing: DropTiming, title: str) -> str:
    """Markdown: the drops of each group, per episode and as a share of all drops."""

    def row(label: str, count: int) -> str:
        share = f"{100 * count / timing.drops:.0f} %" if timing.drops else "–"
        return f"| {label} | {count} | {count / timing.episodes:.2f} | {share} |"

    window = f"{WINDOW_S:g} s"
    return (
        "\n".join(
            [
                title,
                "",
                "| drop detected | drops | per episode | share |",
                "|---|---:|---:|---:|",
                row(
                    f"on a re-lift (within {window} of carrying again after a drop)", timing.relift
                ),
                row(f"in a move (within {window} after a goal switch)", timing.move),
                row("later in a carry", timing.carry),
                row("all", timing.drops),
                row("of them repeats (not the first drop at that goal)", timing.repeats),
            ]
        )
        + "\n"
    )
