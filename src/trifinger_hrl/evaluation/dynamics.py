"""The dynamics an evaluation runs on: the simulator's nominal one, or the perturbed draw
of each trajectory seed (``platform.randomized.PERTURBED_DYNAMICS``)."""

from __future__ import annotations

import numpy as np

from trifinger_hrl.platform.randomized import PERTURBED_DYNAMICS, DynamicsSample

DYNAMICS = ("nominal", "perturbed")


def episode_dynamics(dynamics: str, seed: int | None) -> DynamicsSample | None:
    """The dynamics of the episode on trajectory ``seed``: None (nominal), or the
    ``PERTURBED_DYNAMICS`` draw of that seed, the same for every policy and backend."""
    if dynamics == "nominal":
        return None
    if dynamics == "perturbed":
        rng = np.random.default_rng([seed if seed is not None else 0, 20211])
        return PERTURBED_DYNAMICS.sample(rng)
    raise ValueError(f"unknown dynamics {dynamics!r}; known: {', '.join(DYNAMICS)}")
