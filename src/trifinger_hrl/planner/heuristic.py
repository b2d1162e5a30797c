"""The paper's TP baseline: fixed, hand-chosen contacts (face centres), classical carry."""

from __future__ import annotations

import numpy as np

from trifinger_hrl.geometry import Contacts
from trifinger_hrl.planner.contact_space import ACTION_DIM, contacts_from_action
from trifinger_hrl.planner.policies import Policy
from trifinger_hrl.platform.command import JointCommand
from trifinger_hrl.skills.grasp_and_carry import (
    ContactChooser,
    CubeView,
    GraspAndCarry,
    SkillConfig,
)

HEURISTIC_ACTION = np.zeros(ACTION_DIM)  # every finger at the centre of its home face


def heuristic_contacts(view: CubeView) -> Contacts:
    return contacts_from_action(HEURISTIC_ACTION, view.yaw_rad)


class SkillPolicy(Policy):
    """A policy that runs ``GraspAndCarry`` with a contact chooser of its own."""

    def __init__(self, choose_contacts: ContactChooser, config: SkillConfig | None) -> None:
        super().__init__()
        self.skills = GraspAndCarry(choose_contacts, config or SkillConfig())

    def reset(self, trajectory) -> None:
        super().reset(trajectory)
        self.skills.reset(self.trajectory)

    @property
    def status(self) -> str:
        return self.skills.phase.value

    @property
    def drops(self) -> int:
        return self.skills.drops

    @property
    def phase_changes(self) -> list[tuple[float, str]]:
        return [(time_s, phase.value) for time_s, phase in self.skills.phase_changes]

    def act(self, t: int, robot_observation, camera_observation) -> JointCommand:
        return self.skills.step(t, robot_observation, camera_observation)


class HeuristicPolicy(SkillPolicy):
    name = "heuristic"

    def __init__(self, config: SkillConfig | None = None) -> None:
        super().__init__(heuristic_contacts, config)
