"""Drops and recoveries of one episode, from the policy's phase changes.

A drop is an entry into ``release`` from ``carry``; it is recovered when ``carry``
is entered again. Time not carrying counts every tick outside ``carry``,
the first approach and grasp included.
"""

from __future__ import annotations

from dataclasses import dataclass

from trifinger_hrl.skills.grasp_and_carry import Phase


@dataclass(frozen=True)
class RecoveryStats:
    drops: int
    drop_s: tuple[float, ...]  # when each drop was detected [s]
    recovery_s: tuple[float, ...]  # drop → carrying again, per recovered drop [s]
    unrecovered: int  # drops after which the episode ended before carrying again
    not_carrying_s: float  # whole episode [s]

    @property
    def max_recovery_s(self) -> float | None:
        return max(self.recovery_s) if self.recovery_s else None


def recovery_stats(phase_changes: list[tuple[float, str]], episode_s: float) -> RecoveryStats:
    """Drops, recovery times and time not carrying over ``[0, episode_s]``."""
    recovery_s: list[float] = []
    drop_s: list[float] = []
    carrying_s = 0.0
    dropped_at: float | None = None
    carry_since: float | None = None
    for time_s, phase in phase_changes:
        if carry_since is not None and phase != Phase.CARRY.value:
            carrying_s += time_s - carry_since
            carry_since = None
        if phase == Phase.CARRY.value and carry_since is None:
            carry_since = time_s
            if dropped_at is not None:
                recovery_s.append(time_s - dropped_at)
                dropped_at = None
        elif phase == Phase.RELEASE.value:
            drop_s.append(time_s)
            dropped_at = time_s
    if carry_since is not None:
        carrying_s += episode_s - carry_since
    unrecovered = int(dropped_at is not None)
    return RecoveryStats(
        len(drop_s), tuple(drop_s), tuple(recovery_s), unrecovered, episode_s - carrying_s
    )
