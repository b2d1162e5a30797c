"""Grasp and carry: one state machine that returns a ``JointCommand`` every tick.

Phases::

    APPROACH ──► GRASP ──► CARRY ──(drop or lost contact)──► RELEASE ──► APPROACH

- APPROACH: each fingertip follows quintic legs through three key points, all
  outside the cube: above the pre-contact point, the pre-contact point
  (``clearance`` out from the face), then the contact itself, pressed
  ``squeeze_depth`` into the face.
- GRASP: hold the contact targets and ramp the squeezing force in.
- CARRY: the cube reference follows its carry plan (``CarryPlans``); fingertip targets are the
  reference plus the grasp's fixed offsets, plus an integral correction of the
  estimated cube error. Grasp forces come from the QP for the wrench
  ``m (a_ref + g)`` of the nominal mass. On the QP ticks the measured joint torques
  give an estimate of the mass carried (``carried_mass_kg``, ``control.load_estimate``),
  which no command uses yet. ``carry_mode`` picks how the targets are tracked:
  ``"force"`` (task-space impedance + QP forces + gravity) or ``"position"``
  (joint targets for the platform PD from a damped least-squares step, with the
  same feed-forward torques; its Jacobian terms are refreshed with the QP). After
  ``table_after_short_carries`` carries in a row lost within ``short_carry_s`` of the
  lift, the cube is carried along the table (height at rest, no vertical wrench) until
  the next goal switch, where it is lifted again.
- RELEASE: fingertips back off up and out; once the cube is still, APPROACH again
  with new contacts from the planner.

The state machine runs N episodes at once, each in its own phase: every state is an
array whose first axis is the episode. A tick evaluates each phase's law for the
episodes in that phase; phase changes (new contacts, a new carry plan, a release)
are rare and are made episode by episode. One episode — the real robot — is N = 1.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.control.cube_estimate import CubeEstimateConfig, CubeStateEstimator
from trifinger_hrl.control.grasp_qp import (
    GraspForceQP,
    GraspProblem,
    GraspQPConfig,
    solve_grasp_forces,
    unopposed,
)
from trifinger_hrl.control.joint_control import (
    TipImpedanceGains,
    task_space_torque,
    tip_velocities,
)
from trifinger_hrl.control.kinematics import TriFingerKinematics, apply_blocks, dls_matrix
from trifinger_hrl.control.load_estimate import CarriedMassEstimator, LoadEstimateConfig
from trifinger_hrl.control.quintic import PEAK_SPEED_FACTOR, check_durations, quintic_path
from trifinger_hrl.flags import all_true, any_true
from trifinger_hrl.geometry import Contacts, reduced_yaw, rot_z
from trifinger_hrl.platform.arrays import (
    CameraFrames,
    JointCommands,
    RobotObservations,
    RobotStates,
)
from trifinger_hrl.platform.command import JointCommand
from trifinger_hrl.skills.carry_plan import CarryPlans, CarryTiming
from trifinger_hrl.skills.hinge import onto_hinge
from trifinger_hrl.task import Trajectory

GRAVITY_MPS2 = np.array([0.0, 0.0, 9.81])
_NEVER = np.iinfo(np.int64).max  # a tick that never comes
CARRY_MODES = ("force", "position")


class Phase(enum.Enum):
    APPROACH = "approach"
    GRASP = "grasp"
    CARRY = "carry"
    RELEASE = "release"


PHASES = tuple(Phase)  # a phase's code in the state arrays is its index here
APPROACH, GRASP, CARRY, RELEASE = range(len(PHASES))


@dataclass(frozen=True)
class CubeView:
    """What the contact planner is told when it must choose contacts."""

    t: int
    position_world_m: np.ndarray
    yaw_rad: float  # reduced modulo 90°
    goal_world_m: np.ndarray


ContactChooser = Callable[[int, CubeView], Contacts]  # (episode, view) → contacts


@dataclass(frozen=True)
class SkillConfig:
    carry_mode: str = "position"  # measured better than "force", see README
    tip_radius_m: float = 0.0095  # fingertip sphere radius
    clearance_m: float = 0.025  # pre-contact distance out from the face
    above_m: float = 0.04  # first key point this much above the pre-contact point
    squeeze_depth_m: float = 0.004  # contact target this far inside the face
    unopposed_squeeze_depth_m: float = 0.001  # … for a finger nothing presses against
    lone_on_hinge: bool = False  # that finger presses through the pair's hinge (``hinge``)
    approach_leg_s: tuple[float, float, float] = (0.25, 0.15, 0.1)  # the shortest legs [s]
    # > 0: each approach leg lasts at least long enough that no fingertip's quintic
    # peaks above this speed; 0: the legs last approach_leg_s exactly [m/s]
    approach_tip_speed_mps: float = 0.6
    grasp_s: float = 0.1
    release_s: float = 0.5
    release_out_m: float = 0.04  # release: fingertips back off this far sideways…
    release_up_m: float = 0.05  # …and this far up
    still_tolerance_m: float = 0.001  # cube is still: two frames this close
    settle_timeout_s: float = 0.6  # after the release, approach at the latest this much later
    table_clearance_m: float = 0.002  # carried cube centre stays this far above half its width
    lost_contact_m: float = 0.025  # estimated cube slipped this far from the fingertips
    integral_gain_per_s: float = 1.5  # cube-error integral in the fingertip targets
    integral_limit_m: float = 0.02
    qp_period_ticks: int = 20  # QP forces (and, in position mode, DLS matrix and Jᵀf) at 50 Hz
    replan_after_pause_s: float = 0.05  # not stepped this long (a safety hold): re-plan
    regrasp_candidates: int = 0  # after a drop: the strongest of the planner's and these many
    # the search's answer counts this long after it began (simulation; ≥ its p99) [s]
    regrasp_search_latency_s: float = 0.46
    regrasp_table: bool = False  # after a drop: the strongest candidate, looked up
    timing: CarryTiming = field(default_factory=CarryTiming)
    # > 0: after this many carries in a row that each lost the cube within
    # ``short_carry_s`` of its lift, the episode carries it along the table (its height
    # held at rest, no vertical wrench) until the next goal switch, where it lifts
    # again; one more short carry then returns it to the table; 0: never
    table_after_short_carries: int = 3
    short_carry_s: float = 2.0
    gains: TipImpedanceGains = field(default_factory=TipImpedanceGains)
    qp: GraspQPConfig = field(default_factory=GraspQPConfig)
    estimate: CubeEstimateConfig = field(default_factory=CubeEstimateConfig)
    load: LoadEstimateConfig = field(default_factory=LoadEstimateConfig)

    def __post_init__(self) -> None:
        if self.carry_mode not in CARRY_MODES:
            raise ValueError(f"carry_mode must be one of {CARRY_MODES}, got {self.carry_mode!r}")
        check_durations("approach_leg_s", self.approach_leg_s)
        if not self.approach_tip_speed_mps >= 0.0:
            raise ValueError(
                f"approach_tip_speed_mps must be ≥ 0 (0: off), got {self.approach_tip_speed_mps}"
            )
        check_durations("grasp_s", self.grasp_s)
        check_durations("release_s", self.release_s)
        if self.table_after_short_carries < 0:
            count = self.table_after_short_carries
            raise ValueError(f"table_after_short_carries must be ≥ 0 (0: off), got {count}")
        check_durations("short_carry_s", self.short_carry_s)
        if self.regrasp_candidates < 0:
            raise ValueError(f"regrasp_candidates must be ≥ 0, got {self.regrasp_candidates}")
        if not self.regrasp_search_latency_s >= 0.0:
            raise ValueError(
                f"regrasp_search_latency_s must be ≥ 0, got {self.regrasp_search_latency_s}"
            )
        if self.regrasp_candidates and self.regrasp_table:
            raise ValueError(
                "regrasp_candidates and regrasp_table are two ways to re-grasp: pick one"
            )


class GraspAndCarry:
    """The skills of ``n`` episodes; ``step`` for one (N = 1), ``step_batch`` for all."""

    def __init__(
        self,
        choose_contacts: ContactChooser,
        config: SkillConfig = SkillConfig(),
        kinematics=None,
        n: int = 1,
    ) -> None:
        """``kinematics``: an object with ``tips_and_jacobians`` and ``gravity`` over (N, 9)
        configurations (``ClosedFormKinematics``, or by default pinocchio row by row)."""
        self.config = config
        self.choose_contacts = choose_contacts
        self.kinematics = kinematics or TriFingerKinematics().batch()
        self.n = n
        self._episodes = np.arange(n)  # every episode's index
        self.qp = GraspForceQP(config.qp)
        self.estimator = CubeStateEstimator(n, config.estimate)
        #: the carried mass, sampled on the QP ticks (``carried_mass_kg``)
        self.load = CarriedMassEstimator(
            n, config.qp_period_ticks * robot.CONTROL_DT_S, config.load
        )
        self._position_mode = config.carry_mode == "position"
        # the integral's gain per tick: ``gain * dt * e`` groups as ``(gain * dt) * e``
        self._integral_gain_per_tick = config.integral_gain_per_s * robot.CONTROL_DT_S
        self.trajectories: list[Trajectory] = []

    # -- episode ------------------------------------------------------------------
    def reset(self, trajectories: Trajectory | Sequence[Trajectory]) -> None:
        """Start the episodes: one trajectory each (a single one for N = 1)."""
        if isinstance(trajectories, Trajectory):
            trajectories = [trajectories]
        if len(trajectories) != self.n:
            raise ValueError(f"{len(trajectories)} trajectories for {self.n} episodes")
        n, cfg = self.n, self.config
        self.trajectories = list(trajectories)
        self.estimator.reset()
        self.load.reset()
        self.phase = np.full(n, APPROACH)
        # (N,) ``phase == CARRY`` and whether all are, kept by ``_enter``: read every tick
        self._carrying, self._all_carrying = np.zeros(n, dtype=bool), False
        self.phase_start_s = np.zeros(n)
        self.drops = np.zeros(n, dtype=int)
        self.total_drops = 0  # of all episodes
        #: per episode, ``(time [s], phase)`` at each change
        self.phase_changes: list[list[tuple[float, Phase]]] = [
            [(0.0, Phase.APPROACH)] for _ in range(n)
        ]
        # the grasp: fixed from the start of an approach to the end of its carry
        self._has_grasp = np.zeros(n, dtype=bool)
        self._grasp_cube_pos = np.zeros((n, 3))  # where the cube was when contacts were chosen
        self._tip_offsets = np.zeros((n, 3, 3))  # fingertip targets minus cube centre [m]
        self._normals = np.zeros((n, 3, 3))  # inward contact normals
        self._min_normal_N = np.zeros((n, 3))  # the QP's least normal force per finger
        #: (N, 3) the grasp's lone finger: its contact normal has no opposite one
        self.unopposed_fingers = np.zeros((n, 3), dtype=bool)
        self._qp_problems: list[GraspProblem | None] = [None] * n  # each grasp's QP
        self._leg_start = np.zeros((n, 3, 3, 3))  # approach legs: [episode, leg, finger, xyz]
        self._leg_end = np.zeros((n, 3, 3, 3))
        self._leg_begin_s = np.zeros((n, 3))
        self._leg_s = np.tile(np.array(cfg.approach_leg_s), (n, 1))  # (N, leg) [s]
        self._grasp_offset = np.zeros((n, 3))  # the estimator's offset once carrying
        self._grasp_offset_set = np.zeros(n, dtype=bool)
        # carry
        self._plans = CarryPlans(n, max(len(tr) for tr in self.trajectories), cfg.timing)
        #: (N,) carried along the table until the next goal switch
        #: (``table_after_short_carries``)
        self.on_table = np.zeros(n, dtype=bool)
        self._any_on_table = False
        self._table_until_s = np.full(n, np.inf)  # the switch at which it lifts again [s]
        self._short_carries = np.zeros(n, dtype=int)  # in a row, ending in a drop
        self._integral = np.zeros((n, 3))
        self._forces = np.zeros((n, 3, 3))  # QP fingertip forces [N]
        self._forces_wrench = np.full((n, 6), np.nan)  # … solved for this wrench (NaN: none)
        self._qp_due_t = np.full(n, _NEVER)  # tick at which a carry's QP is due next
        self._earliest_qp_t = _NEVER
        self._dls = np.zeros((n, 3, 3, 3))  # DLS matrices J_iᵀ(J_i J_iᵀ + λI)⁻¹
        self._force_torque = np.zeros((n, 9))  # Jᵀ f of the QP forces [N·m]
        # release
        self._release_start = np.zeros((n, 3, 3))
        self._release_end = np.zeros((n, 3, 3))
        self._release_begin_s = np.zeros(n)
        self._previous_frame_pos = np.zeros((n, 3))
        self._previous_frame_seen = np.zeros(n, dtype=bool)
        self._cube_still = np.zeros(n, dtype=bool)
        self._next_event_s = -np.inf  # run the phase changes on the first tick

    @property
    def carried_mass_kg(self) -> np.ndarray:
        """(N,) the mass [kg] the grasp carries, as its joint torques tell
        (``control.load_estimate``); NaN where not carrying or not yet known."""
        return np.where(self._carrying, self.load.mass_kg, np.nan)

    @property
    def carried_mass_samples(self) -> np.ndarray:
        """(N,) the samples behind ``carried_mass_kg`` (0 where not carrying)."""
        return np.where(self._carrying, self.load.samples, 0)

    def step(self, t: int, robot_observation, camera_observation) -> JointCommand:
        """Command for the next tick from the observations of step ``t`` (N = 1)."""
        commands = self.step_batch(
            t,
            RobotObservations.from_observation(robot_observation),
            CameraFrames.from_observation(camera_observation),
        )
        return commands.command()

    def step_batch(self, t: int, robots: RobotStates, camera: CameraFrames) -> JointCommands:
        """Commands for the next tick of every episode from the observations of step ``t``.

        ``robots``: ``RobotObservations``, whose joint torques feed the load estimate, or
        bare ``RobotStates`` (no estimate)."""
        time_s = t * robot.CONTROL_DT_S
        q, dq = robots.position_rad, robots.velocity_radps
        measured_torque = getattr(robots, "torque_Nm", None)
        kinematics, estimator = self.kinematics, self.estimator
        carrying, all_carrying = self._carrying, self._all_carrying
        # a position-mode carry needs J only for the QP (50 Hz), which takes the due
        # episodes' own; on one episode's QP tick (N = 1) one pass gives tips and J
        if self._position_mode and all_carrying and (self.n > 1 or t < self._earliest_qp_t):
            tips, jacobians = kinematics.tip_positions(q), None
        else:
            tips, jacobians = kinematics.tips_and_jacobians(q)
        gravity = kinematics.gravity(q)
        cube_est = estimator.update(
            t, camera.position_m, camera.timestamp_s, tips, carrying, camera.confidence
        )
        if estimator.changed:
            self._track_stillness(estimator.new_frame)
        if estimator.skipped_steps:
            self._resume_after_pause(t, time_s)
        if estimator.changed or time_s >= self._next_event_s:
            self._change_phases(t, time_s, tips, camera)
            carrying, all_carrying = self._carrying, self._all_carrying

        if all_carrying:  # the common tick: no gathering
            torque, position = self._carry_command(
                slice(None), t, q, dq, tips, jacobians, gravity, cube_est, measured_torque
            )
            if not self._position_mode:
                position = np.full((self.n, robot.N_JOINTS), np.nan)
            return JointCommands.trusted(torque, position)  # (N, 9) each, by construction
        torque = np.empty((self.n, robot.N_JOINTS))
        position = np.full((self.n, robot.N_JOINTS), np.nan)
        if any_true(carrying):
            c = np.flatnonzero(carrying)
            torque[c], position[c] = self._carry_command(
                c, t, q[c], dq[c], tips[c], jacobians, gravity[c], cube_est[c], measured_torque
            )
        f = np.flatnonzero(~carrying)
        if jacobians is None:  # carrying ended on this tick
            jacobians = kinematics.tips_and_jacobians(q)[1]
        ref, vel_ref = self._free_tip_reference(f, time_s)
        tip_vel = tip_velocities(jacobians[f], dq[f])
        squeeze = self._squeeze_force(f, time_s)
        torque[f] = task_space_torque(
            jacobians[f], tips[f], tip_vel, ref, vel_ref, squeeze, gravity[f], self.config.gains
        )
        return JointCommands(torque, position)

    # -- phases -----------------------------------------------------------------------
    def _change_phases(self, t: int, time_s: float, tips: np.ndarray, camera) -> None:
        """The transitions of the diagram above, in its order, for every episode."""
        cfg, phase = self.config, self.phase
        for i in np.flatnonzero((phase == APPROACH) & ~self._has_grasp):
            self._start_approach(i, t, time_s, tips[i], camera.orientation_xyzw[i])
        legs_done = time_s >= self._leg_begin_s[:, -1] + self._leg_s[:, -1]
        for i in np.flatnonzero((phase == APPROACH) & legs_done):
            self._enter(i, GRASP, time_s)
        for i in np.flatnonzero((phase == GRASP) & (time_s - self.phase_start_s >= cfg.grasp_s)):
            self._start_carry(i, time_s)
        for i in np.flatnonzero(self._contact_lost()):
            self._start_release(i, time_s, tips[i])
        for i in np.flatnonzero((phase == RELEASE) & self._settled(time_s)):
            self._has_grasp[i] = False
            self._enter(i, APPROACH, time_s)
            self._start_approach(i, t, time_s, tips[i], camera.orientation_xyzw[i])
        self._next_event_s = self._earliest_timed_change_s()

    def _earliest_timed_change_s(self) -> float:
        """A time [s] at or before which no phase changes unless a camera frame arrives.

        The ends of approach legs, of the grasp ramp and of the release (and its settle
        timeout) are known in advance; lost contacts and a still cube are seen only in
        new frames. ``_change_phases`` need not run before then; a small margin keeps
        rounding from making it late (it checks the exact conditions itself).
        """
        cfg, phase = self.config, self.phase
        release_end_s = self._release_begin_s + cfg.release_s
        times = np.select(
            [phase == APPROACH, phase == GRASP, phase == RELEASE],
            [
                np.where(self._has_grasp, self._leg_begin_s[:, -1] + self._leg_s[:, -1], -np.inf),
                self.phase_start_s + cfg.grasp_s,
                np.where(self._cube_still, release_end_s, release_end_s + cfg.settle_timeout_s),
            ],
            np.inf,
        )
        return float(times.min()) - 1e-6

    def _enter(self, i: int, phase: int, time_s: float) -> None:
        self.phase[i] = phase
        self.phase_start_s[i] = time_s
        self.phase_changes[i].append((time_s, PHASES[phase]))
        # a new array, never written in place: the estimator keeps the one it was given
        self._carrying = self.phase == CARRY
        self._all_carrying = all_true(self._carrying)

    def _start_approach(self, i: int, t: int, time_s: float, tips, quat_xyzw) -> None:
        cfg = self.config
        cube_pos = self.estimator.camera_position[i].copy()  # the last confident frame
        yaw = reduced_yaw(quat_xyzw)
        goal = self.trajectories[i].active_goal(t)
        contacts = self.choose_contacts(i, CubeView(t, cube_pos, yaw, goal))
        if cfg.lone_on_hinge:
            contacts = onto_hinge(contacts)
        world_from_cube = rot_z(yaw)  # the working frame: yaw reduced modulo 90°
        points, outward = contacts.in_world(cube_pos, world_from_cube)
        depth_m = np.where(unopposed(-outward), cfg.unopposed_squeeze_depth_m, cfg.squeeze_depth_m)
        touch = points + outward * (cfg.tip_radius_m - depth_m)[:, None]
        pre = points + outward * (cfg.tip_radius_m + cfg.clearance_m)
        above = pre + np.array([0.0, 0.0, cfg.above_m])
        self._leg_start[i] = (tips, above, pre)
        self._leg_end[i] = (above, pre, touch)
        self._leg_s[i] = self._leg_durations_s(self._leg_start[i], self._leg_end[i])
        begin = time_s
        for leg, duration in enumerate(self._leg_s[i]):
            self._leg_begin_s[i, leg] = begin
            begin = begin + duration
        self._has_grasp[i] = True
        self._grasp_cube_pos[i] = cube_pos
        self._tip_offsets[i] = touch - cube_pos
        self._normals[i] = -outward
        self._min_normal_N[i] = self.qp.min_normal_forces_N(-outward)
        self.unopposed_fingers[i] = unopposed(-outward)
        self._qp_problems[i] = self.qp.problem(self._tip_offsets[i], self._normals[i])
        self._forces_wrench[i] = np.nan
        self._grasp_offset_set[i] = False

    def _leg_durations_s(self, start_m: np.ndarray, end_m: np.ndarray) -> np.ndarray:
        """(3,) approach leg durations [s]: ``approach_leg_s``, each made at least
        ``PEAK_SPEED_FACTOR · d / v`` with ``d`` the farthest fingertip's way on the leg
        and ``v = approach_tip_speed_mps`` (a quintic of length d and duration T peaks at
        1.875 d / T)."""
        cfg = self.config
        shortest_s = np.array(cfg.approach_leg_s)
        if cfg.approach_tip_speed_mps <= 0.0:
            return shortest_s
        way_m = np.linalg.norm(end_m - start_m, axis=2).max(axis=1)  # (leg,)
        return np.maximum(shortest_s, PEAK_SPEED_FACTOR * way_m / cfg.approach_tip_speed_mps)

    def _start_carry(self, i: int, time_s: float) -> None:
        self._enter(i, CARRY, time_s)
        self.load.reset(i)
        self._plans.start(i, self.trajectories[i], time_s, self._grasp_cube_pos[i])
        self._integral[i] = 0.0
        self._qp_due_t[i] = -1  # now
        self._earliest_qp_t = -1

    def _start_release(self, i: int, time_s: float, tips: np.ndarray) -> None:
        self.drops[i] += 1
        self.total_drops += 1
        cfg = self.config
        short = time_s - self.phase_start_s[i] < cfg.short_carry_s
        self._short_carries[i] = self._short_carries[i] + 1 if short else 0
        if 0 < cfg.table_after_short_carries <= self._short_carries[i]:
            self.on_table[i] = self._any_on_table = True
            self._table_until_s[i] = self._next_switch_s(i, time_s)
        away = tips - tips.mean(axis=0)
        away[:, 2] = 0.0
        away /= np.maximum(np.linalg.norm(away, axis=1, keepdims=True), 1e-9)
        up = np.array([0.0, 0.0, self.config.release_up_m])
        self._release_start[i] = tips
        self._release_end[i] = tips + self.config.release_out_m * away + up
        self._release_begin_s[i] = time_s
        self._qp_due_t[i] = _NEVER
        self._has_grasp[i] = False
        self._cube_still[i] = False
        self._enter(i, RELEASE, time_s)

    def _resume_after_pause(self, t: int, time_s: float) -> None:
        """Episodes whose policy was not stepped for a while (a safety hold, late ticks).

        The paths are functions of time, so after a pause they would jump ahead. A carry
        re-plans from the reference where it stopped (the hold kept the fingertips there,
        so the target does not jump); an approach starts again from the fingertips.
        """
        paused_t = t - self.estimator.skipped_steps - 1  # the last step we were called at
        if (t - paused_t) * robot.CONTROL_DT_S <= self.config.replan_after_pause_s:
            return
        for i in range(self.n):
            if self.phase[i] == CARRY:
                paused_at = self._plans.position(paused_t * robot.CONTROL_DT_S, [i])[0]
                self._plans.start(i, self.trajectories[i], time_s, paused_at)
            elif self.phase[i] == APPROACH:
                self._has_grasp[i] = False
        self._next_event_s = -np.inf

    # -- helpers -----------------------------------------------------------------------
    def _next_switch_s(self, i: int, time_s: float) -> float:
        """The time [s] of episode ``i``'s first goal switch after ``time_s`` (inf: none)."""
        trajectory = self.trajectories[i]
        k = trajectory.goal_index(round(time_s / robot.CONTROL_DT_S)) + 1
        return trajectory.start_steps[k] * robot.CONTROL_DT_S if k < len(trajectory) else np.inf

    def _lift_again(self, time_s: float, floor_m: float) -> None:
        """The episodes on the table whose goal has switched leave it: a carry re-plans
        from its reference (at rest height) to the new goal, and one more short carry
        returns it to the table."""
        for i in np.flatnonzero(self.on_table & (time_s >= self._table_until_s)):
            self.on_table[i], self._table_until_s[i] = False, np.inf
            self._short_carries[i] = self.config.table_after_short_carries - 1
            if self.phase[i] == CARRY:
                start = self._plans.position(time_s, [i])[0]
                start[2] = floor_m
                self._plans.start(i, self.trajectories[i], time_s, start)
        self._any_on_table = any_true(self.on_table)

    def _settled(self, time_s: float) -> np.ndarray:
        """Released, and the cube at rest or ``settle_timeout_s`` over (noisy frames disagree)."""
        end_s = self._release_begin_s + self.config.release_s
        timed_out = time_s >= end_s + self.config.settle_timeout_s
        return (time_s >= end_s) & (self._cube_still | timed_out)

    def _track_stillness(self, new_frame: np.ndarray) -> None:
        position = self.estimator.camera_position
        moved = np.linalg.norm(position - self._previous_frame_pos, axis=1)
        compare = new_frame & self._previous_frame_seen
        self._cube_still = np.where(
            compare, moved < self.config.still_tolerance_m, self._cube_still
        )
        self._previous_frame_pos = np.where(new_frame[:, None], position, self._previous_frame_pos)
        self._previous_frame_seen |= new_frame

    def _contact_lost(self) -> np.ndarray:
        """(N,) carrying, and the camera says the cube moved away from where the fingertips
        hold it (against the offset at the first frame of the carry)."""
        offset = self.estimator.offset
        measured = (self.phase == CARRY) & self.estimator.offset_valid
        first = measured & ~self._grasp_offset_set
        if first.any():
            self._grasp_offset[first] = offset[first]
            self._grasp_offset_set |= first
        slip = np.linalg.norm(offset - self._grasp_offset, axis=1)
        return measured & ~first & (slip > self.config.lost_contact_m)

    def _free_tip_reference(self, f, time_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Fingertip targets and their velocities of the episodes ``f`` not carrying."""
        begin = self._leg_begin_s[f]
        leg_s = self._leg_s[f]
        done = time_s >= begin + leg_s
        leg = np.minimum(done[:, :-1].sum(axis=1), 2)  # the first leg not done, or the last
        rows = np.arange(len(begin))
        ref, vel, _ = quintic_path(
            self._leg_start[f][rows, leg],
            self._leg_end[f][rows, leg],
            leg_s[rows, leg],
            begin[rows, leg],
            time_s,
        )
        releasing = self.phase[f] == RELEASE
        if releasing.any():
            r = np.flatnonzero(releasing)
            episodes = self._episodes[f][r]
            ref[r], vel[r], _ = quintic_path(
                self._release_start[episodes],
                self._release_end[episodes],
                np.full(len(r), self.config.release_s),
                self._release_begin_s[episodes],
                time_s,
            )
        return ref, vel

    def _squeeze_force(self, f, time_s: float) -> np.ndarray:
        """The squeeze ramped in during GRASP [N] (B, 3, 3); zero in the other phases."""
        grasping = (self.phase[f] == GRASP)[:, None, None]
        ramp = np.minimum(1.0, (time_s - self.phase_start_s[f]) / self.config.grasp_s)
        squeeze = self._normals[f] * (ramp[:, None] * self._min_normal_N[f])[:, :, None]
        return np.where(grasping, squeeze, 0.0)

    def _carry_command(self, c, t, q, dq, tips, all_jacobians, gravity, cube_est, all_torque):
        """Torques and joint targets (B, 9) of the carrying episodes ``c``.

        ``all_jacobians``: every episode's tip Jacobians, or None where they were not
        needed this tick (then they are computed for the QP's episodes only);
        ``all_torque``: every episode's measured joint torques (None: not measured).
        """
        cfg = self.config
        time_s = t * robot.CONTROL_DT_S
        floor_m = 0.5 * robot.CUBE_WIDTH_M + cfg.table_clearance_m
        if self._any_on_table and time_s >= self._table_until_s.min():
            self._lift_again(time_s, floor_m)
        position_mode, qp_due = self._position_mode, t >= self._earliest_qp_t
        if position_mode and not qp_due:  # the reference's rates are not used
            ref_pos, ref_vel, ref_acc = self._plans.position(time_s, c), None, None
        else:
            ref_pos, ref_vel, ref_acc = self._plans.evaluate(time_s, c)
        if self._any_on_table:  # along the table: its height held at rest
            table = self.on_table[c]
            ref_pos[table, 2] = floor_m
            if ref_vel is not None:
                ref_vel[table, 2] = ref_acc[table, 2] = 0.0
        error = ref_pos - cube_est
        integral = self._integral[c] + self._integral_gain_per_tick * error
        integral = np.minimum(np.maximum(integral, -cfg.integral_limit_m), cfg.integral_limit_m)
        if self._any_on_table:
            integral[table, 2] = 0.0  # no height to correct: the table holds it
        cube_target = ref_pos + integral
        low = cube_target[:, 2] < floor_m
        if any_true(low):
            # the table: a target below resting height drags the cube along it (and out of
            # the grasp); floor the target and keep the integral from winding up against it
            integral[low, 2] = np.maximum(
                integral[low, 2], np.minimum(0.0, floor_m - ref_pos[low, 2])
            )
            cube_target = ref_pos + integral
            cube_target[low, 2] = np.maximum(cube_target[low, 2], floor_m)
        self._integral[c] = integral
        offsets = self._tip_offsets[c]
        tip_ref = cube_target[:, None] + offsets
        if qp_due:
            self._solve_qp(c, t, q, dq, all_jacobians, ref_acc, gravity, cube_est, all_torque)
        if not position_mode:
            jacobians = all_jacobians[c]
            tip_vel = tip_velocities(jacobians, dq)
            torque = task_space_torque(
                jacobians,
                tips,
                tip_vel,
                tip_ref,
                ref_vel[:, None, :],
                self._forces[c],
                gravity,
                cfg.gains,
            )
            return torque, np.nan
        # joint targets: one damped least-squares step from the measured joints. Its
        # matrix and the force torques Jᵀf are refreshed with the QP (50 Hz): over 20 ms
        # J changes by a median 4e-6 and at most 2.1 % (seed 0, 60 s of carrying), and
        # the step itself is small (tracking error + squeeze depth).
        q_ref = q + apply_blocks(self._dls[c], tip_ref - tips)
        return self._force_torque[c] + gravity, q_ref

    def _solve_qp(self, c, t, q, dq, all_jacobians, ref_acc, gravity, cube_est, all_torque) -> None:
        """Grasp forces (and, in position mode, DLS matrices and Jᵀf) of the episodes of
        ``c`` whose QP is due at tick ``t``, and their load samples; the rows of the other
        arrays are ``c``'s (``all_jacobians``' and ``all_torque``'s: every episode's)."""
        due = t >= self._qp_due_t[c]
        if any_true(due):
            fresh = self._episodes[c][due]
            wrenches = np.zeros((len(fresh), 6))  # [force, torque]: no torque about the centre
            wrenches[:, :3] = robot.CUBE_MASS_KG * (ref_acc[due] + GRAVITY_MPS2)
            if self._any_on_table:
                wrenches[self.on_table[fresh], 2] = 0.0  # the table carries the weight
            # a grasp held still asks the same wrench again and again: the same problem and
            # wrench give the same forces, so only a changed wrench is solved
            changed = ~(wrenches == self._forces_wrench[fresh]).all(axis=1)
            if any_true(changed):
                solve = fresh[changed]
                self._forces[solve] = solve_grasp_forces(
                    [self._qp_problems[i] for i in solve], wrenches[changed]
                )
                self._forces_wrench[solve] = wrenches[changed]
            forces = self._forces[fresh]
            self._qp_due_t[fresh] = t + self.config.qp_period_ticks
            if all_jacobians is None:
                jacobians = self.kinematics.tips_and_jacobians(q[due])[1]
            else:
                jacobians = all_jacobians[fresh]
            if all_torque is not None:
                self.load.update(
                    fresh,
                    jacobians,
                    dq[due],
                    all_torque[fresh],
                    gravity[due],
                    cube_est[due, 2],
                    ref_acc[due, 2],
                )
            if self._position_mode:
                self._dls[fresh] = dls_matrix(jacobians)
                jf = forces[:, :, None, :] @ jacobians  # Jᵀ f per finger
                self._force_torque[fresh] = jf.reshape(len(fresh), robot.N_JOINTS)
        self._earliest_qp_t = self._qp_due_t.min()
