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
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.platform.command import JointCommand, clip_joint_targets, clip_torque

ActFunction = Callable[[int, object, object], JointCommand]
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
    """Ticks on which each intervention happened."""

    command_over_limits: int = 0  # the policy's command left trifingerpro_limits: clipped
    joint_limit_guard: int = 0  # torque towards a joint limit removed inside the margin
    velocity_damping: int = 0  # damping added above the velocity threshold
    bad_robot_observation: int = 0  # NaN/inf in position or velocity: safe hold
    bad_command: int = 0  # NaN/inf in the policy's command: safe hold
    policy_error: int = 0  # the policy raised: safe hold
    tracking_lost: int = 0  # object pose unusable: hold
    slow_tick: int = 0  # policy slower than slow_tick_s (last safe command repeated if enforced)

    def total(self) -> int:
        return sum(asdict(self).values())

    def summary(self) -> str:
        items = [f"{name}={count}" for name, count in asdict(self).items() if count]
        return ", ".join(items) if items else "none"


def _finite(*arrays) -> bool:
    """All entries finite (a sum is NaN or inf as soon as one entry is; cheaper than isfinite)."""
    total = 0.0
    for values in arrays:
        total += float(values.sum()) if isinstance(values, np.ndarray) else float(np.sum(values))
    return math.isfinite(total)


class TrackingMonitor:
    """Decides whether the camera's object pose can be trusted at this tick."""

    def __init__(self, config: SafetyConfig) -> None:
        self.config = config
        self._max_age_steps = config.max_pose_age_s / robot.CONTROL_DT_S
        self._frame_seen_t: int | None = None  # time index at which the current frame arrived
        self._accepted_pos: np.ndarray | None = None
        self._accepted_stamp: float | None = None
        self._rejected_pos: np.ndarray | None = None
        self._last_stamp: float | None = None
        self._ok = True

    def ok(self, t: int, camera_observation) -> bool:
        """Whether the pose at time index ``t`` can be used.

        The pose's age is counted in robot time steps since its frame first arrived
        (its timestamp changed), so it never compares the camera's clock with the
        robot's: on the robot they are different devices.
        """
        pose = camera_observation.filtered_object_pose
        stamp = float(camera_observation.cameras[0].timestamp)
        position = np.asarray(pose.position, dtype=float)
        if pose.confidence <= 0.0 or not _finite(position, pose.orientation, stamp):
            return False
        if stamp != self._last_stamp:  # a new frame: check it, then trust it until the next
            self._last_stamp, self._frame_seen_t = stamp, t
            self._ok = self._plausible(position, stamp)
        return self._ok and t - self._frame_seen_t <= self._max_age_steps

    def _plausible(self, position: np.ndarray, stamp: float) -> bool:
        cfg = self.config
        if self._accepted_pos is None:
            self._accept(position, stamp)
            return True
        dt = max(stamp - self._accepted_stamp, 0.0)
        reach = cfg.max_cube_speed_mps * dt + cfg.jump_slack_m
        agrees_with_rejected = (
            self._rejected_pos is not None
            and np.linalg.norm(position - self._rejected_pos) <= cfg.jump_slack_m
        )
        if np.linalg.norm(position - self._accepted_pos) <= reach or agrees_with_rejected:
            self._accept(position, stamp)
            return True
        self._rejected_pos = position
        return False

    def _accept(self, position: np.ndarray, stamp: float) -> None:
        self._accepted_pos, self._accepted_stamp, self._rejected_pos = position, stamp, None


