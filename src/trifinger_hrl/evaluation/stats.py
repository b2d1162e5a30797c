"""Statistics shared by the reports and the experiments."""

from __future__ import annotations

import math

import numpy as np


def standard_error(values: np.ndarray) -> float:
    """``std(values, ddof=1) / √n``; NaN for fewer than two values."""
    return float(values.std(ddof=1) / math.sqrt(len(values))) if len(values) > 1 else math.nan
