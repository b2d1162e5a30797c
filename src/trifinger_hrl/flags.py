"""Truth tests of boolean arrays, for the 1 kHz loop.

On the loop's small arrays ``np.count_nonzero`` answers in about a third of the time
of ``ndarray.any`` / ``ndarray.all``, which go through a Python wrapper and a ufunc
reduction: a few microseconds saved per call, several calls per tick.
"""

from __future__ import annotations

import numpy as np


def any_true(flags: np.ndarray) -> bool:
    """``flags.any()`` of a boolean array."""
    return np.count_nonzero(flags) > 0


def all_true(flags: np.ndarray) -> bool:
    """``flags.all()`` of a boolean array."""
    return np.count_nonzero(flags) == flags.size
