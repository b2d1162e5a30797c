"""Truth tests of arrays, for the 1 kHz loop.

``np.count_nonzero`` skips the Python wrapper and the ufunc reduction that
``ndarray.any`` / ``ndarray.all`` go through, which on the loop's small arrays cost
more than the test itself; the tick makes several such tests. ``all_finite`` is the
loop's fast finiteness test, likewise cheaper than the ``ndarray.sum`` it replaces.
"""

from __future__ import annotations

import math

import numpy as np


def any_true(flags: np.ndarray) -> bool:
    """``flags.any()`` of a boolean array."""
    return np.count_nonzero(flags) > 0


def all_true(flags: np.ndarray) -> bool:
    """``flags.all()`` of a boolean array."""
    return np.count_nonzero(flags) == flags.size


#: entries up to which ``all_finite`` adds in Python (cheaper than one numpy call)
_PYTHON_SUM_MAX = 27


def all_finite(*arrays: np.ndarray) -> bool:
    """Whether every entry of the float ``arrays`` is finite: for a fast path, whose
    ``False`` leads to an exact test.

    A sum (of the entries, or of their squares) is NaN or inf as soon as one entry is,
    and, needlessly but harmlessly, when huge finite entries overflow it. A (1, 9)
    array is summed as a Python list (~0.5 µs, a third of ``ndarray.sum``); a larger one
    by ``np.vdot`` (~1 µs whatever its size).
    """
    total = 0.0
    for values in arrays:
        if values.size <= _PYTHON_SUM_MAX:
            total += sum(values.ravel().tolist())
        else:
            total += np.vdot(values, values)
    return math.isfinite(total)
