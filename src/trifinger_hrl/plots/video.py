"""Off-screen video of a simulated episode (PyBullet TinyRenderer, no display).

A ``VideoRecorder`` is a tick hook for ``run_episode``: every ``frame_every_steps``
it renders one frame, and it moves a translucent goal marker when the goal
changes. The marker is a visual-only body, it has no collision shape. Each frame
is stamped with the episode time, the running official score (the loop's cost of
every step so far) and the policy's phase.
"""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pybullet
from PIL import Image, ImageDraw

from trifinger_hrl import robot
from trifinger_hrl.task import Trajectory


class VideoRecorder:
    def __init__(
        self,
        trajectory: Trajectory,
        frame_every_steps: int = 200,
        size_px: tuple[int, int] = (320, 240),
    ) -> None:
        self._trajectory = trajectory
        self._every = frame_every_steps
        self._width, self._height = size_px
        self._frames: list[np.ndarray] = []
        self._score = 0.0  # −Σ cost of the steps before ``_scored_steps``
        self._scored_steps = 0
        self._marker_id: int | None = None
        self._goal_index = -1
        self._view = pybullet.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=(0.0, 0.0, 0.05),
            distance=0.55,
            yaw=60.0,
            pitch=-35.0,
            roll=0.0,
            upAxisIndex=2,
        )
        self._projection = pybullet.computeProjectionMatrixFOV(
            fov=50.0, aspect=self._width / self._height, nearVal=0.01, farVal=5.0
        )

    @property
    def n_frames(self) -> int:
        return len(self._frames)

    def __call__(self, tick) -> None:
        t = tick.t
        if t % self._every:
            return
        self._score -= float(tick.cost[self._scored_steps : t + 1].sum())
        self._scored_steps = t + 1
        client = tick.platform.official.simfinger._pybullet_client_id
        self._update_marker(t, client)
        _, _, rgba, _, _ = pybullet.getCameraImage(
            self._width,
            self._height,
            viewMatrix=self._view,
            projectionMatrix=self._projection,
            renderer=pybullet.ER_TINY_RENDERER,
            physicsClientId=client,
        )
        frame = np.asarray(rgba, dtype=np.uint8).reshape(self._height, self._width, 4)
        image = Image.fromarray(frame[:, :, :3].copy())
        caption = (
            f"t {t * robot.CONTROL_DT_S:5.1f} s   score {self._score:7.0f}   {tick.policy.status}"
        )
        ImageDraw.Draw(image).text((6, 4), caption, fill=(0, 0, 0))
        self._frames.append(np.asarray(image))

    def _update_marker(self, t: int, client: int) -> None:
        index = self._trajectory.goal_index(t)
        if index == self._goal_index:
            return
        self._goal_index = index
        goal = self._trajectory.goals_world_m[index].tolist()
        if self._marker_id is None:
            half = robot.CUBE_WIDTH_M / 2
            shape = pybullet.createVisualShape(
                pybullet.GEOM_BOX,
                halfExtents=[half, half, half],
                rgbaColor=[0.1, 0.9, 0.1, 0.35],
                physicsClientId=client,
            )
            self._marker_id = pybullet.createMultiBody(
                baseVisualShapeIndex=shape, basePosition=goal, physicsClientId=client
            )
        else:
            pybullet.resetBasePositionAndOrientation(
                self._marker_id, goal, [0, 0, 0, 1], physicsClientId=client
            )

    def save(self, path: str | Path, fps: int = 20) -> Path:
        """Write the frames as MP4 (H.264 through imageio-ffmpeg)."""
        if not self._frames:
            raise RuntimeError("no frames were recorded")
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        imageio.mimwrite(path, self._frames, fps=fps, macro_block_size=8)
        return path
