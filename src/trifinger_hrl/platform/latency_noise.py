"""Command latency and camera position noise over arrays of episodes: the one
implementation that every randomizing backend uses (``RandomizedPlatform`` with one
row, ``BatchedMujocoPlatform`` with N).

- ``CommandLatency``: episode ``i`` applies at tick ``k`` the action appended at tick
  ``k − latency_i``; before its first action arrives it holds (zero torque, the joints
  at their default position, clipped as ``to_platform_action`` clips the hold).
- ``FrameNoise``: each new camera frame of episode ``i`` (a new timestamp) gets one
  offset ``N(0, σ_i²)`` per axis, unclipped, drawn from the episode's own
  ``np.random.default_rng(noise_seed_i)``; the offset stays until the next frame.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from trifinger_hrl.platform.command import JointCommand, clip_joint_targets, clip_torque


def hold_action() -> tuple[np.ndarray, np.ndarray]:
    """The hold that a delayed episode applies before its first action: torque [N·m] and
    joint targets [rad], each (9,), as ``to_platform_action(JointCommand.hold())``."""
    hold = JointCommand.hold()
    return clip_torque(hold.torque), clip_joint_targets(hold.position)


class CommandLatency:
    """A ring of the last ``max(latency) + 1`` actions of N episodes."""

    def __init__(self, latency_steps: Sequence[int]) -> None:
        latency = np.asarray(latency_steps, dtype=np.int64)
        if latency.ndim != 1 or np.any(latency < 0):
            raise ValueError(f"latency_steps must be ≥ 0, got {latency.tolist()}")
        n = self.n = len(latency)
        self.size = int(latency.max()) + 1 if n else 1
        hold_torque, hold_position = hold_action()
        # row slot·N + i: episode i's action of the ticks k with k % size = slot
        self._torque = np.tile(hold_torque, (self.size * n, 1))
        self._position = np.tile(hold_position, (self.size * n, 1))
        # the rows applied at tick k: those of tick k − latency (a hold before tick 0)
        rows = np.arange(n)
        self._read = [((slot - latency) % self.size) * n + rows for slot in range(self.size)]
        self._uniform = bool(n == 0 or np.all(latency == latency[0]))

    @property
    def delays(self) -> bool:
        """False when no episode has latency (``push`` returns its input)."""
        return self.size > 1

    def push(
        self, k: int, torque_Nm: np.ndarray, position_rad: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Store tick ``k``'s actions, each (N, 9); the (N, 9) torques [N·m] and joint
        targets [rad] due now. The arrays returned are views of the ring: use them before
        the next ``push``."""
        if not self.delays:
            return torque_Nm, position_rad
        n, slot = self.n, k % self.size
        self._torque[slot * n : (slot + 1) * n] = torque_Nm
        self._position[slot * n : (slot + 1) * n] = position_rad
        rows = self._read[slot]
        if self._uniform:
            start = int(rows[0])
            return self._torque[start : start + n], self._position[start : start + n]
        return np.take(self._torque, rows, axis=0), np.take(self._position, rows, axis=0)


class FrameNoise:
    """Per-frame position noise of N episodes; an episode with ``None`` for its seed has
    none."""

    def __init__(self, noise_seeds: Sequence[int | None], std_m: Sequence[float]) -> None:
        self._rngs = [None if s is None else np.random.default_rng(s) for s in noise_seeds]
        self._std_m = [float(s) for s in std_m]
        self.offset_m = np.zeros((len(self._rngs), 3))
        self._seen_timestamp = np.full(len(self._rngs), np.nan)  # NaN: no frame seen yet
        self.active = any(rng is not None for rng in self._rngs)

    def offsets(self, timestamp: np.ndarray) -> np.ndarray:
        """The (N, 3) offsets [m] of the frames stamped ``timestamp`` (N,), drawing a new
        one for the episodes whose frame changed since the last call."""
        for i in np.flatnonzero(timestamp != self._seen_timestamp):
            rng = self._rngs[i]
            if rng is not None:
                self.offset_m[i] = rng.normal(0.0, self._std_m[i], 3)
        self._seen_timestamp = np.array(timestamp, dtype=float)
        return self.offset_m

    def observe(self, position_m: np.ndarray, timestamp: np.ndarray) -> np.ndarray:
        """The (N, 3) positions [m] of the frames stamped ``timestamp``, with their offsets."""
        return position_m + self.offsets(timestamp)
