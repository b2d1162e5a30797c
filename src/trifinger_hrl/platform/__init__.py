"""One interface over the simulator and the real robot."""

from trifinger_hrl.platform.command import JointCommand, to_platform_action
from trifinger_hrl.platform.factory import (
    BACKENDS,
    SIMULATORS,
    Platform,
    PlatformUnavailableError,
    make_platform,
)

__all__ = [
    "BACKENDS",
    "SIMULATORS",
    "JointCommand",
    "Platform",
    "PlatformUnavailableError",
    "make_platform",
    "to_platform_action",
]
