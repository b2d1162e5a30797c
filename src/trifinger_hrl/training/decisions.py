"""The planner's decision process: the MDP that ``HighLevelEnv`` (one episode) and the
batched rounds (``batch_collect``, N episodes) both train on.

N official episodes run in lockstep (``runtime.batch.BatchLoop``) under a
``ContactPlannerPolicy``. A decision is due when an episode starts, its goal changes or
its cube is dropped; the loop stops after the tick that makes one due. A decision made
at tick ``k₀`` and closed at the next one, tick ``k``, earned

    r = Σ_{k₀ ≤ s < k} 0.001·exp(−300‖p_goal(s) − p_cube(s)‖²) − drop_penalty · drops

(the paper's tracking reward on the true cube pose, and a penalty per drop in between).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from trifinger_hrl.planner.learned import ContactPlannerPolicy
from trifinger_hrl.platform.arrays import CameraFrames
from trifinger_hrl.platform.safety import SIMULATION_SAFETY
from trifinger_hrl.runtime.batch import BatchLoop
from trifinger_hrl.task import Trajectory, paper_reward


@dataclass(frozen=True)
class Outcome:
    """What one episode's decision earned, from its tick to the next decision's."""

    tracking: float  # the paper's reward summed over those ticks
    drops: int  # drops (or lost contacts) in between
    reward: float  # tracking − drop_penalty · drops


class DecisionProcess:
    """N episodes of ``policy`` on ``platform`` (a batch platform, or a ``FrontendBatch``
    of one), advanced from decision to decision."""

    def __init__(
        self,
        policy: ContactPlannerPolicy,
        trajectories: Sequence[Trajectory],
        platform,
        n_steps: int,
        drop_penalty: float,
    ) -> None:
        self.policy, self.platform, self.drop_penalty = policy, platform, drop_penalty
        self.trajectories = list(trajectories)
        self.loop = BatchLoop(
            policy, self.trajectories, platform, n_steps, safety_config=SIMULATION_SAFETY
        )
        n = len(self.trajectories)
        self._decided_k = np.full(n, -1)  # tick of each episode's open decision; −1: none
        self._decided_drops = np.zeros(n, dtype=int)  # its drops when it was made

    @property
    def done(self) -> bool:
        return self.loop.done

    @property
    def due(self) -> np.ndarray:
        """The episodes whose decision is due now (ascending)."""
        return np.flatnonzero(self.policy.decisions_due)

    @property
    def camera(self) -> CameraFrames:
        """The camera frames the policy saw last (before the first tick: step 0's)."""
        camera = self.loop.camera
        return self.platform.camera_observation(0) if camera is None else camera

    def observation(self, i: int, camera: CameraFrames | None = None) -> np.ndarray:
        """Episode ``i``'s planner observation now (float32), from ``camera``'s frames."""
        camera = self.camera if camera is None else camera
        o = self.policy.observation_of(
            self.loop.k, camera.position_m[i], camera.orientation_xyzw[i], i
        )
        return o.astype(np.float32)

    def decide(self, i: int, action: np.ndarray) -> None:
        """Episode ``i``'s contacts for its next grasp; this decision is open from now."""
        self.policy.set_action(action, i)
        self._decided_k[i] = self.loop.k
        self._decided_drops[i] = self.policy.drops_per_episode[i]

    def is_open(self, i: int) -> bool:
        return bool(self._decided_k[i] >= 0)

    def close(self, i: int) -> Outcome:
        """Close episode ``i``'s open decision: what it earned up to now."""
        k0, k = int(self._decided_k[i]), self.loop.k
        goals = self.trajectories[i].goals_of_steps(k0, k)
        tracking = paper_reward(goals, self.loop.cube_pos_world_m[k0:k, i])
        drops = int(self.policy.drops_per_episode[i]) - int(self._decided_drops[i])
        self._decided_k[i] = -1
        return Outcome(tracking, drops, tracking - self.drop_penalty * drops)

    def run_to_decision(self, stop_k: int | None = None) -> None:
        """Advance until a decision is due, tick ``stop_k`` or the end."""
        policy = self.policy
        self.loop.run(stop_k=stop_k, stop_after_tick=lambda: policy.decisions_due.any())
