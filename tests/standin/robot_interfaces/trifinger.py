"""Stand-in for ``robot_interfaces.trifinger``: only ``Action``."""

import numpy as np


class Action:
    def __init__(self, torque=None, position=None):
        self.torque = np.zeros(9) if torque is None else np.asarray(torque, dtype=float)
        self.position = (
            np.full(9, np.nan) if position is None else np.asarray(position, dtype=float)
        )
