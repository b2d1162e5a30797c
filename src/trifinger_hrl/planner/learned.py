"""The skill policy: ``GraspAndCarry`` with fixed (TP) or learned (TP+CP, TP+CP+DR) contacts.

``ContactPlannerPolicy`` runs ``GraspAndCarry`` and takes the contacts of every new
grasp from a 6-number action. A *decision* is due at the start of the episode, when
the goal changes and after every drop; the latest action is the one the next grasp
uses. With no planner the action stays at zero, which is the paper's TP: every finger
at the centre of its home face (the ``heuristic`` policies). The planner is either

- a ``planner`` callable, queried at the tick a decision is due: the SAC actor exported
  to numpy (``numpy_actor``; the shipped models run so, without torch) or an SB3 model, or
- the training environment, which stops the episode there and calls
  ``set_action`` (``HighLevelEnv``).

Both therefore choose at the same moments from the same observation.

The planner's action ``a ∈ [−1, 1]⁶`` maps to the contact-space action
``LEARNED_ACTION_SCALE · a``: a trust region around the fixed TP contacts (``a = 0``)
that keeps every contact on its finger's home face, up to ±1.5 cm sideways and
±1 cm in height. The full space also reaches the neighbouring faces; in the first
training runs its random contacts dropped the cube so often that 150 decisions
taught nothing (deterministic evaluation −30 814, see README).

With ``SkillConfig.regrasp_candidates`` > 0 (off by default), a grasp after a drop
takes the strongest of the planner's contacts and that many fixed candidates over the
whole contact space instead (``strong_regrasp``). That search is slow (0.2–0.4 s for
64), so it runs beside the tick (``deferred_search``): it starts once the re-grasp's
planned contacts are known, and the approach takes its answer only if it is there
(in simulation: ``regrasp_search_latency_s`` after the start; on the robot, after
``search_in_worker``: once a worker process returned it), else the planner's. With
``SkillConfig.regrasp_table`` (off by default) it takes the strongest of the shipped
table's candidates around the cube's pose, looked up in microseconds (``regrasp_table``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.flags import any_true
from trifinger_hrl.geometry import Contacts, reduced_yaw
from trifinger_hrl.planner.contact_space import (
    ACTION_DIM,
    LEARNED_ACTION_SCALE,
    contacts_from_action,
)
from trifinger_hrl.planner.deferred_search import DeferredSearch, SimulatedLatency, WorkerProcess
from trifinger_hrl.planner.numpy_actor import InvalidModelError, NumpyActor
from trifinger_hrl.planner.observation import planner_observation
from trifinger_hrl.planner.regrasp_table import shipped_table
from trifinger_hrl.planner.strong_regrasp import StrongestContacts
from trifinger_hrl.platform.arrays import (
    CameraFrames,
    JointCommands,
    RobotObservations,
    RobotStates,
)
from trifinger_hrl.platform.command import JointCommand
from trifinger_hrl.runtime.policy import Policy
from trifinger_hrl.skills.grasp_and_carry import (
    CARRY,
    GRASP,
    PHASES,
    CubeView,
    GraspAndCarry,
    SkillConfig,
)
from trifinger_hrl.task import Trajectory

Planner = Callable[[np.ndarray], np.ndarray]  # observation → action in [−1, 1]⁶
MODEL_DIR = Path(__file__).resolve().parent.parent / "models"
# the SB3 checkpoints; each ships with its actor exported beside it as ``<stem>.npz``
SHIPPED_MODELS = {
    "sac": "sac_tp_cp_dr.zip",
    "sac-nodr": "sac_tp_cp.zip",
    "sac-mujoco": "sac_tp_cp_dr_mujoco.zip",  # TP+CP+DR trained on the MuJoCo backend
    # TP+CP+DR on MuJoCo in batched rounds: the best model of 400 episodes (after 300)
    "sac-mujoco-300": "sac_tp_cp_dr_mujoco_300.zip",
}


class ContactPlannerPolicy(Policy):
    """The skills with a contact planner, for ``n`` episodes at once.

    ``act`` is the ``Policy`` interface of one episode (N = 1); ``reset_batch`` and
    ``act_batch`` run N episodes in lockstep, each with its own decisions.
    """

    name = "planner"

    def __init__(
        self,
        planner: Planner | None = None,
        config: SkillConfig | None = None,
        name: str = "",
        n: int = 1,
        kinematics=None,
    ) -> None:
        super().__init__()
        self.n = n
        config = config or SkillConfig()
        self.skills = GraspAndCarry(self._choose_contacts, config, kinematics, n)
        self._regrasp = None  # re-grasps after a drop take the planner's contacts…
        self.search: DeferredSearch | None = None  # …or the answer of this search
        if config.regrasp_candidates:
            search = _strongest_search(config.regrasp_candidates, config.qp.friction_coefficient)
            self.search = DeferredSearch(
                SimulatedLatency(search, config.regrasp_search_latency_s), n
            )
        elif config.regrasp_table:
            self._regrasp = shipped_table()  # looked up in microseconds: on the tick
        self.planner = planner
        self.name = name or self.name
        self.actions = np.zeros((n, ACTION_DIM))

    def reset(self, trajectory) -> None:
        super().reset(trajectory)
        self.reset_batch([self.trajectory])

    def reset_batch(self, trajectories: Sequence[Trajectory]) -> None:
        """Start N episodes, one trajectory each."""
        self.trajectories = list(trajectories)
        self.skills.reset(self.trajectories)
        self.actions = np.zeros((self.n, ACTION_DIM))
        self.decisions_due = np.ones(self.n, dtype=bool)
        self._drops_seen = np.zeros(self.n, dtype=int)
        self._total_drops_seen = 0
        self._goal_seen = np.zeros(self.n, dtype=int)
        goals = max(len(trajectory) for trajectory in self.trajectories)
        # goal start steps; the padding (at least one column) never comes
        self._switch_steps = np.full((self.n, goals + 1), np.iinfo(np.int64).max)
        for i, trajectory in enumerate(self.trajectories):
            self._switch_steps[i, : len(trajectory)] = trajectory.start_steps
        self._earliest_switch = 0  # the next step at which some episode's goal changes
        self._search_due = np.zeros(self.n, dtype=bool)  # a drop: search on the next tick
        self._followed_frame_s = np.full(self.n, np.nan)  # the last frame a search followed

    @property
    def decision_due(self) -> bool:
        """Episode 0 wants new contacts (the training environment stops here)."""
        return bool(self.decisions_due[0])

    @property
    def status(self) -> str:
        return PHASES[self.skills.phase[0]].value

    @property
    def drops(self) -> int:
        return int(self.skills.drops[0])

    @property
    def phase_changes(self) -> list[tuple[float, str]]:
        return self.phase_changes_of(0)

    @property
    def drops_per_episode(self) -> np.ndarray:
        """(N,) drops (or lost contacts) of each episode so far."""
        return self.skills.drops

    def phase_changes_of(self, episode: int) -> list[tuple[float, str]]:
        """``(time [s], phase)`` at every phase change of ``episode``."""
        return [(time_s, phase.value) for time_s, phase in self.skills.phase_changes[episode]]

    @property
    def held(self) -> np.ndarray:
        """(N,) the cube is in the fingers (grasping or carrying)."""
        return np.isin(self.skills.phase, (GRASP, CARRY))

    def observation(self, t: int, camera_observation, episode: int = 0) -> np.ndarray:
        pose = camera_observation.filtered_object_pose
        return self.observation_of(t, pose.position, pose.orientation, episode)

    def observation_of(self, t: int, cube_pos, cube_quat, episode: int) -> np.ndarray:
        """The planner observation of ``episode`` at step ``t`` from a cube pose."""
        held = bool(self.held[episode])
        return planner_observation(t, cube_pos, cube_quat, self.trajectories[episode], held)

    def set_action(self, action: np.ndarray, episode: int = 0) -> None:
        """Contacts for the episode's next grasp, as a planner action (clipped to [−1, 1])."""
        action = np.asarray(action, dtype=float).reshape(ACTION_DIM)
        if not np.all(np.isfinite(action)):
            raise ValueError(f"planner action must be finite, got {action}")
        self.actions[episode] = np.clip(action, -1.0, 1.0)
        self.decisions_due[episode] = False

    def act(self, t: int, robot_observation, camera_observation) -> JointCommand:
        commands = self.act_batch(
            t,
            RobotObservations.from_observation(robot_observation),  # torques: the load
            CameraFrames.from_observation(camera_observation),
        )
        return commands.command()

    def act_batch(self, t: int, robots: RobotStates, camera: CameraFrames) -> JointCommands:
        """Commands of all episodes for the next tick; a planner decides where one is due."""
        if self.planner is not None and any_true(self.decisions_due):
            for i in np.flatnonzero(self.decisions_due):
                observation = self.observation_of(
                    t, camera.position_m[i], camera.orientation_xyzw[i], i
                )
                self.set_action(self.planner(observation), i)
        if self.search is not None:
            if any_true(self._search_due):
                self._start_searches(t, camera)
            elif any_true(self.search.pending):
                self._follow_searches(t, camera)
        commands = self.skills.step_batch(t, robots, camera)
        if t + 1 >= self._earliest_switch or self.skills.total_drops != self._total_drops_seen:
            drops = self.skills.drops
            goal_next = (self._switch_steps <= t + 1).sum(axis=1) - 1
            dropped = drops > self._drops_seen
            changed = dropped | (goal_next != self._goal_seen)
            self._search_due |= dropped
            self._drops_seen, self._total_drops_seen = drops.copy(), self.skills.total_drops
            self._goal_seen = goal_next
            self.decisions_due |= changed
            self._earliest_switch = self._switch_steps[np.arange(self.n), goal_next + 1].min()
        return commands

    @property
    def config(self) -> SkillConfig:
        """The skills' configuration (the re-grasp options with it)."""
        return self.skills.config

    def search_in_worker(self) -> None:
        """Run the re-grasp search in a worker process, on the robot's own time (a
        search pending is dropped); without a search, nothing changes."""
        if self.search is not None:
            config = self.config
            self.search.close()
            make = partial(
                _strongest_search, config.regrasp_candidates, config.qp.friction_coefficient
            )
            self.search = DeferredSearch(WorkerProcess(make), self.n)

    def _start_searches(self, t: int, camera: CameraFrames) -> None:
        """Start the re-grasp search of each episode that dropped the cube, for its
        planned contacts at the cube's pose now."""
        for i in np.flatnonzero(self._search_due):
            view = self._view(i, t, camera)
            self.search.start(i, self._planned(i, view), view, t * robot.CONTROL_DT_S)
        self._search_due[:] = False

    def _follow_searches(self, t: int, camera: CameraFrames) -> None:
        """Search again where the cube went, for each pending search whose episode sees
        it on a new confident frame (a lost or unsure frame leaves the search as it is;
        a frame already followed would give the same pose again)."""
        pending = self.search.pending
        new_frame = camera.timestamp_s != self._followed_frame_s
        self._followed_frame_s[pending] = camera.timestamp_s[pending]
        confident = camera.confidence >= self.skills.estimator.config.min_confidence
        for i in np.flatnonzero(pending & new_frame & confident):
            if (
                np.isfinite(camera.position_m[i]).all()
                and np.isfinite(camera.orientation_xyzw[i]).all()
            ):
                view = self._view(i, t, camera)
                self.search.follow(i, self._planned(i, view), view, t * robot.CONTROL_DT_S)

    def _view(self, episode: int, t: int, camera: CameraFrames) -> CubeView:
        return CubeView(
            t,
            camera.position_m[episode].copy(),
            reduced_yaw(camera.orientation_xyzw[episode]),
            self.trajectories[episode].active_goal(t),
        )

    def _planned(self, episode: int, view: CubeView) -> Contacts:
        return contacts_from_action(LEARNED_ACTION_SCALE * self.actions[episode], view.yaw_rad)

    def _choose_contacts(self, episode: int, view: CubeView) -> Contacts:
        planned = self._planned(episode, view)
        if not self.skills.drops[episode]:
            return planned
        if self.search is not None:
            answer = self.search.take(episode, view, view.t * robot.CONTROL_DT_S)
            return planned if answer is None else answer
        return planned if self._regrasp is None else self._regrasp.choose(planned, view)


