"""Domain randomization and perturbed dynamics for the simulator platforms.

``DynamicsRanges`` says how far each physical or sensing quantity may be moved
from the simulator's nominal value; ``sample`` draws one ``DynamicsSample``
(applied at reset) and ``make_platform(backend, dynamics=sample)`` builds a
platform that has it:

- physics: cube mass, cube lateral friction, fingertip lateral friction, joint
  damping (PyBullet: ``changeDynamics``; MuJoCo: built into the model);
- camera delay: the platform's own ``camera_delay_steps``;
- command latency and object-position noise (``latency_noise``): the
  ``RandomizedPlatform`` wrapper here, built into ``BatchedMujocoPlatform``. An
  episode applies the action appended ``latency_steps`` ticks earlier (the first
  ones are holds) and adds one Gaussian offset ``N(0, σ²)`` per axis, unclipped,
  to the object position of each camera frame (σ = ``position_noise_std_m``).

The policy sees the noisy pose; ``get_true_camera_observation`` gives the
undisturbed one, which the episode loop scores.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.platform.latency_noise import CommandLatency, FrameNoise

Range = tuple[float, float]


def _check_range(name: str, value: Range, lowest: float = 0.0) -> None:
    low, high = value
    if not (np.isfinite(low) and np.isfinite(high) and lowest <= low <= high):
        raise ValueError(f"{name} must be a range ({lowest} ≤ low ≤ high), got {value}")


@dataclass(frozen=True)
class DynamicsRanges:
    """Ranges to draw from at every reset; all draws are uniform.

    Scales multiply the simulator's nominal value (cube 0.094 kg, cube friction 1.0,
    fingertip friction 0.5); joint damping is absolute because PyBullet's nominal is 0.
    """

    cube_mass_scale: Range = (0.8, 1.2)  # ±20 %
    cube_friction_scale: Range = (0.6, 1.0)
    tip_friction_scale: Range = (0.6, 1.2)
    joint_damping_Nms_per_rad: Range = (0.0, 0.02)
    latency_steps: tuple[int, int] = (0, 3)  # command latency [ticks], inclusive
    camera_delay_steps: tuple[int, int] = (70, 110)  # inclusive; the platform's nominal is 90
    position_noise_std_m: float = 0.001  # σ per axis of each camera frame's noise, unclipped

    def __post_init__(self) -> None:
        _check_range("cube_mass_scale", self.cube_mass_scale, 1e-3)
        _check_range("cube_friction_scale", self.cube_friction_scale)
        _check_range("tip_friction_scale", self.tip_friction_scale)
        _check_range("joint_damping_Nms_per_rad", self.joint_damping_Nms_per_rad)
        _check_range("latency_steps", self.latency_steps)
        _check_range("camera_delay_steps", self.camera_delay_steps)
        if not (0.0 <= self.position_noise_std_m < 0.05):
            raise ValueError(
                f"position_noise_std_m must be in [0, 0.05), got {self.position_noise_std_m}"
            )

    def to_json(self) -> str:
        """The ranges as a JSON object (``load_ranges`` reads it back)."""
        return json.dumps(asdict(self), indent=2) + "\n"

    def sample(self, rng: np.random.Generator) -> DynamicsSample:
        def uniform(value: Range) -> float:
            return float(rng.uniform(value[0], value[1]))

        return DynamicsSample(
            cube_mass_kg=robot.CUBE_MASS_KG * uniform(self.cube_mass_scale),
            cube_friction=NOMINAL_CUBE_FRICTION * uniform(self.cube_friction_scale),
            tip_friction=NOMINAL_TIP_FRICTION * uniform(self.tip_friction_scale),
            joint_damping_Nms_per_rad=uniform(self.joint_damping_Nms_per_rad),
            latency_steps=int(rng.integers(self.latency_steps[0], self.latency_steps[1] + 1)),
            camera_delay_steps=int(
                rng.integers(self.camera_delay_steps[0], self.camera_delay_steps[1] + 1)
            ),
            position_noise_std_m=self.position_noise_std_m,
            noise_seed=int(rng.integers(2**31)),
        )


NOMINAL_CUBE_FRICTION = 1.0  # trifinger_simulation's ColoredCubeV2
NOMINAL_TIP_FRICTION = 0.5  # robot_properties_fingers URDF

#: The simulator as it is (every range a point): TP+CP trains on it.
NOMINAL = DynamicsRanges(
    cube_mass_scale=(1.0, 1.0),
    cube_friction_scale=(1.0, 1.0),
    tip_friction_scale=(1.0, 1.0),
    joint_damping_Nms_per_rad=(0.0, 0.0),
    latency_steps=(0, 0),
    camera_delay_steps=(robot.CAMERA_DELAY_STEPS, robot.CAMERA_DELAY_STEPS),
    position_noise_std_m=0.0,
)
#: Training-time randomization of TP+CP+DR (the issue's list).
TRAINING_RANDOMIZATION = DynamicsRanges()
#: Randomization over the cubes of the robustness map (``trifinger-hrl robustness``'s
#: default grid: mass ×0.6–1.8, cube friction ×0.5–1.0), with its middle noise σ = 2 mm.
MAP_RANDOMIZATION = DynamicsRanges(
    cube_mass_scale=(0.6, 1.8),
    cube_friction_scale=(0.5, 1.0),
    position_noise_std_m=0.002,
)
#: Randomization over the cubes the motors can hold by side contacts at most positions
#: (``trifinger-hrl capacity``: a tip–cube μ of 0.25 leaves a 132 g cube held at 0–60 %
#: of them): tip–cube μ 0.3–0.6 (cube friction ×0.6–1.0, fingertip friction
#: ×1.0–1.2), mass ×0.75–1.4, noise σ = 2 mm; the rest as ``TRAINING_RANDOMIZATION``.
HOLDABLE_RANDOMIZATION = DynamicsRanges(
    cube_mass_scale=(0.75, 1.4),
    cube_friction_scale=(0.6, 1.0),
    tip_friction_scale=(1.0, 1.2),
    position_noise_std_m=0.002,
)
#: ``train --dr-ranges NAME``
RANDOMIZATIONS = {
    "training": TRAINING_RANDOMIZATION,
    "map": MAP_RANDOMIZATION,
    "holdable": HOLDABLE_RANDOMIZATION,
}


class RangesFileError(TrifingerHrlError, ValueError):
    """A randomization file that cannot be read as ``DynamicsRanges``."""


def load_ranges(path: str | Path) -> DynamicsRanges:
    """``DynamicsRanges`` from a JSON file (``DynamicsRanges.to_json``; ``identify`` writes
    one as ``dr.json``). Every field must be given; ranges are ``[low, high]``.

    Raises:
        RangesFileError: the file is missing, not JSON, lacks or adds a field, or holds
            a value out of range; the message names the file and the field.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except OSError as error:
        raise RangesFileError(f"{path}: cannot read the ranges file ({error.strerror})") from None
    except json.JSONDecodeError as error:
        raise RangesFileError(f"{path}: not JSON ({error.msg}, line {error.lineno})") from None
    if not isinstance(data, dict):
        raise RangesFileError(f"{path}: must hold a JSON object of ranges")
    names = [f.name for f in fields(DynamicsRanges)]
    missing = [name for name in names if name not in data]
    unknown = [name for name in data if name not in names]
    if missing or unknown:
        raise RangesFileError(
            f"{path}: fields missing: {', '.join(missing) or 'none'}; "
            f"unknown: {', '.join(unknown) or 'none'}"
        )
    values = {}
    for name in names:
        value = data[name]
        if name == "position_noise_std_m":
            ok = isinstance(value, int | float) and not isinstance(value, bool)
        else:
            ok = (
                isinstance(value, list)
                and len(value) == 2
                and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
            )
            if ok and name.endswith("_steps"):
                ok = all(float(v).is_integer() for v in value)
                value = [int(v) for v in value] if ok else value
            value = tuple(value) if ok else value
        if not ok:
            kind = "a number" if name == "position_noise_std_m" else "a [low, high] pair"
            raise RangesFileError(f"{path}: {name} must be {kind}, got {json.dumps(data[name])}")
        values[name] = value
    try:
        return DynamicsRanges(**values)
    except ValueError as error:
        raise RangesFileError(f"{path}: {error}") from None


