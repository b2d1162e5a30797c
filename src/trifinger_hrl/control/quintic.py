"""Quintic (minimum-jerk) point-to-point trajectories, vectorised over points.

The time-scaling ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` with ``τ = t / T`` satisfies
``s(0) = ṡ(0) = s̈(0) = ṡ(T) = s̈(T) = 0`` and ``s(T) = 1`` (Lynch & Park, 9.2).
The path is ``p(t) = p0 + s(t) (p1 − p0)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def quintic_scaling(t_s: float, duration_s: float) -> tuple[float, float, float]:
    """``(s, ṡ [1/s], s̈ [1/s²])`` at time ``t_s``, clamped to ``[0, duration_s]``."""
    if duration_s <= 0.0:
        raise ValueError(f"duration must be positive, got {duration_s}")
    tau = min(max(t_s / duration_s, 0.0), 1.0)
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / duration_s
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / duration_s**2
    return s, ds, dds


@dataclass(frozen=True)
class QuinticPath:
    """Straight-line quintic from ``start`` to ``end`` (any shape, e.g. (3,) or (3, 3)) [m]."""

    start: np.ndarray
    end: np.ndarray
    duration_s: float
    start_time_s: float = 0.0

    def __post_init__(self) -> None:
        if self.duration_s <= 0.0:
            raise ValueError(f"duration must be positive, got {self.duration_s}")
        object.__setattr__(self, "start", np.array(self.start, dtype=float))
        object.__setattr__(self, "end", np.array(self.end, dtype=float))
        if self.start.shape != self.end.shape:
            raise ValueError(f"start {self.start.shape} and end {self.end.shape} differ in shape")

    @property
    def end_time_s(self) -> float:
        return self.start_time_s + self.duration_s

    def done(self, time_s: float) -> bool:
        return time_s >= self.end_time_s

    def evaluate(self, time_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position [m], velocity [m/s], acceleration [m/s²] at absolute time ``time_s``."""
        s, ds, dds = quintic_scaling(time_s - self.start_time_s, self.duration_s)
        delta = self.end - self.start
        return self.start + s * delta, ds * delta, dds * delta
