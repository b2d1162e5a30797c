"""Contact planning and the policies that ``load_policy`` knows."""

from trifinger_hrl.planner.policies import (
    HoldPolicy,
    Policy,
    UnknownPolicyError,
    known_policies,
    load_policy,
)

__all__ = ["HoldPolicy", "Policy", "UnknownPolicyError", "known_policies", "load_policy"]