def resolve_ranges(name_or_path: str) -> DynamicsRanges:
    """A named randomization (``RANDOMIZATIONS``) or a ranges file ending in ``.json``."""
    if name_or_path.endswith(".json"):
        return load_ranges(name_or_path)
    if name_or_path not in RANDOMIZATIONS:
        raise RangesFileError(
            f"ranges must be one of {', '.join(RANDOMIZATIONS)} or a .json file, "
            f"got {name_or_path!r}"
        )
    return RANDOMIZATIONS[name_or_path]


#: The ablation's perturbed test dynamics: heavier or lighter, more slippery, noisier.
PERTURBED_DYNAMICS = DynamicsRanges(
    cube_mass_scale=(0.75, 1.3),
    cube_friction_scale=(0.6, 1.0),
    tip_friction_scale=(1.0, 1.0),
    joint_damping_Nms_per_rad=(0.0, 0.0),
    latency_steps=(0, 0),
    camera_delay_steps=(90, 90),
    position_noise_std_m=0.002,
)


@dataclass(frozen=True)
class DynamicsSample:
    """One draw of ``DynamicsRanges``: the values a platform is built with."""

    cube_mass_kg: float
    cube_friction: float
    tip_friction: float
    joint_damping_Nms_per_rad: float
    latency_steps: int
    camera_delay_steps: int
    position_noise_std_m: float  # σ per axis [m], unclipped
    noise_seed: int = 0


