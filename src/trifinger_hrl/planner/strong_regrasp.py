"""After a drop, grasp where the grip is strongest (``SkillConfig.regrasp_candidates``).

A drop says that the grasp could not hold this cube there. The next grasp takes, of
the planner's contacts and ``count`` fixed candidates spread over the whole contact
space (drawn once, seeded), the contacts with the largest static capacity at the cube's
pose as the camera last saw it: ``control.grasp_capacity``'s heaviest cube that the
torque limits let the fingers hold still, at the grasp QP's friction coefficient,
among the contacts the fingertips reach. The planner's contacts win ties.

Cost: one inverse kinematics (pinocchio) and one small linear programme (scipy's HiGHS)
per candidate, 3–6 ms together on the project's machine, once per re-grasp: 0.2–0.4 s
for 64 candidates. That is little in a simulated episode, but it would stall the real
robot's 1 kHz tick, so the setting is off by default.
"""

from __future__ import annotations

import numpy as np

from trifinger_hrl.control.grasp_capacity import contacts_capacity
from trifinger_hrl.control.kinematics import TriFingerKinematics
from trifinger_hrl.geometry import Contacts
from trifinger_hrl.planner.contact_space import ACTION_DIM, contacts_from_action
from trifinger_hrl.skills.grasp_and_carry import CubeView

CANDIDATE_SEED = 0  # the candidates are the same in every run


class StrongestContacts:
    """Chooses a re-grasp's contacts by static capacity (module docstring)."""

    def __init__(self, count: int, friction_coefficient: float) -> None:
        if count < 1:
            raise ValueError(f"count must be ≥ 1, got {count}")
        rng = np.random.default_rng(CANDIDATE_SEED)
        self.candidate_actions = rng.uniform(-1.0, 1.0, (count, ACTION_DIM))
        self.friction_coefficient = friction_coefficient
        self._kinematics: TriFingerKinematics | None = None  # built on first use

    def capacity_kg(self, contacts: Contacts, view: CubeView) -> float:
        """Holdable mass [kg] of ``contacts`` at the cube's pose; 0 out of reach."""
        if self._kinematics is None:
            self._kinematics = TriFingerKinematics()
        return contacts_capacity(
            self._kinematics,
            contacts,
            view.position_world_m,
            view.yaw_rad,
            self.friction_coefficient,
        ).reached_mass_kg

    def choose(self, planned: Contacts, view: CubeView) -> Contacts:
        """The strongest of ``planned`` and the candidates (``planned`` on a tie)."""
        best, best_kg = planned, self.capacity_kg(planned, view)
        for action in self.candidate_actions:
            contacts = contacts_from_action(action, view.yaw_rad)
            capacity_kg = self.capacity_kg(contacts, view)
            if capacity_kg > best_kg:
                best, best_kg = contacts, capacity_kg
        return best
