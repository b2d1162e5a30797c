"""What the camera and the object tracker are really like, read from tick logs.

Every run of ``./run`` writes a tick log (``runtime.tick_log``). From one or more of
them this module estimates, each with a 95 % interval:

- **frame period** [s]: the median spacing of the frames' timestamps;
- **delay** [s]: the robot's time when a frame first appears minus the frame's own
  timestamp (its capture time), median over frames. The two clocks are assumed to be
  one: a camera clock offset adds to this figure;
- **noise σ per axis** [m], unclipped Gaussian: from runs of consecutive frames in one
  phase in which the cube's pose is known up to a constant: resting on the table while
  the fingers approach it, and, while it is carried, relative to the fingertips'
  centroid at the frame's capture (the grasp holds it rigidly; this also takes out
  the controller's own reaction to the noise, which a still-cube estimate would not).
  The spread of each 1 s window of such a run about its mean, pooled over windows,
  ``Σ (r − r̄)² / σ² ~ χ²`` with ``Σ (m − 1)`` degrees of freedom, gives the interval.
  Misdetected frames are left out first;
- **misdetections**: single frames far from the midpoint of their neighbours (6 robust
  σ of that residual, and at least 1 cm): their rate per frame (Clopper–Pearson
  interval) and median size [m];
- **dropouts**: runs of at least one missed frame (no usable frame, confidence 0 or a
  non-finite pose, for two frame periods or more): their count and mean length [s],
  the frames missed times the period.

A figure the logs cannot support (too few frames, no still pairs) is reported as not
identifiable with its reason, never as a number.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.control.finger_chain import ClosedFormKinematics
from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.skills.grasp_and_carry import Phase

#: a frame this far from its neighbours' midpoint is a misdetection, at least [m]
MISDETECTION_FLOOR_M = 0.01
#: frames needed for any camera figure
MIN_FRAMES = 10
#: frames per window of the noise figure: a held cube's offset from the fingertips
#: drifts over a carry (slips at goal switches), not within a second
WINDOW_FRAMES = 10
#: degrees of freedom (known-pose frames less one per window) needed for a noise figure
MIN_STILL_DOF = 8


class IdentifyError(TrifingerHrlError, ValueError):
    """Logs from which nothing can be identified."""


@dataclass(frozen=True)
class Estimate:
    """A figure with its 95 % interval, or the reason it cannot be given."""

    value: float | None
    low: float | None
    high: float | None
    unit: str
    samples: int
    not_identifiable: str = ""  # the reason, where ``value`` is None

    @classmethod
    def missing(cls, unit: str, reason: str, samples: int = 0) -> Estimate:
        return cls(None, None, None, unit, samples, reason)

    def text(self, scale: float = 1.0, digits: int = 2) -> str:
        if self.value is None:
            return f"not identifiable ({self.not_identifiable})"
        low, value, high = (x * scale for x in (self.low, self.value, self.high))
        return f"{value:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


@dataclass(frozen=True)
class TrackerIdentity:
    logs: int
    frames: int
    frame_period_s: Estimate
    delay_s: Estimate
    noise_std_m: tuple[Estimate, Estimate, Estimate]  # x, y, z
    misdetection_rate: Estimate  # per frame
    misdetection_size_m: Estimate
    dropouts: int
    dropout_mean_s: Estimate

    def as_dict(self) -> dict:
        return asdict(self)

    def markdown(self) -> str:
        ms, mm = 1e3, 1e3
        rows = [
            "# What the logs say about the camera and the tracker",
            "",
            f"{self.logs} log(s), {self.frames} camera frames; value [95 % interval].",
            "",
            "| figure | estimate |",
            "|---|---|",
            f"| frame period [ms] | {self.frame_period_s.text(ms, 1)} |",
            f"| delay, frame seen − its timestamp [ms] | {self.delay_s.text(ms, 1)} |",
            *(
                f"| noise σ, {axis} [mm] | {estimate.text(mm)} |"
                for axis, estimate in zip("xyz", self.noise_std_m, strict=True)
            ),
            f"| misdetections per frame [%] | {self.misdetection_rate.text(100.0)} |",
            f"| misdetection size [mm] | {self.misdetection_size_m.text(mm, 1)} |",
            f"| dropouts | {self.dropouts} |",
            f"| dropout length [s] | {self.dropout_mean_s.text(1.0)} |",
        ]
        return "\n".join(rows) + "\n"


@dataclass(frozen=True)
class _Frames:
    """The usable frames of one log, in order."""

    seen_step: np.ndarray  # (F,) time index at which the frame first appeared
    stamp_s: np.ndarray  # (F,) its timestamp
    position_m: np.ndarray  # (F, 3)
    #: (F, 3) the cube's position less what is known of it: itself while it rests
    #: (approach), less the tip centroid while carried; NaN in the other phases
    residual_m: np.ndarray
    run: np.ndarray  # (F,) the phase run each frame belongs to (a new one per change)
    gaps_s: np.ndarray  # lengths of the runs without a usable frame ≥ 2 periods [s]


def identify(logs: Sequence[dict[str, np.ndarray]]) -> TrackerIdentity:
    """The tracker's figures from ``logs`` (``runtime.tick_log.load_tick_log``'s arrays).

    Raises:
        IdentifyError: no log holds a usable camera frame.
    """
    frames = [_frames(log) for log in logs]
    n_frames = sum(len(f.seen_step) for f in frames)
    if n_frames == 0:
        raise IdentifyError("the logs hold no usable camera frame (confidence 0 or NaN)")
    periods = np.concatenate([np.diff(f.stamp_s) for f in frames])
    delays = np.concatenate([f.seen_step * robot.CONTROL_DT_S - f.stamp_s for f in frames])
    if n_frames < MIN_FRAMES:
        reason = f"{n_frames} frames, fewer than {MIN_FRAMES}"
        period = Estimate.missing("s", reason, n_frames)
        delay = Estimate.missing("s", reason, n_frames)
    else:
        period = median_estimate(periods, "s")
        delay = median_estimate(delays, "s")
    outliers, sizes = _misdetections(frames)
    noise = _noise(frames, outliers)
    checked = sum(max(len(f.seen_step) - 2, 0) for f in frames)
    gaps = np.concatenate([f.gaps_s for f in frames])
    return TrackerIdentity(
        logs=len(logs),
        frames=n_frames,
        frame_period_s=period,
        delay_s=delay,
        noise_std_m=noise,
        misdetection_rate=_rate(int(sum(o.sum() for o in outliers)), checked),
        misdetection_size_m=(
            median_estimate(sizes, "m")
            if len(sizes) >= 3
            else Estimate.missing("m", f"{len(sizes)} misdetections, fewer than 3", len(sizes))
        ),
        dropouts=len(gaps),
        dropout_mean_s=(
            mean_estimate(gaps, "s")
            if len(gaps) >= 2
            else Estimate.missing("s", f"{len(gaps)} dropouts, fewer than 2", len(gaps))
        ),
    )


def _frames(log: dict[str, np.ndarray]) -> _Frames:
    """The frames of a log: rows where a usable frame's timestamp first appears."""
    t = np.asarray(log["t"], dtype=int)
    stamp = np.asarray(log["object_timestamp"], dtype=float)
    position = np.asarray(log["object_position"], dtype=float)
    usable = (
        (np.asarray(log["object_confidence"], dtype=float) > 0.0)
        & np.isfinite(stamp)
        & np.isfinite(position).all(axis=1)
    )
    rows = np.flatnonzero(usable)
    new = np.ones(len(rows), dtype=bool)
    new[1:] = stamp[rows[1:]] != stamp[rows[:-1]]
    rows = rows[new]
    names = [str(name) for name in log["status_names"]]
    phase = np.array([names[i] for i in log["status"][rows]]) if names else np.array([])
    # the row of the frame's capture: its timestamp on the robot's clock, or the row
    # one frame period before it was seen where the clocks disagree
    capture = np.searchsorted(t, np.round(stamp[rows] / robot.CONTROL_DT_S))
    capture = np.where(t[np.minimum(capture, len(t) - 1)] <= t[rows], capture, rows)
    capture = np.clip(np.minimum(capture, rows), 0, len(t) - 1)
    q = np.asarray(log["robot_position"], dtype=float)[capture]
    residual = np.full((len(rows), 3), np.nan)
    resting = phase == Phase.APPROACH.value
    residual[resting] = position[rows][resting]
    carried = (phase == Phase.CARRY.value) & np.isfinite(q).all(axis=1)
    if carried.any():
        centroid = ClosedFormKinematics().tip_positions(q[carried]).mean(axis=1)
        residual[carried] = position[rows][carried] - centroid
    run = np.cumsum(np.r_[True, phase[1:] != phase[:-1]]) if len(rows) else np.zeros(0, int)
    return _Frames(t[rows], stamp[rows], position[rows], residual, run, _gaps(t, usable, stamp))


