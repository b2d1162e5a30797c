"""The safety layer between every policy and every platform, sim and real alike.

Each tick ``SafetyLayer.command`` asks the policy for a command and makes it safe:

- a NaN/inf robot observation, a NaN/inf command or an exception in the policy
  gives a safe hold: zero torque plus joint damping ``−k_hold q̇``;
- lost object tracking (confidence 0, a frame unchanged for ``max_pose_age_s``
  of robot time, a non-finite pose, or a frame that jumped further than the cube
  can move) gives a hold of the last safe command (its joint targets, or the
  joints where they were if it had none, and its feed-forward torque), and the
  policy is not asked for new motion; a carried cube stays squeezed;
- a policy tick slower than ``slow_tick_s`` is counted, and the last safe
  command is repeated instead of the late one (``enforce_watchdog``; off in
  simulation, where time waits for the policy and wall-clock decisions would make
  an episode depend on the machine's load);
- torque that pushes a joint further past the soft margin inside its position
  limit is removed, joint targets are kept inside the soft limits;
- damping ``−k_v q̇`` is added on joints faster than the velocity threshold;
- torques are clipped to ±``TORQUE_LIMIT_NM``.

Every intervention is counted in ``InterventionCounts``.

The layer guards N episodes at once (``command_batch``: arrays with the episode as
first axis, one count per episode; the robot is N = 1); ``command`` is its form for
the official observation objects of one episode. In a batch of N > 1, episodes that
need a hold get it while the policy is still stepped for all of them (its paths of a
held episode do not pause), and a policy that raises gives every episode a safe hold.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.flags import all_finite, all_true, any_true
from trifinger_hrl.platform.arrays import CameraFrames, JointCommands, RobotStates, row_bound
from trifinger_hrl.platform.command import JointCommand, clip_joint_targets, clip_torque

ActFunction = Callable[[int, object, object], JointCommand]
BatchActFunction = Callable[[int, RobotStates, CameraFrames], JointCommands]
_JOINT_MID_RAD = (robot.JOINT_POS_LOW_RAD + robot.JOINT_POS_HIGH_RAD) / 2
_JOINT_HALF_RANGE_RAD = (robot.JOINT_POS_HIGH_RAD - robot.JOINT_POS_LOW_RAD) / 2


@dataclass(frozen=True)
class SafetyConfig:
    joint_soft_margin_rad: float = 0.01  # 0.05 blocked goals near the arena edge
    velocity_threshold_radps: float = 6.0
    velocity_damping_Nms_per_rad: float = 0.03
    hold_damping_Nms_per_rad: float = 0.05
    max_pose_age_s: float = 0.5
    max_cube_speed_mps: float = 1.5  # a frame farther than this allows is a tracking glitch
    jump_slack_m: float = 0.01
    slow_tick_s: float = 0.005
    enforce_watchdog: bool = True


#: For simulated platforms: the watchdog counts slow ticks but keeps their commands.
SIMULATION_SAFETY = SafetyConfig(enforce_watchdog=False)


@dataclass
class InterventionCounts:
    """Ticks on which each intervention happened (in one episode)."""

    command_over_limits: int = 0  # the policy's command left trifingerpro_limits: clipped
    joint_limit_guard: int = 0  # torque towards a joint limit removed inside the margin
    velocity_damping: int = 0  # damping added above the velocity threshold
    bad_robot_observation: int = 0  # NaN/inf in position or velocity: safe hold
    bad_command: int = 0  # NaN/inf in the policy's command: safe hold
    policy_error: int = 0  # the policy raised: safe hold
    tracking_lost: int = 0  # object pose unusable: hold
    slow_tick: int = 0  # policy slower than slow_tick_s (last safe command repeated if enforced)

    def total(self) -> int:
        return sum(getattr(self, f.name) for f in fields(self))

    def summary(self) -> str:
        items = [f"{f.name}={getattr(self, f.name)}" for f in fields(self) if getattr(self, f.name)]
        return ", ".join(items) if items else "none"


_COUNT_NAMES = tuple(f.name for f in fields(InterventionCounts))


def _finite_rows(*arrays: np.ndarray) -> np.ndarray:
    """(N,) all entries of row i finite (a sum is NaN or inf as soon as one entry is)."""
    total = arrays[0].sum(axis=1)
    for values in arrays[1:]:
        total = total + values.sum(axis=1)
    return np.isfinite(total)


def _all_valid(torque: np.ndarray, position: np.ndarray) -> bool:
    """Whether every command is valid (finite torque, and finite joint targets or none:
    all NaN) for sure; ``False`` leads to the exact test of each row. Commands without
    targets are common: their test (~2 µs) is a sixth of the exact one."""
    if all_finite(torque, position):
        return True
    return all_finite(torque) and all_true(np.isnan(position))


def answer_as_batch(answer: object) -> JointCommands:
    """A one-episode policy's answer as a batch of one; an answer that is not a
    ``JointCommand`` is a NaN row (a bad command)."""
    if not isinstance(answer, JointCommand):
        nan = np.full((1, robot.N_JOINTS), np.nan)
        return JointCommands(nan, nan.copy())
    return JointCommands.of(answer)


def one_episode_act(act: ActFunction, robot_observation, camera_observation) -> BatchActFunction:
    """``act`` (a one-episode policy of the official observation objects) as the batch
    form ``command_batch`` asks (its answer through ``answer_as_batch``)."""

    def act_batch(t: int, robots: RobotStates, camera: CameraFrames) -> JointCommands:
        return answer_as_batch(act(t, robot_observation, camera_observation))

    return act_batch


class TrackingMonitor:
    """Decides, per episode, whether the camera's object pose can be trusted at this tick."""

    def __init__(self, config: SafetyConfig, n: int = 1) -> None:
        self.config = config
        self._max_age_steps = config.max_pose_age_s / robot.CONTROL_DT_S
        self._frame_seen_t = np.zeros(n, dtype=int)  # time index at which the frame arrived
        self._accepted_pos = np.zeros((n, 3))
        self._accepted_stamp = np.zeros(n)
        self._accepted = np.zeros(n, dtype=bool)  # a frame was ever accepted
        self._rejected_pos = np.zeros((n, 3))
        self._rejected = np.zeros(n, dtype=bool)  # the last frame was rejected
        self._last_stamp = np.full(n, np.nan)  # NaN differs from every timestamp
        self._ok = np.ones(n, dtype=bool)
        self._all_ok = True  # ``_ok.all()``
        self._oldest_frame_t = 0  # ``_frame_seen_t.min()``

    def ok(self, t: int, camera: CameraFrames, check: np.ndarray) -> np.ndarray:
        """(N,) whether the pose at time index ``t`` can be used, for the rows in ``check``.

        The pose's age is counted in robot time steps since its frame first arrived
        (its timestamp changed), so it never compares the camera's clock with the
        robot's: on the robot they are different devices.
        """
        stamp = camera.timestamp_s
        position = camera.position_m
        confidence = camera.confidence
        if (
            all_finite(position, camera.orientation_xyzw, stamp, confidence)
            and min(confidence.tolist()) > 0.0  # exact: every confidence is finite
        ):
            usable = check
        else:
            usable = (
                check
                & (confidence > 0.0)
                & _finite_rows(position, camera.orientation_xyzw, stamp[:, None])
            )
        new = usable & (stamp != self._last_stamp)
        if any_true(new):  # a new frame: check it, then trust it until the next
            self._last_stamp = np.where(new, stamp, self._last_stamp)
            self._frame_seen_t = np.where(new, t, self._frame_seen_t)
            self._ok = np.where(new, self._plausible(new, position, stamp), self._ok)
            self._all_ok = bool(self._ok.all())
            self._oldest_frame_t = int(self._frame_seen_t.min())
        if self._all_ok and t - self._oldest_frame_t <= self._max_age_steps:
            return usable  # every frame plausible and fresh
        return usable & self._ok & (t - self._frame_seen_t <= self._max_age_steps)

    def _plausible(self, new: np.ndarray, position: np.ndarray, stamp: np.ndarray) -> np.ndarray:
        """(N,) the new frames of ``new`` that are plausible; those are accepted."""
        cfg = self.config
        reach = cfg.max_cube_speed_mps * np.maximum(stamp - self._accepted_stamp, 0.0)
        moved = np.linalg.norm(position - self._accepted_pos, axis=1)
        agrees = self._rejected & (
            np.linalg.norm(position - self._rejected_pos, axis=1) <= cfg.jump_slack_m
        )
        plausible = ~self._accepted | (moved <= reach + cfg.jump_slack_m) | agrees
        accept, reject = new & plausible, new & ~plausible
        self._accepted_pos[accept] = position[accept]
        self._accepted_stamp[accept] = stamp[accept]
        self._accepted |= accept
        self._rejected[accept] = False
        self._rejected_pos[reject] = position[reject]
        self._rejected |= reject
        return plausible


