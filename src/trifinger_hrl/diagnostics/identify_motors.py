"""The motors' command latency and torque tracking, read from tick logs: applied
torque against what was sent.

A tick's command is a feed-forward torque ``τ_ff`` and, optionally, joint targets
``q_ref`` (NaN: none). The platform applies, per joint ``j``, its PD control on the
targets plus the feed-forward:

    τ_j(t) = a_j τ_ff,j(t − L) + k_p,j (q_ref,j(t − L) − q_j(t)) − k_d,j q̇_j(t)

where ``a_j`` is the torque gain (1 when torques track). Row ``t`` of a tick log holds
the command computed from the observations of step ``t``, which reaches the platform at
step ``t + 1`` at the earliest. So ``L = 1 + `` the command latency in ticks. The fit
uses the ticks whose joints had targets over every lag tried (the PD acts on them all),
and leaves out a joint's tick where it may have saturated or whose data are not
finite. A platform may clip the PD's sum to the limit before its own velocity damping
(``trifinger_simulation`` does), so a torque above ``UNSATURATED_FRACTION`` of the
limit may have been clipped, and counts as saturated. Without ticks with targets (a
torque-only policy) the fit drops the ``k_p`` term, and ``k_p`` is not identifiable.

- **latency** [s]: for each lag ``L`` in ``1 … MAX_LAG_TICKS``, the gains are fitted by
  least squares over the whole log, per joint type. In each 1 s block, the lag with the
  smallest squared residual gives that block's latency, ``(L − 1)`` ticks. The figure
  is the median over blocks, with its bootstrap interval;
- **torque gain** ``a``, **k_p** [N·m/rad] and **k_d** [N·m·s/rad] per finger joint
  (base, middle, tip; the three fingers pooled): the fit at that latency, each with a
  95 % interval from resampling the 1 s blocks;
- **tracking error** [N·m]: the residual's standard deviation at that latency.

The measured torque is the platform's (``robot_torque``). The platform's own velocity
damping adds to ``k_d``. The ticks are chosen on the measured torque, so where its
noise is large against the limit the fit is biased slightly toward zero gains.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.diagnostics.identify import Estimate, median_estimate

#: lags tried [ticks]
MAX_LAG_TICKS = 30
#: ticks per block: one latency sample, and the unit the intervals resample
BLOCK_TICKS = 1000
#: fitted rows needed per joint type in a block (unsaturated, finite)
MIN_ROWS = 200
#: blocks with ``MIN_ROWS`` needed for any figure
MIN_BLOCKS = 5
#: a joint's tick counts only where its torque is below this fraction of the limit
UNSATURATED_FRACTION = 0.75
#: the bootstrap's resamples of the blocks
RESAMPLES = 200
JOINT_NAMES = ("base", "middle", "tip")


@dataclass(frozen=True)
class MotorIdentity:
    latency_s: Estimate
    torque_gain: tuple[Estimate, Estimate, Estimate]  # base, middle, tip
    position_gain_Nm_per_rad: tuple[Estimate, Estimate, Estimate]
    velocity_gain_Nms_per_rad: tuple[Estimate, Estimate, Estimate]
    tracking_error_Nm: float | None  # the fit's residual σ [N·m]; None: no fit

    def markdown(self) -> str:
        rows = [
            "## The motors: applied torque against what was sent",
            "",
            "| figure | base | middle | tip |",
            "|---|---|---|---|",
            f"| torque gain | {' | '.join(e.text(1.0, 3) for e in self.torque_gain)} |",
            "| k_p [N·m/rad] | "
            + " | ".join(e.text(1.0, 2) for e in self.position_gain_Nm_per_rad)
            + " |",
            "| k_d [N·m·s/rad] | "
            + " | ".join(e.text(1.0, 3) for e in self.velocity_gain_Nms_per_rad)
            + " |",
            "",
            f"Command latency beyond the loop's one tick [ms]: {self.latency_s.text(1e3, 1)}.",
            "",
            "Tracking error, the fit's residual σ [N·m]: "
            + (
                "not identifiable"
                if self.tracking_error_Nm is None
                else f"{self.tracking_error_Nm:.4f}"
            )
            + ".",
        ]
        return "\n".join(rows) + "\n"


@dataclass(frozen=True)
class _Regression:
    """Per joint type (base, middle, tip): stacked rows of every finger, with their block."""

    applied: list[np.ndarray]  # (R,) measured torque per joint type
    design: list[np.ndarray]  # (R, 3, lags) [τ_ff(t − L), q_ref(t − L) − q(t), −q̇(t)]
    block: list[np.ndarray]  # (R,) global block index of each row
    targets: bool  # the rows had joint targets (else the q_ref column is all zero)


def identify_motors(logs: Sequence[dict[str, np.ndarray]]) -> MotorIdentity:
    """The figures above from ``logs`` (``runtime.tick_log.load_tick_log``'s arrays)."""
    regression = _regression(logs, targets=True)
    if _full_blocks(regression) < MIN_BLOCKS:
        regression = _regression(logs, targets=False)
    blocks = _full_blocks(regression)
    rows = min(len(a) for a in regression.applied)
    if blocks < MIN_BLOCKS:
        reason = (
            f"{blocks} blocks of {BLOCK_TICKS} ticks with {MIN_ROWS} unsaturated rows, "
            f"fewer than {MIN_BLOCKS}"
        )
        missing = tuple(Estimate.missing("", reason, rows) for _ in JOINT_NAMES)
        return MotorIdentity(Estimate.missing("s", reason, blocks), missing, missing, missing, None)
    lag_ticks = _block_lags(regression)
    if len(lag_ticks) < MIN_BLOCKS:
        reason = f"{len(lag_ticks)} blocks whose fit depends on the lag, fewer than {MIN_BLOCKS}"
        missing = tuple(Estimate.missing("", reason, rows) for _ in JOINT_NAMES)
        return MotorIdentity(Estimate.missing("s", reason, blocks), missing, missing, missing, None)
    latency = median_estimate((lag_ticks - 1) * robot.CONTROL_DT_S, "s")
    best = int(np.median(lag_ticks))
    gains, low, high, residual = _gains_at(regression, best)
    by_term = [
        tuple(
            Estimate(float(gains[j, k]), float(low[j, k]), float(high[j, k]), unit, rows)
            for j in range(3)
        )
        for k, unit in enumerate(("", "N·m/rad", "N·m·s/rad"))
    ]
    if not regression.targets:
        reason = "no ticks with joint targets"
        by_term[1] = tuple(Estimate.missing("N·m/rad", reason) for _ in JOINT_NAMES)
    return MotorIdentity(
        latency,
        *by_term,
        residual,
    )


def _regression(logs: Sequence[dict[str, np.ndarray]], targets: bool) -> _Regression:
    """The rows of every log with joint targets over all lags (``targets``), or without
    any (not ``targets``)."""
    applied = [[] for _ in JOINT_NAMES]
    design = [[] for _ in JOINT_NAMES]
    block = [[] for _ in JOINT_NAMES]
    first_block = 0
    for log in logs:
        q = np.asarray(log["robot_position"], dtype=float)
        dq = np.asarray(log["robot_velocity"], dtype=float)
        measured = np.asarray(log["robot_torque"], dtype=float)
        sent = np.asarray(log["command_torque"], dtype=float)
        target = np.asarray(log["command_position"], dtype=float)
        n = len(q)
        if n <= MAX_LAG_TICKS:
            continue
        rows = np.arange(MAX_LAG_TICKS, n)
        lagged = rows[:, None] - np.arange(MAX_LAG_TICKS + 1)  # (R, lags)
        for joint in range(robot.N_JOINTS):
            kind = joint % 3
            aimed = np.isfinite(target[lagged, joint])
            with_pd = aimed.all(axis=1) if targets else ~aimed.any(axis=1)
            error = np.where(aimed, target[lagged, joint] - q[rows, joint][:, None], 0.0)
            damping = np.repeat(-dq[rows, joint][:, None], lagged.shape[1], axis=1)
            stack = np.stack([sent[lagged, joint], error, damping], axis=1)
            y = measured[rows, joint]
            keep = with_pd & np.isfinite(y)
            keep &= np.abs(y) < UNSATURATED_FRACTION * robot.TORQUE_LIMIT_NM
            keep &= np.isfinite(stack).all(axis=(1, 2))
            applied[kind].append(y[keep])
            design[kind].append(stack[keep])
            block[kind].append(first_block + rows[keep] // BLOCK_TICKS)
        first_block += n // BLOCK_TICKS + 1
    return _Regression(
        [np.concatenate(a) if a else np.zeros(0) for a in applied],
        [np.concatenate(d) if d else np.zeros((0, 3, MAX_LAG_TICKS + 1)) for d in design],
        [np.concatenate(b) if b else np.zeros(0, int) for b in block],
        targets,
    )


def _fit(design: np.ndarray, applied: np.ndarray) -> np.ndarray:
    """Least-squares gains (3,) of one joint type at one lag; an unexcited term is 0."""
    gains, *_ = np.linalg.lstsq(design, applied, rcond=None)
    return gains


def _block_lags(regression: _Regression) -> np.ndarray:
    """The best lag [ticks] ≥ 1 of every block, on gains fitted over all blocks per lag."""
    lags = MAX_LAG_TICKS + 1
    blocks = int(max(b.max() for b in regression.block if len(b))) + 1
    cost = np.full((blocks, lags), np.inf)
    cost[:, 1:] = 0.0
    for y, x, block in zip(regression.applied, regression.design, regression.block, strict=True):
        for lag in range(1, lags):
            residual = y - x[:, :, lag] @ _fit(x[:, :, lag], y)
            cost[:, lag] += np.bincount(block, residual**2, minlength=blocks)
    cost = cost[_full(regression, blocks)]
    # a block whose residual does not depend on the lag says nothing about it
    telling = np.ptp(cost[:, 1:], axis=1) > 1e-9 * (1.0 + cost[:, 1:].min(axis=1))
    return np.argmin(cost[telling], axis=1).astype(float)


def _full(regression: _Regression, blocks: int) -> np.ndarray:
    """(blocks,) whether every joint type has ``MIN_ROWS`` rows in the block."""
    counts = [np.bincount(b, minlength=blocks) for b in regression.block]
    return np.min(counts, axis=0) >= MIN_ROWS


def _full_blocks(regression: _Regression) -> int:
    if any(len(b) == 0 for b in regression.block):
        return 0
    blocks = int(max(b.max() for b in regression.block)) + 1
    return int(_full(regression, blocks).sum())


def _gains_at(regression: _Regression, lag: int):
    """Gains (3 joint types × 3 terms) at ``lag``, their 95 % block-bootstrap intervals,
    and the residual's standard deviation [N·m]."""
    rng = np.random.default_rng(0)
    gains = np.zeros((3, 3))
    draws = np.zeros((RESAMPLES, 3, 3))
    squares, count = 0.0, 0
    for kind, (y, x, block) in enumerate(
        zip(regression.applied, regression.design, regression.block, strict=True)
    ):
        x = x[:, :, lag]
        gains[kind] = _fit(x, y)
        residual = y - x @ gains[kind]
        squares, count = squares + float(residual @ residual), count + len(y)
        ids = np.unique(block)
        members = [np.flatnonzero(block == b) for b in ids]
        for r in range(RESAMPLES):
            rows = np.concatenate([members[i] for i in rng.integers(0, len(ids), len(ids))])
            draws[r, kind] = _fit(x[rows], y[rows])
    low, high = np.percentile(draws, [2.5, 97.5], axis=0)
    return gains, low, high, float(np.sqrt(squares / count))