def _gaps(t: np.ndarray, usable: np.ndarray, stamp: np.ndarray) -> np.ndarray:
    """Lengths [s] of the runs of ticks without a new usable frame for ≥ 2 frame periods
    (the usual frame spacing, from the log itself)."""
    seen = t[usable]
    if len(seen) < 3:
        return np.zeros(0)
    new = np.ones(len(seen), dtype=bool)
    new[1:] = stamp[usable][1:] != stamp[usable][:-1]
    arrivals = seen[new]
    if len(arrivals) < 3:
        return np.zeros(0)
    spacing = np.diff(arrivals)
    period = np.median(spacing)
    return (spacing[spacing >= 2 * period] - period) * robot.CONTROL_DT_S  # the frames missed


def _misdetections(frames: list[_Frames]) -> tuple[list[np.ndarray], np.ndarray]:
    """Per log, the frames that stand alone far from their neighbours' midpoint (the
    frames beside one are off by half as much), and their offsets [m].

    The residual ``r = p_k − (p_{k−1} + p_{k+1}) / 2`` is scaled per axis by its robust σ
    (1.4826 × the median of |r|, over all logs); a frame is off where the scaled norm
    exceeds 6 and the offset ``MISDETECTION_FLOOR_M``.
    """
    residuals = [
        f.position_m[1:-1] - 0.5 * (f.position_m[:-2] + f.position_m[2:])
        if len(f.seen_step) >= 3
        else np.zeros((0, 3))
        for f in frames
    ]
    pooled = np.concatenate(residuals)
    if len(pooled) == 0:
        return [np.zeros(len(f.seen_step), dtype=bool) for f in frames], np.zeros(0)
    scale = np.maximum(1.4826 * np.median(np.abs(pooled), axis=0), 1e-6)
    outliers, sizes = [], []
    for f, r in zip(frames, residuals, strict=True):
        marked = np.zeros(len(f.seen_step), dtype=bool)
        if len(r):
            size = np.linalg.norm(r, axis=1)
            far = (np.linalg.norm(r / scale, axis=1) > 6.0) & (size > MISDETECTION_FLOOR_M)
            beside = np.maximum(np.r_[0.0, size[:-1]], np.r_[size[1:], 0.0])
            alone = far & (size >= 1.5 * beside)
            marked[1:-1] = alone
            sizes.append(size[alone])
        outliers.append(marked)
    return outliers, np.concatenate(sizes) if sizes else np.zeros(0)


