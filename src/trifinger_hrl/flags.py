"""Truth tests of boolean arrays, for the 1 kHz loop.

``np.count_nonzero`` skips the Python wrapper and the ufunc reduction that
``ndarray.any`` / ``ndarray.all`` go through, which on the loop's small arrays cost
more than the test itself; the tick makes several such tests.
"""

from __future__ import annotations

import numpy as np


def any_true(flags: np.ndarray) -> bool:
    """``flags.any()`` of a boolean array."""
    return np.count_nonzero(flags) > 0


def all_true(flags: np.ndarray) -> bool:
    """``flags.all()`` of a boolean array."""
    return np.count_nonzero(flags) == flags.size
