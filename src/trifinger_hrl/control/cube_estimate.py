"""Cube position between camera frames, for every episode of a batch.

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
from trifinger_hrl.flags import all_true, any_true


@dataclass(frozen=True)
class CubeEstimateConfig:
    offset_gain: float = 0.5  # α, per camera frame
    min_confidence: float = 0.5  # frames tracked with less confidence are ignored
    delay_steps: int = robot.CAMERA_DELAY_STEPS


class CubeStateEstimator:
    """One estimate per episode; every array has the episode as its first axis.

    Attributes (read them, do not write):
        offset: cube centre minus fingertip centroid [m] (N, 3); valid where ``held``
            was true at the last update.
        camera_position: latest camera position [m] of a confident frame (N, 3).
        new_frame: (N,) true on ticks where a new confident frame arrived.
        changed: a new frame arrived or an offset was measured on this tick (any episode).
        skipped_steps: steps since the previous update, less one (a pause when > 0); the
            episodes of a batch are updated together, so it is one number.
    """

    def __init__(self, n: int = 1, config: CubeEstimateConfig = CubeEstimateConfig()) -> None:
        self.config = config
        self.n = n
        self._history = np.zeros((n, config.delay_steps + 1, 3))  # ring of tip centroids
        self.reset()

    def reset(self) -> None:
        n = self.n
        self._last_t: int | None = None  # step of the last update
        self.skipped_steps = 0
        self.offset = np.zeros((n, 3))
        self.offset_valid = np.zeros(n, dtype=bool)
        self._all_valid = False  # all_true(offset_valid)
        self.camera_position = np.full((n, 3), np.nan)
        self._seen_frame = np.zeros(n, dtype=bool)
        self._last_timestamp = np.full(n, np.nan)  # NaN differs from every timestamp
        self.new_frame = np.zeros(n, dtype=bool)
        self.changed = False

    def update(
        self,
        t: int,
        camera_pos_world: np.ndarray,
        camera_timestamp: np.ndarray,
        tip_pos_world: np.ndarray,
        held: np.ndarray,
        confidence: np.ndarray,
    ) -> np.ndarray:
        """Estimates of the cube positions at step ``t`` [m] (N, 3).

        ``camera_pos_world`` (N, 3), ``camera_timestamp`` and ``confidence`` (N,),
        ``tip_pos_world`` (N, 3, 3), ``held`` (N,) bool. The estimator keeps ``held``
        (as ``offset_valid``): pass a new array when it changes, never the same one
        written in place (the same object again means the same flags, whose tests are
        then skipped).
        """
        ring = self._history.shape[1]
        # the sum over the fingers in their order, as ``sum(axis=1)`` adds: the same bits,
        # and in the loop cheaper than a reduction's set-up
        centroid = (tip_pos_world[:, 0] + tip_pos_world[:, 1] + tip_pos_world[:, 2]) / 3.0
        self.skipped_steps = 0 if self._last_t is None else max(t - self._last_t - 1, 0)
        if self.skipped_steps:
            # not called for a while (a safety hold keeps the joints still): the skipped
            # steps' centroids are this one, not what their ring slots last held
            skipped = np.arange(self._last_t + 1, t) % ring
            self._history[:, skipped] = centroid[:, None]
        self._last_t = t
        self._history[:, t % ring] = centroid
        held_as_before = held is self.offset_valid  # then its flags are those of last tick
        self.new_frame = camera_timestamp != self._last_timestamp
        self.changed = False
        if any_true(self.new_frame):
            self.new_frame &= (confidence >= self.config.min_confidence) | ~self._seen_frame
            self.changed = any_true(self.new_frame)
        if self.changed:
            new = self.new_frame
            self._last_timestamp = np.where(new, camera_timestamp, self._last_timestamp)
            self.camera_position = np.where(new[:, None], camera_pos_world, self.camera_position)
            self._seen_frame |= new
            remeasure = held & (new | ~self.offset_valid)
        elif held_as_before:  # every held episode's offset is measured already
            remeasure = None
        else:
            remeasure = held > self.offset_valid  # held, and no offset yet
        if remeasure is not None and any_true(remeasure):
            self.changed = True
            captured = self._history[:, (t - self.config.delay_steps) % ring]
            measured = self.camera_position - captured
            blended = self.offset + self.config.offset_gain * (measured - self.offset)
            offset = np.where(self.offset_valid[:, None], blended, measured)
            self.offset = np.where(remeasure[:, None], offset, self.offset)
        if not held_as_before:
            self.offset_valid, self._all_valid = held, all_true(held)
        if self._all_valid:
            return centroid + self.offset
        return np.where(held[:, None], centroid + self.offset, self.camera_position)
