"""One interface over the simulator and the real robot."""

from trifinger_hrl.platform.command import JointCommand, to_platform_action
from trifinger_hrl.platform.factory import (
    PLATFORM_KINDS,
    SIM_BACKENDS,
    PlatformUnavailableError,
    make_platform,
)

__all__ = [
    "PLATFORM_KINDS",
    "SIM_BACKENDS",
    "JointCommand",
    "PlatformUnavailableError",
    "make_platform",
    "to_platform_action",
]
