"""Stand-in for the robot-side ``robot_fingers`` package, for tests only.

``TriFingerPlatformWithObjectFrontend`` has the real frontend's interface. By
default it runs the PyBullet platform underneath so that the cube really moves;
with ``TRIFINGER_STANDIN_STATIC=1`` it has no physics at all (observations stay
constant), so a test can prove that the real path loads no simulator code.
Every command is checked against the TriFingerPro limits and counted.

A real robot's habits, each switched on by an environment variable:

``TRIFINGER_STANDIN_LATE="T:N,..."``
    real time: the user's action after time index ``T`` comes ``N`` steps late, so
    the robot repeats the previous action for ``N`` steps and the index jumps.
``TRIFINGER_STANDIN_CAMERA_CLOCK_S=OFFSET``
    the camera's clock runs ``OFFSET`` seconds apart from the robot's.
``TRIFINGER_STANDIN_LATENCY_STEPS=N``
    command latency: each action reaches the motors ``N`` steps after it was
    appended (until then the first action is applied).
``TRIFINGER_STANDIN_FLAWS="dropouts,misdetect,heavy,noise"`` (any subset)
    ``dropouts``: two 1 s tracking dropouts (confidence 0, pose frozen), at 30 s
    and 75 s; ``misdetect``: 2 % of frames 3 cm off in a random horizontal
    direction, confidence 0.3; ``heavy``: cube mass ×1.15 and friction ×0.8;
    ``noise``: σ = 3 mm per axis on each frame's position (unclipped Gaussian).
    ``TRIFINGER_STANDIN_SEED`` seeds the draws (default 0).
``TRIFINGER_STANDIN_TRUE_POSES=FILE.npy``
    at exit, the simulator's own (flawless) camera position at every time index,
    so that a script can score the episode as the official replay would.
"""

import atexit
import collections
import os

import numpy as np

TORQUE_LIMIT_NM = 0.397
JOINT_LOW = np.array([-0.33, 0.0, -2.7] * 3)
JOINT_HIGH = np.array([1.0, 1.57, 0.0] * 3)
FLAWS = ("dropouts", "misdetect", "heavy", "noise")
DROPOUT_WINDOWS_S = ((30.0, 31.0), (75.0, 76.0))
MISDETECT_FRACTION = 0.02
MISDETECT_OFFSET_M = 0.03
MISDETECT_CONFIDENCE = 0.3
HEAVY_MASS_SCALE, HEAVY_FRICTION_SCALE = 1.15, 0.8
NOISE_STD_M = 0.003


class _Pose:
    def __init__(
        self, position=(0.0, 0.0, 0.0325), orientation=(0.0, 0.0, 0.0, 1.0), confidence=1.0
    ):
        self.position = np.array(position, dtype=float)
        self.orientation = np.array(orientation, dtype=float)
        self.confidence = float(confidence)


class _Camera:
    def __init__(self, timestamp=0.0):
        self.timestamp = float(timestamp)


class _CameraObservation:
    def __init__(self, pose=None, timestamp=0.0):
        pose = pose or _Pose()
        self.cameras = [_Camera(timestamp) for _ in range(3)]
        self.object_pose = pose
        self.filtered_object_pose = pose


class _RobotObservation:
    def __init__(self):
        self.position = np.array([0.0, 0.9, -1.7] * 3)
        self.velocity = np.zeros(9)
        self.torque = np.zeros(9)
        self.tip_force = np.zeros(3)


def _parse_late(text):
    late = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        t, steps = item.split(":")
        late[int(t)] = int(steps)
    return late


def _parse_flaws(text):
    flaws = {part.strip() for part in text.split(",") if part.strip()}
    unknown = flaws - set(FLAWS)
    if unknown:
        raise ValueError(f"unknown stand-in flaws {sorted(unknown)}; known: {', '.join(FLAWS)}")
    return flaws


class _Tracker:
    """Turns the simulator's clean camera frames into flawed ones, one frame at a time."""

    def __init__(self, flaws, seed):
        self.flaws = flaws
        self.rng = np.random.default_rng(seed)
        self._stamp = None
        self._pose = None
        self._frozen = None

    def observe(self, clean_pose, stamp_s):
        if stamp_s != self._stamp:
            self._stamp = stamp_s
            self._pose = self._flawed(clean_pose, stamp_s)
        return self._pose

    def _flawed(self, clean, stamp_s):
        position = np.array(clean.position, dtype=float)
        confidence = 1.0
        if "noise" in self.flaws:
            position = position + self.rng.normal(0.0, NOISE_STD_M, 3)
        if "misdetect" in self.flaws and self.rng.random() < MISDETECT_FRACTION:
            angle = self.rng.uniform(0.0, 2 * np.pi)
            position = position + MISDETECT_OFFSET_M * np.array([np.cos(angle), np.sin(angle), 0])
            confidence = MISDETECT_CONFIDENCE
        pose = _Pose(position, clean.orientation, confidence)
        in_dropout = "dropouts" in self.flaws and any(
            start <= stamp_s < end for start, end in DROPOUT_WINDOWS_S
        )
        if not in_dropout:
            self._frozen = pose
            return pose
        return _Pose(self._frozen.position, self._frozen.orientation, 0.0)


