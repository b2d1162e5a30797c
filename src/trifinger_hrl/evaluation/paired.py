"""Two evaluations of the same trajectories, paired by trajectory seed.

A change to the controller is judged by the paired difference: for every seed both runs
share, ``d = score_new − score_base``, and its mean with the standard error
``s.e. = std(d, ddof=1) / √n``. The project's rule: a difference under two standard
errors is a tie.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.evaluation.report import EpisodeReport
from trifinger_hrl.evaluation.stats import standard_error

TIE_STANDARD_ERRORS = 2.0


class PairingError(TrifingerHrlError, ValueError):
    """Two reports that cannot be paired episode by episode."""


@dataclass(frozen=True)
class RunSummary:
    """One run's episodes among the paired seeds."""

    mean: float
    standard_error: float
    worst: float
    drops_per_episode: float


@dataclass(frozen=True)
class PairedComparison:
    seeds: tuple[int, ...]
    base: RunSummary
    new: RunSummary
    difference: float  # mean of score_new − score_base
    difference_se: float
    drops_difference: float  # mean of drops_new − drops_base per episode
    drops_difference_se: float

    @property
    def verdict(self) -> str:
        """``better``, ``worse`` or ``tie`` (within ``TIE_STANDARD_ERRORS`` s.e.; identical
        runs tie)."""
        if abs(self.difference) <= TIE_STANDARD_ERRORS * self.difference_se:
            return "tie"
        return "better" if self.difference > 0 else "worse"


def _by_seed(episodes: Sequence[EpisodeReport], name: str) -> dict[int, EpisodeReport]:
    found: dict[int, EpisodeReport] = {}
    for episode in episodes:
        if episode.seed is None:
            raise PairingError(f"{name}: episode {episode.index} has no trajectory seed")
        if episode.seed in found:
            raise PairingError(f"{name}: trajectory seed {episode.seed} appears twice")
        found[episode.seed] = episode
    return found


def _summary(episodes: list[EpisodeReport]) -> RunSummary:
    scores = np.array([e.score for e in episodes])
    return RunSummary(
        mean=float(scores.mean()),
        standard_error=standard_error(scores),
        worst=float(scores.min()),
        drops_per_episode=sum(e.drops for e in episodes) / len(episodes),
    )


def paired_comparison(
    base: Sequence[EpisodeReport], new: Sequence[EpisodeReport]
) -> PairedComparison:
    """Pair the episodes of two runs by trajectory seed (at least two seeds in common)."""
    base_by_seed, new_by_seed = _by_seed(base, "base"), _by_seed(new, "new")
    seeds = sorted(base_by_seed.keys() & new_by_seed.keys())
    if len(seeds) < 2:
        raise PairingError(
            f"the runs share {len(seeds)} trajectory seed(s); pairing needs at least two"
        )
    base_eps = [base_by_seed[s] for s in seeds]
    new_eps = [new_by_seed[s] for s in seeds]
    pairs = list(zip(base_eps, new_eps, strict=True))
    differences = np.array([n.score - b.score for b, n in pairs])
    drops = np.array([n.drops - b.drops for b, n in pairs], dtype=float)
    return PairedComparison(
        seeds=tuple(seeds),
        base=_summary(base_eps),
        new=_summary(new_eps),
        difference=float(differences.mean()),
        difference_se=standard_error(differences),
        drops_difference=float(drops.mean()),
        drops_difference_se=standard_error(drops),
    )


def seed_ranges(seeds: Sequence[int]) -> str:
    """Sorted seeds as runs of consecutive ones: ``0–63, 1000–1063``."""
    runs: list[list[int]] = []
    for seed in sorted(seeds):
        if runs and seed == runs[-1][1] + 1:
            runs[-1][1] = seed
        else:
            runs.append([seed, seed])
    return ", ".join(str(a) if a == b else f"{a}–{b}" for a, b in runs)


def comparison_table(comparison: PairedComparison, base_name: str, new_name: str) -> str:
    """Markdown: each run's mean ± s.e., worst episode and drops, then the difference."""

    def row(name: str, run: RunSummary) -> str:
        return (
            f"| {name} | {run.mean:.1f} ± {run.standard_error:.1f} | {run.worst:.1f} "
            f"| {run.drops_per_episode:.2f} |"
        )

    c = comparison
    if c.difference_se > 0:
        ratio = abs(c.difference) / c.difference_se
    else:
        ratio = 0.0 if c.difference == 0 else math.inf
    return "\n".join(
        [
            f"{len(c.seeds)} trajectories paired by seed ({seed_ranges(c.seeds)})",
            "",
            "| run | mean ± s.e. | worst | drops / episode |",
            "|---|---:|---:|---:|",
            row(base_name, c.base),
            row(new_name, c.new),
            "",
            f"paired difference (new − base): {c.difference:+.1f} ± {c.difference_se:.1f} "
            f"({ratio:.1f} s.e.): {c.verdict}",
            f"paired drops per episode (new − base): {c.drops_difference:+.2f} ± "
            f"{c.drops_difference_se:.2f}",
            "",
        ]
    )