class SafetyLayer:
    """Makes the commands of ``n`` episodes safe; counts per episode."""

    def __init__(self, config: SafetyConfig = SafetyConfig(), n: int = 1) -> None:
        self.config = config
        self.n = n
        #: ticks of each intervention per episode, one (N,) array per ``InterventionCounts`` field
        self.count_arrays = {name: np.zeros(n, dtype=int) for name in _COUNT_NAMES}
        #: ticks on which the policy asked finger i for a torque beyond the limit (clipped)
        self.clipped_ticks = np.zeros((n, robot.N_FINGERS), dtype=int)
        self.tracking = TrackingMonitor(config, n)
        self._last_torque = np.zeros((n, robot.N_JOINTS))  # the last safe command
        self._last_position = np.full((n, robot.N_JOINTS), np.nan)
        self._has_last = np.zeros(n, dtype=bool)
        self._hold_position = np.zeros((n, robot.N_JOINTS))  # joint targets of a tracking hold
        self._holding = np.zeros(n, dtype=bool)
        self._any_holding = False
        self._all = np.ones(n, dtype=bool)  # every episode (read-only)
        self._all.flags.writeable = False
        self._soft_low = robot.JOINT_POS_LOW_RAD + config.joint_soft_margin_rad
        self._soft_high = robot.JOINT_POS_HIGH_RAD - config.joint_soft_margin_rad
        self._soft_mid = (self._soft_low + self._soft_high) / 2
        self._soft_half_range = (self._soft_high - self._soft_low) / 2
        self._soft_rows = row_bound(self._soft_low), row_bound(self._soft_high)
        # mid and half width of every bound the stacked test in ``filter_batch`` checks
        torque_half = np.full(robot.N_JOINTS, robot.TORQUE_LIMIT_NM)
        speed_half = np.full(robot.N_JOINTS, config.velocity_threshold_radps)
        zero = np.zeros(robot.N_JOINTS)
        self._bounds = (
            row_bound(np.concatenate((zero, _JOINT_MID_RAD, self._soft_mid, zero))),
            row_bound(
                np.concatenate(
                    (torque_half, _JOINT_HALF_RANGE_RAD, self._soft_half_range, speed_half)
                )
            ),
        )

    # -- counts ---------------------------------------------------------------------
    def counts_of(self, episode: int) -> InterventionCounts:
        return InterventionCounts(**{k: int(v[episode]) for k, v in self.count_arrays.items()})

    @property
    def counts(self) -> InterventionCounts:
        """Episode 0's counts (the only one of a one-episode layer)."""
        return self.counts_of(0)

    @property
    def torque_clipped_ticks_per_finger(self) -> np.ndarray:
        """Episode 0's clipped-torque ticks per finger."""
        return self.clipped_ticks[0]

    # -- one episode --------------------------------------------------------------------
    def command(
        self, t: int, robot_observation, camera_observation, act: ActFunction
    ) -> JointCommand:
        """A safe command for the next tick of a one-episode layer, from the official
        observation objects and a policy that answers them; never raises."""
        camera = CameraFrames.read(camera_observation)
        act_batch = one_episode_act(act, robot_observation, camera_observation)
        robots = RobotStates.from_observation(robot_observation)
        return self.command_batch(t, robots, camera, act_batch).command()

    def filter(self, command: JointCommand, q: np.ndarray, dq: np.ndarray) -> JointCommand:
        """``filter_batch`` of one finite command."""
        rows = JointCommands.of(command)
        safe = self.filter_batch(*rows.arrays(), np.asarray(q)[None], np.asarray(dq)[None])
        return JointCommands(*safe).command()

    # -- N episodes ---------------------------------------------------------------------
    def command_batch(
        self, t: int, robots: RobotStates, camera: CameraFrames, act: BatchActFunction
    ) -> JointCommands:
        """Safe commands of every episode for the next tick; never raises."""
        counts, n = self.count_arrays, self.n
        q, dq = robots.position_rad, robots.velocity_radps
        observed = self._all if all_finite(q, dq) else _finite_rows(q, dq)
        try:
            fine = self.tracking.ok(t, camera, observed)  # tracked (and so observed)
        except (AttributeError, TypeError, ValueError, IndexError):
            fine = ~self._all
        torque = position = None  # the holds' rows, made only when some episode needs one
        if fine is not self._all and not fine.all():
            torque = np.zeros((n, robot.N_JOINTS))  # a bad observation: zero torque
            position = np.full((n, robot.N_JOINTS), np.nan)
            lost = observed & ~fine
            counts["bad_robot_observation"] += ~observed
            counts["tracking_lost"] += lost
            if lost.any():
                torque[lost], position[lost] = self._tracking_hold(lost, q, dq)
            if not fine.any() or n == 1:
                return JointCommands(torque, position)
        if self._any_holding:
            self._holding &= ~fine
            self._any_holding = bool(self._holding.any())

        start = time.perf_counter()
        try:
            commands = act(t, robots, camera)
        except Exception:  # noqa: BLE001  (a fault in the policy must not stop the loop)
            counts["policy_error"] += fine
            return self._with_rows(torque, position, fine, *self._damped_hold(dq[fine]))
        if time.perf_counter() - start > self.config.slow_tick_s:
            counts["slow_tick"] += fine
            if self.config.enforce_watchdog:
                torque, position = self._with_rows(
                    torque, position, fine, *self._damped_hold(dq[fine])
                ).arrays()
                last = fine & self._has_last
                torque[last], position[last] = self._last_torque[last], self._last_position[last]
                return JointCommands(torque, position)
        wanted_torque, wanted_position = commands.torque_Nm, commands.position_rad
        good = fine
        if not _all_valid(wanted_torque, wanted_position):
            # some rows have no joint targets (NaN), some a bad value
            targets = ~np.isnan(wanted_position).all(axis=1)
            valid = _finite_rows(wanted_torque) & (~targets | _finite_rows(wanted_position))
            bad = fine & ~valid
            if bad.any():
                counts["bad_command"] += bad
                torque, position = self._with_rows(
                    torque, position, bad, *self._damped_hold(dq[bad])
                ).arrays()
                good = fine & valid
        rows = slice(None) if good is self._all or good.all() else good
        safe = self.filter_batch(
            wanted_torque[rows], wanted_position[rows], q[rows], dq[rows], rows
        )
        self._last_torque[rows], self._last_position[rows] = safe
        self._has_last[rows] = True
        return self._with_rows(torque, position, rows, *safe)

    def _with_rows(self, torque, position, rows, rows_torque, rows_position) -> JointCommands:
        """``torque`` and ``position`` (None: every row) with ``rows`` replaced."""
        if torque is None:
            if isinstance(rows, slice):  # every row: (N, 9) arrays of the layer's own
                return JointCommands.trusted(rows_torque, rows_position)
            torque = np.zeros((self.n, robot.N_JOINTS))
            position = np.full((self.n, robot.N_JOINTS), np.nan)
        torque[rows], position[rows] = rows_torque, rows_position
        return JointCommands(torque, position)

    def filter_batch(
        self,
        torque: np.ndarray,
        position: np.ndarray,
        q: np.ndarray,
        dq: np.ndarray,
        rows=slice(None),
    ) -> tuple[np.ndarray, np.ndarray]:
        """Limit guard, velocity damping and clipping of finite commands (B, 9) of the
        episodes ``rows``; NaN targets stay NaN (no target).

        Written for the 1 kHz loop: one stacked test ``|v − mid| > half`` over
        torque, target, q and q̇ finds the episodes with nothing near a limit; only
        for the others do the per-check corrections below run.
        """
        mid, half = self._bounds
        stacked = np.concatenate((torque, position, q, dq), axis=1)
        beyond = np.abs(stacked - mid) > half  # a NaN target compares False
        safe_position = clip_joint_targets(position, *self._soft_rows)
        if not any_true(beyond):
            return torque, safe_position
        near = beyond.any(axis=1)
        episodes = np.arange(self.n)[rows][near]
        torque = torque.copy()
        torque[near] = self._filter_near_limits(
            episodes, torque[near], position[near], q[near], dq[near]
        )
        return torque, safe_position

    def _filter_near_limits(self, episodes, torque, position, q, dq) -> np.ndarray:
        cfg, counts = self.config, self.count_arrays
        torque_over = np.abs(torque) > robot.TORQUE_LIMIT_NM
        self.clipped_ticks[episodes] += torque_over.reshape(-1, robot.N_FINGERS, 3).any(axis=2)
        target_over = (position < robot.JOINT_POS_LOW_RAD) | (position > robot.JOINT_POS_HIGH_RAD)
        counts["command_over_limits"][episodes] += (torque_over | target_over).any(axis=1)

        from_mid = q - self._soft_mid
        pushing_out = (np.abs(from_mid) > self._soft_half_range) & (from_mid * torque > 0.0)
        counts["joint_limit_guard"][episodes] += pushing_out.any(axis=1)
        torque = np.where(pushing_out, 0.0, torque)
        fast = np.abs(dq) > cfg.velocity_threshold_radps
        counts["velocity_damping"][episodes] += fast.any(axis=1)
        torque = torque - np.where(fast, cfg.velocity_damping_Nms_per_rad * dq, 0.0)
        return clip_torque(torque)

    def _damped_hold(self, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        torque = clip_torque(-self.config.hold_damping_Nms_per_rad * dq)
        return torque, np.full(dq.shape, np.nan)

    def _tracking_hold(self, lost: np.ndarray, q: np.ndarray, dq: np.ndarray):
        """Hold the last safe command's joint targets (or, without any, the joints where they
        were when tracking was lost), with its feed-forward torque: a grasp keeps squeezing."""
        starting = lost & ~self._holding
        if starting.any():
            last_targets = self._has_last & ~np.isnan(self._last_position).all(axis=1)
            held = np.where(last_targets[:, None], self._last_position, q)
            self._hold_position[starting] = clip_joint_targets(held[starting])
            self._holding |= starting
            self._any_holding = True
        feed_forward = np.where(self._has_last[:, None], self._last_torque, 0.0)
        rows = np.flatnonzero(lost)
        return self.filter_batch(
            feed_forward[rows], self._hold_position[rows], q[rows], dq[rows], rows
        )
