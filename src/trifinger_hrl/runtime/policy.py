"""What the episode loop runs: a ``Policy`` answers every 1 kHz tick with a ``JointCommand``.

A policy turns the platform's observations of step ``t`` into the command for the next
tick. It never steps the platform: the runner owns the loop.
"""

from __future__ import annotations

import abc

from trifinger_hrl.platform.command import JointCommand
from trifinger_hrl.task import Trajectory, TrajectorySource, load_trajectory


class Policy(abc.ABC):
    """Base class: ``reset`` once per episode, then ``act`` every tick."""

    name: str = "policy"

    def __init__(self) -> None:
        self.trajectory: Trajectory | None = None

    def reset(self, trajectory: TrajectorySource) -> None:
        """Start an episode on ``trajectory``: anything ``load_trajectory`` takes.

        That is a ``Trajectory``, ``[(t, [x, y, z]), ...]`` (also ``mct.sample_goal()``'s
        numpy form), ``{"goal": [...]}``, JSON text or a file path.
        """
        self.trajectory = load_trajectory(trajectory)

    @property
    def status(self) -> str:
        """A short word for what the policy is doing now (logged every tick)."""
        return self.name

    @property
    def drops(self) -> int:
        """How often the cube was dropped (or a contact lost) in this episode."""
        return 0

    @property
    def phase_changes(self) -> list[tuple[float, str]]:
        """``(time [s], phase)`` at every change of what the policy does; empty if it has none."""
        return []

    @abc.abstractmethod
    def act(self, t: int, robot_observation, camera_observation) -> JointCommand:
        """Command for the next tick, from the observations of step ``t``."""


class HoldPolicy(Policy):
    """Keeps every joint at the default position: the do-nothing baseline."""

    name = "hold"

    def act(self, t: int, robot_observation, camera_observation) -> JointCommand:
        return JointCommand.hold()