def cube_mass_and_mu(dynamics: DynamicsSample | None) -> tuple[float, float]:
    """(mass [kg], tip–cube friction coefficient) of an episode's cube; None is the
    nominal cube. Both simulators combine the two frictions as their product."""
    if dynamics is None:
        return robot.CUBE_MASS_KG, NOMINAL_CUBE_FRICTION * NOMINAL_TIP_FRICTION
    return dynamics.cube_mass_kg, dynamics.cube_friction * dynamics.tip_friction


@dataclass
class _Pose:
    position: np.ndarray
    orientation: np.ndarray
    confidence: float


@dataclass
class NoisyCameraObservation:
    """The camera observation with a disturbed object position (same fields as used)."""

    object_pose: _Pose
    filtered_object_pose: _Pose
    cameras: list = field(default_factory=list)


class RandomizedPlatform:
    """``TriFingerPlatform`` with command latency and object-position noise
    (``latency_noise`` with one row).

    Everything not overridden is forwarded to the wrapped platform, so it has the
    same interface (``Action``, ``store_action_log``, ``get_timestamp_ms`` …).
    """

    def __init__(self, platform, sample: DynamicsSample) -> None:
        self._platform = platform
        self.sample = sample
        self._latency = CommandLatency([sample.latency_steps])
        self._noise = FrameNoise([sample.noise_seed], [sample.position_noise_std_m])
        self._k = 0  # actions appended

    def __getattr__(self, name):
        return getattr(self._platform, name)

    def append_desired_action(self, action):
        if self._latency.delays:
            torque, position = self._latency.push(
                self._k, np.asarray(action.torque)[None], np.asarray(action.position)[None]
            )
            action = self._platform.Action(torque=torque[0].copy(), position=position[0].copy())
        self._k += 1
        return self._platform.append_desired_action(action)

    def get_true_camera_observation(self, t: int):
        return self._platform.get_camera_observation(t)

    def get_camera_observation(self, t: int) -> NoisyCameraObservation:
        true = self._platform.get_camera_observation(t)
        offset_m = self._noise.offsets(np.array([true.cameras[0].timestamp], dtype=float))[0]
        poses = [
            _Pose(np.asarray(pose.position, dtype=float) + offset_m,
                  np.asarray(pose.orientation), pose.confidence)
            for pose in (true.object_pose, true.filtered_object_pose)
        ]  # fmt: skip
        return NoisyCameraObservation(poses[0], poses[1], list(true.cameras))


def apply_physics(platform, sample: DynamicsSample) -> None:
    """Set the sample's masses, frictions and damping in the platform's PyBullet world."""
    import pybullet

    finger = platform.simfinger
    client = finger._pybullet_client_id
    pybullet.changeDynamics(
        platform.cube._object_id,
        -1,
        mass=sample.cube_mass_kg,
        lateralFriction=sample.cube_friction,
        physicsClientId=client,
    )
    for link in finger.pybullet_tip_link_indices:
        pybullet.changeDynamics(
            finger.finger_id, link, lateralFriction=sample.tip_friction, physicsClientId=client
        )
    for link in finger.pybullet_link_indices:
        pybullet.changeDynamics(
            finger.finger_id,
            link,
            jointDamping=sample.joint_damping_Nms_per_rad,
            physicsClientId=client,
        )