class SafetyLayer:
    def __init__(self, config: SafetyConfig = SafetyConfig()) -> None:
        self.config = config
        self.counts = InterventionCounts()
        #: ticks on which the policy asked finger i for a torque beyond the limit (clipped)
        self.torque_clipped_ticks_per_finger = np.zeros(robot.N_FINGERS, dtype=int)
        self.tracking = TrackingMonitor(config)
        self._last_safe: JointCommand | None = None
        self._hold_position: np.ndarray | None = None
        self._soft_low = robot.JOINT_POS_LOW_RAD + config.joint_soft_margin_rad
        self._soft_high = robot.JOINT_POS_HIGH_RAD - config.joint_soft_margin_rad
        self._soft_mid = (self._soft_low + self._soft_high) / 2
        self._soft_half_range = (self._soft_high - self._soft_low) / 2
        # mid and half width of every bound the stacked test in ``filter`` checks
        torque_mid, torque_half = np.zeros(robot.N_JOINTS), np.full(9, robot.TORQUE_LIMIT_NM)
        speed_half = np.full(robot.N_JOINTS, config.velocity_threshold_radps)
        self._bounds_torque = (
            np.concatenate((torque_mid, self._soft_mid, torque_mid)),
            np.concatenate((torque_half, self._soft_half_range, speed_half)),
        )
        self._bounds_both = (
            np.concatenate((torque_mid, _JOINT_MID_RAD, self._soft_mid, torque_mid)),
            np.concatenate((torque_half, _JOINT_HALF_RANGE_RAD, self._soft_half_range, speed_half)),
        )

    def command(
        self, t: int, robot_observation, camera_observation, act: ActFunction
    ) -> JointCommand:
        """A safe command for the next tick; never raises."""
        q = np.asarray(robot_observation.position, dtype=float)
        dq = np.asarray(robot_observation.velocity, dtype=float)
        if not _finite(q, dq):
            self.counts.bad_robot_observation += 1
            return JointCommand(torque=np.zeros(robot.N_JOINTS))
        try:
            tracking_ok = self.tracking.ok(t, camera_observation)
        except (AttributeError, TypeError, ValueError, IndexError):
            tracking_ok = False
        if not tracking_ok:
            self.counts.tracking_lost += 1
            return self._tracking_hold(q, dq)
        self._hold_position = None

        start = time.perf_counter()
        try:
            command = act(t, robot_observation, camera_observation)
        except Exception:  # noqa: BLE001  (a fault in the policy must not stop the loop)
            self.counts.policy_error += 1
            return self._damped_hold(dq)
        if time.perf_counter() - start > self.config.slow_tick_s:
            self.counts.slow_tick += 1
            if self.config.enforce_watchdog:
                return self._last_safe if self._last_safe is not None else self._damped_hold(dq)
        if not isinstance(command, JointCommand) or not _finite(
            command.torque, *(() if command.position is None else (command.position,))
        ):
            self.counts.bad_command += 1
            return self._damped_hold(dq)
        safe = self.filter(command, q, dq)
        self._last_safe = safe
        return safe

    def filter(self, command: JointCommand, q: np.ndarray, dq: np.ndarray) -> JointCommand:
        """Limit guard, velocity damping and clipping of a finite command.

        Written for the 1 kHz loop: one stacked test ``|v − mid| > half`` over
        torque, target, q and q̇ finds the common tick where nothing is near a
        limit; only then do the per-check corrections below run.
        """
        torque, position = command.torque, command.position
        if position is None:
            stacked, (mid, half) = np.concatenate((torque, q, dq)), self._bounds_torque
        else:
            stacked, (mid, half) = np.concatenate((torque, position, q, dq)), self._bounds_both
        if not (np.abs(stacked - mid) > half).any():
            if position is not None:
                position = clip_joint_targets(position, self._soft_low, self._soft_high)
            return JointCommand.trusted(torque, position)
        return self._filter_near_limits(torque, position, q, dq)

    def _filter_near_limits(self, torque, position, q, dq) -> JointCommand:
        cfg = self.config
        torque_over = np.abs(torque) > robot.TORQUE_LIMIT_NM
        over = bool(torque_over.any())
        self.torque_clipped_ticks_per_finger += torque_over.reshape(robot.N_FINGERS, 3).any(axis=1)
        if position is not None:
            over = over or bool(
                (position < robot.JOINT_POS_LOW_RAD).any()
                or (position > robot.JOINT_POS_HIGH_RAD).any()
            )
            position = clip_joint_targets(position, self._soft_low, self._soft_high)
        self.counts.command_over_limits += int(over)

        from_mid = q - self._soft_mid
        beyond = np.abs(from_mid) > self._soft_half_range
        if beyond.any():
            pushing_out = beyond & (from_mid * torque > 0.0)
            if pushing_out.any():
                self.counts.joint_limit_guard += 1
                torque = np.where(pushing_out, 0.0, torque)
        if dq.max() > cfg.velocity_threshold_radps or dq.min() < -cfg.velocity_threshold_radps:
            fast = np.abs(dq) > cfg.velocity_threshold_radps
            self.counts.velocity_damping += 1
            torque = torque - np.where(fast, cfg.velocity_damping_Nms_per_rad * dq, 0.0)
        return JointCommand.trusted(clip_torque(torque), position)

    def _damped_hold(self, dq: np.ndarray) -> JointCommand:
        torque = -self.config.hold_damping_Nms_per_rad * dq
        return JointCommand(torque=clip_torque(torque))

    def _tracking_hold(self, q: np.ndarray, dq: np.ndarray) -> JointCommand:
        """Hold the last safe command's joint targets (or, without any, the joints where they
        were when tracking was lost), with its feed-forward torque: a grasp keeps squeezing."""
        last = self._last_safe
        if self._hold_position is None:
            held = q if last is None or last.position is None else last.position
            self._hold_position = clip_joint_targets(held)
        feed_forward = np.zeros(robot.N_JOINTS) if last is None else last.torque
        return self.filter(JointCommand(torque=feed_forward, position=self._hold_position), q, dq)