def _strongest_search(count: int, friction_coefficient: float):
    """``StrongestContacts.choose`` of ``count`` candidates (module level: a worker
    process builds it by name)."""
    return StrongestContacts(count, friction_coefficient).choose


def sb3_planner(model) -> Planner:
    """The deterministic (mean) action of an SB3 model."""

    def plan(observation: np.ndarray) -> np.ndarray:
        action, _ = model.predict(observation, deterministic=True)
        return action

    return plan


def load_sac_model(path: str | Path):
    """Load a SAC planner checkpoint on the CPU and check that it fits the planner's spaces.

    Raises:
        InvalidModelError: for a missing, corrupt or mismatching file.
    """
    from trifinger_hrl.planner.observation import OBS_DIM
    from trifinger_hrl.quiet import silenced_stderr

    with silenced_stderr():  # SB3 imports the old gym where installed, which prints
        from stable_baselines3 import SAC

    path = Path(path)
    if not path.is_file():
        raise InvalidModelError(f"planner model {path} does not exist")
    try:
        model = SAC.load(path, device="cpu")
    except Exception as err:  # SB3 raises many kinds for a bad zip
        raise InvalidModelError(f"cannot load planner model {path}: {err}") from None
    if model.observation_space.shape != (OBS_DIM,) or model.action_space.shape != (ACTION_DIM,):
        raise InvalidModelError(
            f"planner model {path} has observation {model.observation_space.shape} and "
            f"action {model.action_space.shape}; expected ({OBS_DIM},) and ({ACTION_DIM},)"
        )
    return model


def load_planner(path: str | Path) -> Planner:
    """The deterministic planner saved at ``path``: an exported ``.npz`` actor (read with
    numpy, no torch) or else an SB3 SAC checkpoint.

    Raises:
        InvalidModelError: for a missing, corrupt or mismatching file.
    """
    path = Path(path)
    if path.suffix == ".npz":
        return NumpyActor.load(path)
    return sb3_planner(load_sac_model(path))


def learned_policy(
    name: str, model_path: str | Path | None = None, config=None, n: int = 1, kinematics=None
) -> ContactPlannerPolicy:
    """A ``ContactPlannerPolicy`` driven by a SAC planner: the one at ``model_path``, else
    the shipped actor of ``name`` (its ``.npz``, so torch is not imported)."""
    if model_path is None:
        model_path = (MODEL_DIR / SHIPPED_MODELS[name]).with_suffix(".npz")
    planner = load_planner(model_path)
    return ContactPlannerPolicy(planner, config, name=name, n=n, kinematics=kinematics)
