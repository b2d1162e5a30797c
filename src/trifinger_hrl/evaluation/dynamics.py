"""The dynamics an evaluation runs on: the simulator's nominal one, the perturbed draw of
each trajectory seed (``platform.randomized.PERTURBED_DYNAMICS``), or the draw of each
seed from a ranges file (``platform.randomized.load_ranges``; ``identify`` writes one)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from trifinger_hrl.platform.randomized import (
    PERTURBED_DYNAMICS,
    DynamicsRanges,
    DynamicsSample,
    RangesFileError,
    load_ranges,
)

DYNAMICS = ("nominal", "perturbed")


def dynamics_ranges(dynamics: str) -> DynamicsRanges | None:
    """The ranges each episode of ``dynamics`` draws from: None (nominal),
    ``PERTURBED_DYNAMICS``, or those of a ranges file (``.json``, read once per path).

    Raises:
        RangesFileError: any other name, or a ranges file that cannot be read.
    """
    if dynamics == "nominal":
        return None
    if dynamics == "perturbed":
        return PERTURBED_DYNAMICS
    if not dynamics.endswith(".json"):
        raise RangesFileError(
            f"dynamics must be one of {', '.join(DYNAMICS)} or a ranges file (.json), "
            f"got {dynamics!r}"
        )
    return _ranges_of(str(Path(dynamics).resolve()))


def check_dynamics(dynamics: str) -> str:
    """``dynamics`` if ``dynamics_ranges`` accepts it."""
    dynamics_ranges(dynamics)
    return dynamics


@lru_cache(maxsize=8)
def _ranges_of(path: str) -> DynamicsRanges:
    return load_ranges(path)


def episode_dynamics(dynamics: str, seed: int | None) -> DynamicsSample | None:
    """The dynamics of the episode on trajectory ``seed``: None (nominal), or the draw of
    that seed from ``dynamics_ranges(dynamics)``, the same for every policy and backend."""
    ranges = dynamics_ranges(dynamics)
    if ranges is None:
        return None
    rng = np.random.default_rng([seed if seed is not None else 0, 20211])
    return ranges.sample(rng)
