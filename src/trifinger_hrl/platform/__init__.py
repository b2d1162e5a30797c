"""One interface over the simulator and the real robot."""

from trifinger_hrl.platform.command import JointCommand, clip_to_limits, to_platform_action
from trifinger_hrl.platform.factory import PLATFORM_KINDS, PlatformUnavailableError, make_platform

__all__ = [
    "PLATFORM_KINDS",
    "JointCommand",
    "PlatformUnavailableError",
    "clip_to_limits",
    "make_platform",
    "to_platform_action",
]
