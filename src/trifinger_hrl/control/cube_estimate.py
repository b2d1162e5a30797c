"""Cube position between camera frames.

The camera pose arrives at 10 Hz and ``CAMERA_DELAY_STEPS`` late. While the cube
is held, it moves rigidly with the fingertips, so::

    p̂(t) = c(t) + o,     c = mean of the three fingertip positions (1 kHz)

where the offset ``o`` is re-measured at each new frame against the fingertip
centroid at the frame's capture step: ``o ← o + α (p_cam − c(t − delay) − o)``.
When the cube is not held the estimate is the latest camera position. A frame
whose tracking confidence is below ``min_confidence`` (a misdetection) is not used:
the estimate goes on from the last good one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from trifinger_hrl import robot


@dataclass(frozen=True)
class CubeEstimateConfig:
    offset_gain: float = 0.5  # α, per camera frame
    min_confidence: float = 0.5  # frames tracked with less confidence are ignored
    delay_steps: int = robot.CAMERA_DELAY_STEPS


class CubeStateEstimator:
    def __init__(self, config: CubeEstimateConfig = CubeEstimateConfig()) -> None:
        self.config = config
        self._history = np.zeros((config.delay_steps + 1, 3))  # ring buffer of tip centroids
        self._offset: np.ndarray | None = None
        self._last_t: int | None = None  # step of the last update
        self._last_camera_pos: np.ndarray | None = None
        self._last_timestamp: float | None = None
        self.new_frame = False  # set on ticks where a new (confident) camera frame arrived
        self.skipped_steps = 0  # steps since the previous update, less one (a pause when > 0)

    def reset(self) -> None:
        self._last_t = None
        self.skipped_steps = 0
        self._offset = None
        self._last_camera_pos = None
        self._last_timestamp = None

    @property
    def offset(self) -> np.ndarray | None:
        """Current cube-centre-minus-fingertip-centroid offset [m], None when not held."""
        return self._offset

    @property
    def camera_position(self) -> np.ndarray | None:
        """Latest (delayed) camera position [m] of a confident frame."""
        return self._last_camera_pos

    def update(
        self,
        t: int,
        camera_pos_world: np.ndarray,
        camera_timestamp: float,
        tip_pos_world: np.ndarray,
        held: bool,
        confidence: float = 1.0,
    ) -> np.ndarray:
        """Estimate of the cube position at step ``t`` [m]."""
        centroid = tip_pos_world.sum(axis=0) / 3.0
        self.skipped_steps = 0 if self._last_t is None else max(t - self._last_t - 1, 0)
        if self.skipped_steps:
            # not called for a while (a safety hold keeps the joints still): the skipped
            # steps' centroids are this one, not what their ring slots last held
            skipped = np.arange(self._last_t + 1, t) % len(self._history)
            self._history[skipped] = centroid
        self._last_t = t
        self._history[t % len(self._history)] = centroid
        self.new_frame = camera_timestamp != self._last_timestamp and (
            confidence >= self.config.min_confidence or self._last_camera_pos is None
        )
        if self.new_frame:
            self._last_timestamp = camera_timestamp
            self._last_camera_pos = np.array(camera_pos_world, dtype=float)
        if not held:
            self._offset = None
            return self._last_camera_pos
        if self.new_frame or self._offset is None:
            captured = self._history[(t - self.config.delay_steps) % len(self._history)]
            measured = self._last_camera_pos - captured
            if self._offset is None:
                self._offset = measured
            else:
                self._offset = self._offset + self.config.offset_gain * (measured - self._offset)
        return centroid + self._offset