def _noise(frames: list[_Frames], outliers: list[np.ndarray]) -> tuple[Estimate, ...]:
    """σ per axis from windows of ``WINDOW_FRAMES`` well-detected frames of one phase run,
    over which the residual is constant but for the noise: ``Σ (r − r̄)² / σ² ~ χ²``
    with ``Σ (m − 1)`` degrees of freedom over windows of ``m`` frames."""
    from scipy import stats

    sum_squares, dof = np.zeros(3), 0
    for f, marked in zip(frames, outliers, strict=True):
        known = np.isfinite(f.residual_m).all(axis=1) & ~marked
        for run in np.unique(f.run[known]):
            residual = f.residual_m[known & (f.run == run)]
            for start in range(0, len(residual), WINDOW_FRAMES):
                r = residual[start : start + WINDOW_FRAMES]
                if len(r) >= 2:
                    sum_squares += ((r - r.mean(axis=0)) ** 2).sum(axis=0)
                    dof += len(r) - 1
    if dof < MIN_STILL_DOF:
        reason = f"{dof} degrees of freedom in known-pose frames, fewer than {MIN_STILL_DOF}"
        return tuple(Estimate.missing("m", reason, dof) for _ in range(3))
    high_q, low_q = stats.chi2.ppf([0.025, 0.975], dof)
    return tuple(
        Estimate(math.sqrt(s / dof), math.sqrt(s / low_q), math.sqrt(s / high_q), "m", dof)
        for s in sum_squares
    )


def median_estimate(values: np.ndarray, unit: str) -> Estimate:
    from scipy import stats

    values = np.asarray(values, dtype=float)
    if np.ptp(values) == 0.0:
        v = float(values[0])
        return Estimate(v, v, v, unit, len(values))
    result = stats.bootstrap(
        (values,), np.median, n_resamples=2000, method="percentile", random_state=0
    )
    interval = result.confidence_interval
    return Estimate(float(np.median(values)), interval.low, interval.high, unit, len(values))


def mean_estimate(values: np.ndarray, unit: str) -> Estimate:
    from scipy import stats

    values = np.asarray(values, dtype=float)
    mean = float(values.mean())
    half = stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / math.sqrt(len(values))
    return Estimate(mean, mean - half, mean + half, unit, len(values))


def _rate(count: int, trials: int) -> Estimate:
    from scipy import stats

    if trials < MIN_FRAMES:
        return Estimate.missing("", f"{trials} frames checked, fewer than {MIN_FRAMES}", trials)
    interval = stats.binomtest(count, trials).proportion_ci(0.95, method="exact")
    return Estimate(count / trials, interval.low, interval.high, "", trials)
