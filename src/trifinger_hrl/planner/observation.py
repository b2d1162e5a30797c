"""What the contact planner sees when it chooses contacts: one flat float32 vector.

=====  =========================================================  ==========
index  quantity                                                   unit
=====  =========================================================  ==========
0–2    cube position (camera, world frame)                        m
3–4    tilt of the cube's up face: roll, pitch                    rad
5      cube yaw reduced modulo 90°, in [−π/4, π/4)                rad
6–8    active goal (the one the coming ticks are scored against)  m
9–11   goal − cube                                                m
12     distance ‖goal − cube‖                                     m
13     1 while the cube is held, else 0                           –
14     time to the next goal switch / 10 s                        –
15     fraction of the episode left                               –
=====  =========================================================  ==========

Beyond the issue's list: *held* tells the planner that its contacts only take
effect at the next grasp (mid-carry choices change nothing); the two clocks let
the value estimate know how much reward is left in the step and in the episode.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from trifinger_hrl import robot
from trifinger_hrl.geometry import reduced_yaw
from trifinger_hrl.task import Trajectory

OBS_DIM = 16
OBS_LOW = np.array(
    [-0.3, -0.3, -0.1, -math.pi, -math.pi, -math.pi / 4, -0.3, -0.3, 0.0]
    + [-0.6, -0.6, -0.4, 0.0, 0.0, 0.0, 0.0],
    dtype=np.float32,
)
OBS_HIGH = np.array(
    [0.3, 0.3, 0.4, math.pi, math.pi, math.pi / 4, 0.3, 0.3, 0.15]
    + [0.6, 0.6, 0.4, 1.0, 1.0, 3.0, 1.0],
    dtype=np.float32,
)


def cube_tilt(quat_xyzw: np.ndarray) -> tuple[float, float]:
    """Roll and pitch [rad] of the cube axis closest to vertical (sign chosen upward)."""
    rot = Rotation.from_quat(quat_xyzw).as_matrix()
    up_axis = int(np.argmax(np.abs(rot[2, :])))
    up = rot[:, up_axis] * math.copysign(1.0, rot[2, up_axis])
    return math.atan2(-up[1], up[2]), math.atan2(up[0], up[2])


def planner_observation(
    t: int,
    cube_pos_world_m: np.ndarray,
    cube_quat_xyzw: np.ndarray,
    trajectory: Trajectory,
    held: bool,
    n_steps: int = robot.EPISODE_STEPS,
) -> np.ndarray:
    """The observation for a decision taking effect at step ``t`` (clipped to the bounds)."""
    cube = np.asarray(cube_pos_world_m, dtype=float)
    quat = np.asarray(cube_quat_xyzw, dtype=float)
    if not (np.all(np.isfinite(cube)) and np.all(np.isfinite(quat)) and np.any(quat)):
        # lost track: the planner is told the cube sits at its last goal, level
        cube, quat = trajectory.active_goal(max(t - 1, 0)), np.array([0.0, 0.0, 0.0, 1.0])
    goal = trajectory.active_goal(min(t, n_steps - 1))
    roll, pitch = cube_tilt(quat)
    switch = trajectory.next_switch_step(t)
    to_switch_s = ((switch if switch is not None else n_steps) - t) * robot.CONTROL_DT_S
    obs = np.concatenate(
        [
            cube,
            [roll, pitch, reduced_yaw(quat)],
            goal,
            goal - cube,
            [np.linalg.norm(goal - cube), float(held)],
            [to_switch_s / (robot.GOAL_STEPS * robot.CONTROL_DT_S), max(0.0, 1 - t / n_steps)],
        ]
    )
    return np.clip(obs, OBS_LOW, OBS_HIGH).astype(np.float32)
