"""Quintic (minimum-jerk) point-to-point trajectories, evaluated over arrays.

The time-scaling ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` with ``τ = t / T`` satisfies
``s(0) = ṡ(0) = s̈(0) = ṡ(T) = s̈(T) = 0`` and ``s(T) = 1`` (Lynch & Park, 9.2).
The path is ``p(t) = p0 + s(t) (p1 − p0)``. Every function here works elementwise on
a batch: one path per episode (and per fingertip), with its own start time and
duration.
"""

from __future__ import annotations

import numpy as np

# A path of length d [m] and duration T [s] peaks at 1.875 d / T in speed (the max of
# ds/dτ) and at 5.77 d / T² in acceleration (the max of |d²s/dτ²|, 10/√3 at τ ≈ 0.21 and 0.79).
PEAK_SPEED_FACTOR = 1.875
PEAK_ACCEL_FACTOR = 10.0 / np.sqrt(3.0)


def quintic_scaling(t_s, duration_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(s, ṡ [1/s], s̈ [1/s²])`` at times ``t_s``, clamped to ``[0, duration_s]``.

    ``t_s`` and ``duration_s`` broadcast against each other. Durations must be positive;
    whoever makes a path checks that (``check_durations``), not this 1 kHz function.
    Two floats (one path, the real robot's) are clamped with ``min`` and ``max``: the same
    IEEE operations as ``np.minimum`` and ``np.maximum``, so the same bits, without an
    array call (about 1 µs) each.
    """
    if isinstance(t_s, float) and isinstance(duration_s, float):
        tau = min(max(t_s / duration_s, 0.0), 1.0)
    else:
        tau = np.minimum(np.maximum(np.divide(t_s, duration_s), 0.0), 1.0)
    rest = 1.0 - tau
    s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    ds = 30.0 * tau * tau * rest * rest / duration_s
    dds = 60.0 * tau * rest * (1.0 - 2.0 * tau) / (duration_s * duration_s)
    return s, ds, dds


def check_durations(name: str, duration_s) -> None:
    """Raise ``ValueError`` unless every duration [s] is positive and finite."""
    duration_s = np.asarray(duration_s, dtype=float)
    if not (np.isfinite(duration_s).all() and (duration_s > 0.0).all()):
        raise ValueError(f"{name} must be positive and finite, got {duration_s}")


def quintic_path(
    start: np.ndarray,
    end: np.ndarray,
    duration_s: np.ndarray,
    start_time_s: np.ndarray,
    time_s: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position [m], velocity [m/s], acceleration [m/s²] of straight-line quintics.

    ``start`` and ``end`` are (B, …, 3) for a batch of B paths; ``duration_s`` and
    ``start_time_s`` are (B,); all are evaluated at the absolute time ``time_s``.
    """
    return quintic_segment(start, end - start, duration_s, start_time_s, time_s)


def quintic_segment(
    start: np.ndarray,
    delta: np.ndarray,
    duration_s: np.ndarray,
    start_time_s: np.ndarray,
    time_s: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``quintic_path`` given the displacement ``delta = end − start`` (B, …, 3) [m]: a caller
    that follows one segment for many ticks computes it once, not on every tick.

    A batch of one path (the real robot's) scales in scalar arithmetic: the same
    operations in the same order, so the same bits, without an array call per operation.
    """
    s, ds, dds = _segment_scaling(delta, duration_s, start_time_s, time_s)
    return start + s * delta, ds * delta, dds * delta


def quintic_segment_position(
    start: np.ndarray,
    delta: np.ndarray,
    duration_s: np.ndarray,
    start_time_s: np.ndarray,
    time_s: float,
) -> np.ndarray:
    """The position of ``quintic_segment`` alone [m] (B, …, 3), the same bits."""
    return start + _segment_scaling(delta, duration_s, start_time_s, time_s)[0] * delta


def _segment_scaling(delta, duration_s, start_time_s, time_s):
    """``quintic_scaling`` of B paths at ``time_s``, shaped to broadcast over ``delta``."""
    if len(duration_s) == 1:
        duration_s, start_time_s = float(duration_s[0]), float(start_time_s[0])
    s, ds, dds = quintic_scaling(time_s - start_time_s, duration_s)
    if isinstance(s, np.ndarray):  # one scaling per path, over the path's trailing axes
        shape = s.shape + (1,) * (delta.ndim - s.ndim)
        s, ds, dds = s.reshape(shape), ds.reshape(shape), dds.reshape(shape)
    return s, ds, dds
