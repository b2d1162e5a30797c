"""Grasp and carry: one state machine that returns a ``JointCommand`` every tick.

Phases::

    APPROACH ──► GRASP ──► CARRY ──(drop or lost contact)──► RELEASE ──► APPROACH

- APPROACH: each fingertip follows quintic legs through three key points, all
  outside the cube: above the pre-contact point, the pre-contact point
  (``clearance`` out from the face), then the contact itself, pressed
  ``squeeze_depth`` into the face.
- GRASP: hold the contact targets and ramp the squeezing force in.
- CARRY: the cube reference follows the ``CarryPlan``; fingertip targets are the
  reference plus the grasp's fixed offsets, plus an integral correction of the
  estimated cube error. Grasp forces come from the QP for the wrench
  ``m (a_ref + g)``. ``carry_mode`` picks how the targets are tracked:
  ``"force"`` (task-space impedance + QP forces + gravity) or ``"position"``
  (joint targets for the platform PD from a damped least-squares step, with the
  same feed-forward torques; its Jacobian terms are refreshed with the QP).
- RELEASE: fingertips back off up and out; once the cube is still, APPROACH again
  with new contacts from the planner.
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.control.cube_estimate import CubeEstimateConfig, CubeStateEstimator
from trifinger_hrl.control.grasp_qp import GraspForceQP, GraspQPConfig, unopposed
from trifinger_hrl.control.joint_control import (
    TipImpedanceGains,
    task_space_torque,
    tip_velocities,
)
from trifinger_hrl.control.kinematics import TriFingerKinematics, apply_blocks, dls_matrix
from trifinger_hrl.control.quintic import QuinticPath
from trifinger_hrl.geometry import Contacts, reduced_yaw, rot_z
from trifinger_hrl.platform.command import JointCommand
from trifinger_hrl.skills.carry_plan import CarryPlan, CarryTiming
from trifinger_hrl.task import Trajectory

GRAVITY_MPS2 = np.array([0.0, 0.0, 9.81])
CARRY_MODES = ("force", "position")


class Phase(enum.Enum):
    APPROACH = "approach"
    GRASP = "grasp"
    CARRY = "carry"
    RELEASE = "release"


@dataclass(frozen=True)
class CubeView:
    """What the contact planner is told when it must choose contacts."""

    t: int
    position_world_m: np.ndarray
    yaw_rad: float  # reduced modulo 90°
    goal_world_m: np.ndarray


ContactChooser = Callable[[CubeView], Contacts]


@dataclass(frozen=True)
class SkillConfig:
    carry_mode: str = "position"  # measured better than "force", see README
    tip_radius_m: float = 0.0095  # fingertip sphere radius
    clearance_m: float = 0.025  # pre-contact distance out from the face
    above_m: float = 0.04  # first key point this much above the pre-contact point
    squeeze_depth_m: float = 0.004  # contact target this far inside the face
    unopposed_squeeze_depth_m: float = 0.001  # … for a finger nothing presses against
    approach_leg_s: tuple[float, float, float] = (0.7, 0.4, 0.3)
    grasp_s: float = 0.3
    release_s: float = 0.5
    release_out_m: float = 0.04  # release: fingertips back off this far sideways…
    release_up_m: float = 0.05  # …and this far up
    still_tolerance_m: float = 0.001  # cube is still: two frames this close
    settle_timeout_s: float = 0.6  # after the release, approach at the latest this much later
    table_clearance_m: float = 0.002  # carried cube centre stays this far above half its width
    lost_contact_m: float = 0.025  # estimated cube slipped this far from the fingertips
    integral_gain_per_s: float = 1.5  # cube-error integral in the fingertip targets
    integral_limit_m: float = 0.02
    qp_period_ticks: int = 10  # QP forces (and, in position mode, DLS matrix and Jᵀf) at 100 Hz
    replan_after_pause_s: float = 0.05  # not stepped this long (a safety hold): re-plan
    timing: CarryTiming = field(default_factory=CarryTiming)
    gains: TipImpedanceGains = field(default_factory=TipImpedanceGains)
    qp: GraspQPConfig = field(default_factory=GraspQPConfig)
    estimate: CubeEstimateConfig = field(default_factory=CubeEstimateConfig)

    def __post_init__(self) -> None:
        if self.carry_mode not in CARRY_MODES:
            raise ValueError(f"carry_mode must be one of {CARRY_MODES}, got {self.carry_mode!r}")

    def with_settings(self, settings: Sequence[str]) -> SkillConfig:
        """A copy with ``"name=value"`` settings applied, e.g. ``timing.anticipation_s=0.3``.

        Raises:
            SettingError: for an unknown name or a value of the wrong type.
        """
        config = self
        for setting in settings:
            name, sep, value = setting.partition("=")
            if not sep:
                raise SettingError(f"setting {setting!r} is not of the form name=value")
            config = _replace_path(config, name.strip().split("."), value.strip(), setting)
        return config


class SettingError(ValueError):
    """A ``name=value`` setting that does not fit ``SkillConfig``."""


def _replace_path(config, path: list[str], value: str, setting: str):
    fields = {f.name: f for f in dataclasses.fields(config)}
    if path[0] not in fields:
        known = ", ".join(sorted(fields))
        raise SettingError(f"unknown setting {setting!r}; {path[0]!r} is not one of: {known}")
    current = getattr(config, path[0])
    if len(path) > 1:
        if not dataclasses.is_dataclass(current):
            raise SettingError(f"unknown setting {setting!r}: {path[0]!r} has no fields")
        new = _replace_path(current, path[1:], value, setting)
    else:
        if dataclasses.is_dataclass(current) or isinstance(current, tuple):
            raise SettingError(
                f"setting {setting!r}: {path[0]!r} cannot be set from the command line"
            )
        try:
            new = type(current)(value)
        except ValueError:
            raise SettingError(
                f"setting {setting!r}: {value!r} is not a {type(current).__name__}"
            ) from None
    try:
        return dataclasses.replace(config, **{path[0]: new})
    except ValueError as err:
        raise SettingError(f"setting {setting!r}: {err}") from None


@dataclass
class _Grasp:
    """Geometry of the current grasp, fixed from APPROACH to the end of CARRY."""

    cube_pos_world: np.ndarray  # where the cube was when the contacts were chosen
    tip_offsets_world: np.ndarray  # fingertip targets minus cube centre, (3, 3)
    inward_normals_world: np.ndarray  # (3, 3)
    legs: list[QuinticPath]
    camera_offset_at_grasp: np.ndarray | None = None


class GraspAndCarry:
    def __init__(
        self,
        choose_contacts: ContactChooser,
        config: SkillConfig = SkillConfig(),
        kinematics: TriFingerKinematics | None = None,
    ) -> None:
        self.config = config
        self.choose_contacts = choose_contacts
        self.kinematics = kinematics or TriFingerKinematics()
        self.qp = GraspForceQP(config.qp)
        self.estimator = CubeStateEstimator(config.estimate)
        self.trajectory: Trajectory | None = None
        self.drops = 0

    # -- episode ------------------------------------------------------------------
    def reset(self, trajectory: Trajectory) -> None:
        self.trajectory = trajectory
        self.estimator.reset()
        self.phase = Phase.APPROACH
        self.phase_start_s = 0.0
        self.drops = 0
        self.phase_changes: list[tuple[float, Phase]] = [(0.0, Phase.APPROACH)]  # (time [s], phase)
        self._grasp: _Grasp | None = None
        self._plan: CarryPlan | None = None
        self._release: QuinticPath | None = None
        self._integral = np.zeros(3)
        self._forces: np.ndarray | None = None  # QP fingertip forces [N], (3, 3)
        self._dls: np.ndarray | None = None  # DLS matrices J_iᵀ(J_i J_iᵀ + λI)⁻¹, (3, 3, 3)
        self._force_torque: np.ndarray | None = None  # Jᵀ f of the QP forces [N·m], (9,)
        self._ticks_since_qp = 0
        self._previous_frame_pos: np.ndarray | None = None
        self._cube_still = False

    def step(self, t: int, robot_observation, camera_observation) -> JointCommand:
        """Command for the next tick from the observations of step ``t``."""
        time_s = t * robot.CONTROL_DT_S
        q = np.asarray(robot_observation.position, dtype=float)
        dq = np.asarray(robot_observation.velocity, dtype=float)
        if self.phase is Phase.CARRY and self.config.carry_mode == "position":
            tips, jacobians = self.kinematics.tip_positions(q), None  # J only at 100 Hz
        else:
            tips, jacobians = self.kinematics.tips_and_jacobians(q)
        gravity = self.kinematics.gravity(q)
        pose = camera_observation.filtered_object_pose
        held = self.phase is Phase.CARRY
        cube_est = self.estimator.update(
            t, pose.position, camera_observation.cameras[0].timestamp, tips, held, pose.confidence
        )
        if self.estimator.new_frame:
            self._track_stillness()
        if self.estimator.skipped_steps:
            self._resume_after_pause(t, time_s)

        if self.phase is Phase.APPROACH and self._grasp is None:
            self._start_approach(t, time_s, tips, pose)
        if self.phase is Phase.APPROACH and self._grasp.legs[-1].done(time_s):
            self._enter(Phase.GRASP, time_s)
        if self.phase is Phase.GRASP and time_s - self.phase_start_s >= self.config.grasp_s:
            self._start_carry(time_s)
        if self.phase is Phase.CARRY and self._contact_lost():
            self._start_release(time_s, tips)
        if self.phase is Phase.RELEASE and self._settled(time_s):
            self._grasp = None
            self._enter(Phase.APPROACH, time_s)
            self._start_approach(t, time_s, tips, pose)

        if self.phase is Phase.CARRY:
            return self._carry_command(time_s, q, dq, tips, jacobians, gravity, cube_est)
        if jacobians is None:  # carry ended on this tick
            jacobians = self.kinematics.tip_jacobians(q)
        ref, vel_ref = self._free_tip_reference(time_s)
        squeeze = self._squeeze_force(time_s)
        tip_vel = tip_velocities(jacobians, dq)
        torque = task_space_torque(
            jacobians, tips, tip_vel, ref, vel_ref, squeeze, gravity, self.config.gains
        )
        return JointCommand(torque=torque)

    # -- phases -----------------------------------------------------------------------
    def _enter(self, phase: Phase, time_s: float) -> None:
        self.phase = phase
        self.phase_start_s = time_s
        self.phase_changes.append((time_s, phase))

    def _start_approach(self, t: int, time_s: float, tips: np.ndarray, pose) -> None:
        cfg = self.config
        cube_pos = self.estimator.camera_position.copy()  # the last confident frame
        yaw = reduced_yaw(np.asarray(pose.orientation, dtype=float))
        contacts = self.choose_contacts(CubeView(t, cube_pos, yaw, self.trajectory.active_goal(t)))
        world_from_cube = rot_z(yaw)  # the working frame: yaw reduced modulo 90°
        points, outward = contacts.in_world(cube_pos, world_from_cube)
        depth_m = np.where(unopposed(-outward), cfg.unopposed_squeeze_depth_m, cfg.squeeze_depth_m)
        touch = points + outward * (cfg.tip_radius_m - depth_m)[:, None]
        pre = points + outward * (cfg.tip_radius_m + cfg.clearance_m)
        above = pre + np.array([0.0, 0.0, cfg.above_m])
        legs, start, begin = [], tips, time_s
        for target, duration in zip((above, pre, touch), cfg.approach_leg_s, strict=True):
            legs.append(QuinticPath(start, target, duration, begin))
            start, begin = target, begin + duration
        self._grasp = _Grasp(cube_pos, touch - cube_pos, -outward, legs)

    def _start_carry(self, time_s: float) -> None:
        self._enter(Phase.CARRY, time_s)
        start = self._grasp.cube_pos_world
        self._plan = CarryPlan(self.trajectory, time_s, start, self.config.timing)
        self._integral = np.zeros(3)
        self._forces = None
        self._ticks_since_qp = 0

    def _start_release(self, time_s: float, tips: np.ndarray) -> None:
        self.drops += 1
        away = tips - tips.mean(axis=0)
        away[:, 2] = 0.0
        away /= np.maximum(np.linalg.norm(away, axis=1, keepdims=True), 1e-9)
        up = np.array([0.0, 0.0, self.config.release_up_m])
        target = tips + self.config.release_out_m * away + up
        self._release = QuinticPath(tips, target, self.config.release_s, time_s)
        self._grasp = None
        self._cube_still = False
        self._enter(Phase.RELEASE, time_s)

    def _resume_after_pause(self, t: int, time_s: float) -> None:
        """The policy was not stepped for a while (a safety hold, or late real-time ticks).

        The paths are functions of time, so after a pause they would jump ahead. A carry
        re-plans from the reference where it stopped (the hold kept the fingertips there,
        so the target does not jump); an approach starts again from the fingertips.
        """
        paused_t = t - self.estimator.skipped_steps - 1  # the last step we were called at
        if (t - paused_t) * robot.CONTROL_DT_S <= self.config.replan_after_pause_s:
            return
        if self.phase is Phase.CARRY:
            paused_at, _, _ = self._plan.evaluate(paused_t * robot.CONTROL_DT_S)
            self._plan = CarryPlan(self.trajectory, time_s, paused_at, self.config.timing)
        elif self.phase is Phase.APPROACH:
            self._grasp = None

    # -- helpers -----------------------------------------------------------------------
    def _settled(self, time_s: float) -> bool:
        """Released, and the cube at rest or ``settle_timeout_s`` over (noisy frames disagree)."""
        if not self._release.done(time_s):
            return False
        return self._cube_still or time_s >= self._release.end_time_s + self.config.settle_timeout_s

    def _track_stillness(self) -> None:
        position = self.estimator.camera_position
        if self._previous_frame_pos is not None:
            moved = np.linalg.norm(position - self._previous_frame_pos)
            self._cube_still = bool(moved < self.config.still_tolerance_m)
        self._previous_frame_pos = position

    def _contact_lost(self) -> bool:
        """The camera says the cube moved away from where the fingertips hold it."""
        offset = self.estimator.offset
        if offset is None:
            return False
        if self._grasp.camera_offset_at_grasp is None:
            self._grasp.camera_offset_at_grasp = offset.copy()
            return False
        slip = np.linalg.norm(offset - self._grasp.camera_offset_at_grasp)
        return bool(slip > self.config.lost_contact_m)

    def _free_tip_reference(self, time_s: float) -> tuple[np.ndarray, np.ndarray]:
        if self.phase is Phase.RELEASE:
            pos, vel, _ = self._release.evaluate(time_s)
            return pos, vel
        for leg in self._grasp.legs:
            if not leg.done(time_s) or leg is self._grasp.legs[-1]:
                pos, vel, _ = leg.evaluate(time_s)
                return pos, vel
        raise AssertionError("unreachable: the last leg always returns")

    def _squeeze_force(self, time_s: float) -> np.ndarray:
        if self.phase is not Phase.GRASP:
            return np.zeros((3, 3))
        ramp = min(1.0, (time_s - self.phase_start_s) / self.config.grasp_s)
        normals = self._grasp.inward_normals_world
        return normals * (ramp * self.qp.min_normal_forces_N(normals))[:, None]

    def _carry_command(self, time_s, q, dq, tips, jacobians, gravity, cube_est) -> JointCommand:
        cfg = self.config
        ref_pos, ref_vel, ref_acc = self._plan.evaluate(time_s)
        error = ref_pos - cube_est
        integral = self._integral + cfg.integral_gain_per_s * robot.CONTROL_DT_S * error
        self._integral = np.minimum(
            np.maximum(integral, -cfg.integral_limit_m), cfg.integral_limit_m
        )
        cube_target = ref_pos + self._integral
        floor_m = 0.5 * robot.CUBE_WIDTH_M + cfg.table_clearance_m
        if cube_target[2] < floor_m:
            # the table: a target below resting height drags the cube along it (and out of
            # the grasp); floor the target and keep the integral from winding up against it
            self._integral[2] = max(self._integral[2], min(0.0, floor_m - ref_pos[2]))
            cube_target = ref_pos + self._integral
            cube_target[2] = max(cube_target[2], floor_m)
        tip_ref = cube_target + self._grasp.tip_offsets_world
        position_mode = cfg.carry_mode == "position"
        if self._forces is None or self._ticks_since_qp >= cfg.qp_period_ticks:
            if jacobians is None:
                jacobians = self.kinematics.tip_jacobians(q)
            contacts = cube_est + self._grasp.tip_offsets_world
            wrench = np.concatenate([robot.CUBE_MASS_KG * (ref_acc + GRAVITY_MPS2), np.zeros(3)])
            solution = self.qp.solve(contacts, self._grasp.inward_normals_world, cube_est, wrench)
            self._forces = solution.forces_world_N
            self._ticks_since_qp = 0
            if position_mode:
                self._dls = dls_matrix(jacobians)
                self._force_torque = (self._forces[:, None, :] @ jacobians).ravel()  # Jᵀ f
        self._ticks_since_qp += 1
        if not position_mode:
            tip_vel = tip_velocities(jacobians, dq)
            torque = task_space_torque(
                jacobians, tips, tip_vel, tip_ref, ref_vel, self._forces, gravity, cfg.gains
            )
            return JointCommand(torque=torque)
        # joint targets: one damped least-squares step from the measured joints. Its
        # matrix and the force torques Jᵀf are refreshed with the QP (100 Hz): over 10 ms
        # J changes by a median 3e-6 and at most 1.3 % (seed 0, 60 s of carrying), and
        # the step itself is small (tracking error + squeeze depth).
        q_ref = q + apply_blocks(self._dls, tip_ref - tips)
        return JointCommand(torque=self._force_torque + gravity, position=q_ref)