class TriFingerPlatformWithObjectFrontend:
    def __init__(self):
        self.n_actions = 0
        self.n_unsafe = 0
        self._static = os.environ.get("TRIFINGER_STANDIN_STATIC") == "1"
        self._late = _parse_late(os.environ.get("TRIFINGER_STANDIN_LATE", ""))
        self._clock_offset_s = float(os.environ.get("TRIFINGER_STANDIN_CAMERA_CLOCK_S", "0"))
        self._latency_steps = int(os.environ.get("TRIFINGER_STANDIN_LATENCY_STEPS", "0"))
        self._in_flight = collections.deque()  # actions not yet at the motors
        flaws = _parse_flaws(os.environ.get("TRIFINGER_STANDIN_FLAWS", ""))
        self._tracker = _Tracker(flaws, int(os.environ.get("TRIFINGER_STANDIN_SEED", "0")))
        self._poses_file = os.environ.get("TRIFINGER_STANDIN_TRUE_POSES")
        self._true_positions = []
        self._t = -1
        self._previous = None
        if not self._static:
            import pybullet
            from trifinger_simulation import TriFingerPlatform
            from trifinger_simulation.tasks import move_cube

            pose = move_cube.Pose(position=[0.0, 0.0, 0.0325])
            self._sim = TriFingerPlatform(visualization=False, initial_object_pose=pose)
            if "heavy" in flaws:
                cube = self._sim.cube._object_id
                client = self._sim.simfinger._pybullet_client_id
                mass, friction = pybullet.getDynamicsInfo(cube, -1, client)[:2]
                pybullet.changeDynamics(
                    cube,
                    -1,
                    mass=mass * HEAVY_MASS_SCALE,
                    lateralFriction=friction * HEAVY_FRICTION_SCALE,
                    physicsClientId=client,
                )
        atexit.register(self._finish)

    def append_desired_action(self, action):
        torque = np.asarray(action.torque, dtype=float)
        position = np.asarray(action.position, dtype=float)
        targets = position[np.isfinite(position)]
        self.n_actions += 1
        unsafe = np.any(np.abs(torque) > TORQUE_LIMIT_NM) or not np.all(np.isfinite(torque))
        limits_ok = np.all(
            (position >= JOINT_LOW) & (position <= JOINT_HIGH) | ~np.isfinite(position)
        )
        self.n_unsafe += int(unsafe or not limits_ok or targets.size not in (0, 9))
        for _ in range(self._late.get(self._t, 0)):  # the user was late: repeat the last one
            self._step(self._delayed(self._previous))
        self._previous = action
        return self._step(self._delayed(action))

    def _delayed(self, action):
        """The action that reaches the motors now: the one appended ``N`` steps ago."""
        if not self._in_flight:
            self._in_flight.extend([action] * self._latency_steps)
        self._in_flight.append(action)
        return self._in_flight.popleft()

    def _step(self, action):
        if self._static:
            self._t += 1
            return self._t
        self._t = self._sim.append_desired_action(
            self._sim.Action(torque=action.torque, position=action.position)
        )
        if self._poses_file:
            clean = self._sim.get_camera_observation(self._t).filtered_object_pose
            self._true_positions.append(np.array(clean.position, dtype=float))
        return self._t

    def get_robot_observation(self, t):
        return _RobotObservation() if self._static else self._sim.get_robot_observation(t)

    def get_camera_observation(self, t):
        if self._static:
            return _CameraObservation(timestamp=(t // 100) * 0.1 + self._clock_offset_s)
        clean = self._sim.get_camera_observation(t)
        stamp_s = clean.cameras[0].timestamp
        pose = self._tracker.observe(clean.filtered_object_pose, stamp_s)
        return _CameraObservation(pose, stamp_s + self._clock_offset_s)

    def get_timestamp_ms(self, t):
        return float(t) if self._static else self._sim.get_timestamp_ms(t)

    def get_current_timeindex(self):
        return self._t if self._static else self._sim.get_current_timeindex()

    def _finish(self):
        if self._poses_file and self._true_positions:
            np.save(self._poses_file, np.array(self._true_positions))
        print(f"stand-in frontend: {self.n_actions} actions, {self.n_unsafe} unsafe")
