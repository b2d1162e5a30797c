"""trifinger_hrl: hierarchical TriFinger controller (learned contacts over classical control).

Public interface::

    policy = trifinger_hrl.load_policy("default")
    policy.reset(trajectory)                      # [(t, [x, y, z]), ...]
    command = policy.act(t, robot_observation, camera_observation)
    action = trifinger_hrl.to_platform_action(platform, command)
"""

from trifinger_hrl.planner.policies import Policy, known_policies, load_policy
from trifinger_hrl.platform import JointCommand, make_platform, to_platform_action
from trifinger_hrl.task import InvalidTrajectoryError, Trajectory, load_trajectory

__version__ = "0.1.0"

__all__ = [
    "InvalidTrajectoryError",
    "JointCommand",
    "Policy",
    "Trajectory",
    "known_policies",
    "load_policy",
    "load_trajectory",
    "make_platform",
    "to_platform_action",
]
