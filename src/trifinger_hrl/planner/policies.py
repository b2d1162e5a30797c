"""The policy registry behind the public ``load_policy``: every policy by name.

A policy (``runtime.policy.Policy``) turns, every 1 kHz tick, the platform's
observations into a ``JointCommand``; the runner owns the loop.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.planner.config import PolicyConfig
from trifinger_hrl.planner.learned import ContactPlannerPolicy, learned_policy
from trifinger_hrl.platform.safety import SafetyConfig
from trifinger_hrl.runtime.policy import HoldPolicy, Policy
from trifinger_hrl.skills.grasp_and_carry import SkillConfig

__all__ = ["HoldPolicy", "Policy", "UnknownPolicyError", "known_policies", "load_policy"]


class UnknownPolicyError(TrifingerHrlError, ValueError):
    """``load_policy`` was given a name it does not know."""


Factory = Callable[[Sequence[str], int, object], Policy]  # (settings, episodes, kinematics)


def _hold(settings: Sequence[str], n: int, kinematics) -> Policy:
    if PolicyConfig().with_settings(settings).skills != SkillConfig():
        raise UnknownPolicyError("policy 'hold' takes no skill settings")
    if n != 1:
        raise UnknownPolicyError("policy 'hold' runs one episode at a time")
    return HoldPolicy()


def _heuristic(carry_mode: str) -> Factory:
    """TP: the skill policy without a planner (fixed contacts at the face centres)."""

    def make(settings: Sequence[str], n: int, kinematics) -> Policy:
        skills = SkillConfig(carry_mode=carry_mode)
        config = PolicyConfig(skills).with_settings(settings).skills
        return ContactPlannerPolicy(None, config, name="heuristic", n=n, kinematics=kinematics)

    return make


def _learned(name: str, model_path: str | None = None) -> Factory:
    def make(settings: Sequence[str], n: int, kinematics) -> Policy:
        config = PolicyConfig().with_settings(settings).skills
        return learned_policy(name, model_path, config=config, n=n, kinematics=kinematics)

    return make


_FACTORIES: dict[str, Factory] = {
    "hold": _hold,
    "heuristic-position": _heuristic("position"),
    "heuristic-force": _heuristic("force"),
    "sac": _learned("sac"),  # TP+CP+DR, shipped in trifinger_hrl/models (run as .npz)
    "sac-nodr": _learned("sac-nodr"),  # TP+CP (no randomization), shipped too
    "sac-mujoco": _learned("sac-mujoco"),  # TP+CP+DR trained on MuJoCo, shipped too
    "sac-mujoco-300": _learned("sac-mujoco-300"),  # the same, 300 batched episodes
}
_ALIASES: dict[str, str] = {
    "heuristic": "heuristic-position",  # the better carry mode, see README "Results"
    "default": "sac-mujoco-300",  # chosen by the rule in docs/results.md, see README "Results"
}


def batchable(name: str) -> bool:
    """Whether ``load_policy(name, n=N)`` works for N > 1 (every policy but ``hold``)."""
    return resolve_policy_name(name.partition(":")[0]) != "hold"


def known_policies() -> list[str]:
    """Names accepted by ``load_policy``, aliases included."""
    return sorted([*_FACTORIES, *_ALIASES])


def resolve_policy_name(name: str) -> str:
    """The registry name behind ``name`` (follows aliases such as ``"default"``)."""
    return _ALIASES.get(name, name)


def load_policy(
    name: str = "default", settings: Sequence[str] = (), n: int = 1, kinematics=None
) -> Policy:
    """Create a fresh policy by name, optionally with ``"name=value"`` settings (the
    skills' part of ``planner.config.PolicyConfig``; its ``safety.*`` part is the
    simulated run's, see ``simulation_safety``).

    ``n`` > 1 makes a policy of ``n`` episodes in lockstep (``reset_batch``,
    ``act_batch``); ``kinematics`` replaces its pinocchio kinematics (the batched
    rollouts pass ``ClosedFormKinematics``).

    ``"sac:PATH"`` loads the SAC planner saved at ``PATH`` instead of the shipped one:
    an exported actor ``.npz`` (numpy only) or an SB3 model, e.g. a ``train`` output's
    ``best_model.npz`` or ``best_model.zip``.

    Raises:
        UnknownPolicyError: for an unknown name; the message lists the known ones.
        InvalidModelError: for a model file that cannot be loaded.
    """
    base, sep, model_path = name.partition(":")
    if sep:
        if base != "sac" or not model_path:
            raise UnknownPolicyError(f"unknown policy {name!r}; only 'sac:PATH' takes a path")
        return _learned("sac", model_path)(tuple(settings), n, kinematics)
    factory = _FACTORIES.get(resolve_policy_name(name))
    if factory is None:
        raise UnknownPolicyError(
            f"unknown policy {name!r}; known policies: {', '.join(known_policies())}"
        )
    return factory(tuple(settings), n, kinematics)


def simulation_safety(settings: Sequence[str] = ()) -> SafetyConfig:
    """The safety layer of a simulated run with ``settings`` (their ``safety.*`` part)."""
    return PolicyConfig().with_settings(settings).safety


def policy_config(name: str = "default", settings: Sequence[str] = ()) -> PolicyConfig:
    """The resolved configuration a simulated run of ``name`` with ``settings`` uses (the
    policy's own skill defaults, e.g. ``heuristic-force``'s carry mode, included)."""
    skills = getattr(getattr(load_policy(name, settings), "skills", None), "config", None)
    return PolicyConfig(skills or SkillConfig(), simulation_safety(settings))
