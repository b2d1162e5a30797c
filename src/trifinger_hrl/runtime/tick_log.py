"""A compact log of every tick (``.npz``): the logger ``./run`` writes it with, and the
loader (``plots.tick_log`` draws it).

Arrays, one row per tick ``t``:

=======================  ======  ==========================================
name                     shape   content
=======================  ======  ==========================================
t                        (N,)    step index
robot_position           (N, 9)  joint positions [rad]
robot_velocity           (N, 9)  joint velocities [rad/s]
robot_torque             (N, 9)  measured joint torques [N·m]
object_position          (N, 3)  camera (filtered) cube position [m]
object_orientation       (N, 4)  cube quaternion (x, y, z, w)
object_timestamp         (N,)    camera frame timestamp [s]
object_confidence        (N,)    tracking confidence
command_torque           (N, 9)  torque sent [N·m] (after the safety layer)
command_position         (N, 9)  joint targets sent [rad], NaN where none
status                   (N,)    index into ``status_names``
interventions            (N,)    safety interventions so far (cumulative)
=======================  ======  ==========================================
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trifinger_hrl.atomic import atomic_path
from trifinger_hrl.errors import TrifingerHrlError

LOG_FIELDS = (
    "t",
    "robot_position",
    "robot_velocity",
    "robot_torque",
    "object_position",
    "object_orientation",
    "object_timestamp",
    "object_confidence",
    "command_torque",
    "command_position",
    "status",
    "interventions",
    "status_names",
)


class TickLogger:
    """Tick hook that fills preallocated arrays; ``save`` writes them atomically."""

    def __init__(self, n_steps: int) -> None:
        self._n = 0
        self._arrays = {
            "t": np.zeros(n_steps, dtype=np.int64),
            "robot_position": np.zeros((n_steps, 9)),
            "robot_velocity": np.zeros((n_steps, 9)),
            "robot_torque": np.zeros((n_steps, 9)),
            "object_position": np.zeros((n_steps, 3)),
            "object_orientation": np.zeros((n_steps, 4)),
            "object_timestamp": np.zeros(n_steps),
            "object_confidence": np.zeros(n_steps),
            "command_torque": np.zeros((n_steps, 9)),
            "command_position": np.full((n_steps, 9), np.nan),
            "status": np.zeros(n_steps, dtype=np.int16),
            "interventions": np.zeros(n_steps, dtype=np.int64),
        }
        self._status_names: list[str] = []

    def __call__(self, tick) -> None:
        k, a = self._n, self._arrays
        robots, camera = tick.robots, tick.camera  # row 0: the one episode
        a["t"][k] = tick.t
        a["robot_position"][k] = robots.position_rad[0]
        a["robot_velocity"][k] = robots.velocity_radps[0]
        a["robot_torque"][k] = robots.torque_Nm[0]
        a["object_position"][k] = camera.position_m[0]
        a["object_orientation"][k] = camera.orientation_xyzw[0]
        a["object_timestamp"][k] = camera.timestamp_s[0]
        a["object_confidence"][k] = camera.confidence[0]
        if tick.commands is not None:
            a["command_torque"][k] = tick.commands.torque_Nm[0]
            a["command_position"][k] = tick.commands.position_rad[0]
        status = tick.policy.status
        if status not in self._status_names:
            self._status_names.append(status)
        a["status"][k] = self._status_names.index(status)
        a["interventions"][k] = tick.safety.counts.total()
        self._n += 1

    def arrays(self) -> dict[str, np.ndarray]:
        """The rows of the ticks logged so far, by field (``status_names`` included)."""
        arrays = {name: values[: self._n] for name, values in self._arrays.items()}
        return arrays | {"status_names": np.array(self._status_names)}

    def save(self, path: str | Path) -> Path:
        """Write ``path`` (.npz) via a temporary file, so no partial log is left behind."""
        path = Path(path)
        with atomic_path(path, suffix=".npz") as tmp:
            np.savez_compressed(tmp, **self.arrays())
        return path


class InvalidLogError(TrifingerHrlError, ValueError):
    """A file that is not a tick log of this package."""


def load_tick_log(path: str | Path) -> dict[str, np.ndarray]:
    path = Path(path)
    if not path.is_file():
        raise InvalidLogError(f"log not found: {path}")
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [name for name in LOG_FIELDS if name not in data.files]
            if missing:
                raise InvalidLogError(f"{path} is not a tick log: missing {', '.join(missing)}")
            return {name: data[name] for name in LOG_FIELDS}
    except (OSError, ValueError) as err:
        if isinstance(err, InvalidLogError):
            raise
        raise InvalidLogError(f"cannot read {path} as a tick log: {err}") from None
