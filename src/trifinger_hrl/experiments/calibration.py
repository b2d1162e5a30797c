"""MuJoCo against PyBullet on the same command sequences (``trifinger-hrl calibrate``).

Each experiment runs once per backend with identical commands and returns one
figure per backend:

- gravity sag: joint error after holding the default pose for 1 s [mrad];
- PD step response: a (+0.3, +0.3, −0.3) rad step of every finger's target;
  rise time (10 → 90 %) and overshoot of the middle joint, and the RMS gap
  between the two backends' joint trajectories [mrad];
- cube rest height after 1 s on the table [mm];
- table friction: the horizontal force at the cube's centre, ramped at 0.5 N/s,
  at which it has moved 2 mm [N] (μ·m·g = 0.92 N for μ = 1);
- fingertip gap: distance from each fingertip centre to the face it holds,
  20 s into a heuristic episode (the tip's radius is 10 mm) [mm];
- grasp and carry: the heuristic policy on trajectory seed 0 for 40 s: score,
  drops, cube height at 5 s, mean distance to the goal over 10–30 s.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.platform.factory import SIMULATORS, make_platform
from trifinger_hrl.plots.calibration import plot_calibration

HOLD_TARGET_RAD = np.array(robot.JOINT_POS_DEFAULT_RAD)
STEP_RAD = np.array([0.3, 0.3, -0.3] * robot.N_FINGERS)
FINGERS_UP_RAD = np.array([0.0, 1.4, -2.4] * robot.N_FINGERS)  # clear of a cube at the centre


@dataclass(frozen=True)
class Row:
    """One calibration figure on both backends."""

    quantity: str
    unit: str
    pybullet: float  # NaN where the figure compares the backends (MuJoCo's column)
    mujoco: float


def _hold(platform, target_rad: np.ndarray, ticks: int) -> np.ndarray:
    """Hold ``target_rad`` for ``ticks`` steps; returns the joint positions, (ticks, 9)."""
    action = platform.Action(position=target_rad)
    positions = np.empty((ticks, robot.N_JOINTS))
    for k in range(ticks):
        t = platform.append_desired_action(action)
        positions[k] = platform.get_robot_observation(t).position
    return positions


def _true_cube_pose(platform) -> tuple[np.ndarray, np.ndarray]:
    """Cube position [m] and (x, y, z, w) orientation, now, on either backend."""
    if hasattr(platform, "true_object_pose"):
        pose = platform.true_object_pose()
        return pose.position, pose.orientation
    position, orientation = platform.cube.get_state()  # trifinger_simulation's cube
    return np.array(position), np.array(orientation)


def _push_cube(platform, force_N: np.ndarray) -> None:
    """Apply ``force_N`` at the cube's centre for the next step."""
    if hasattr(platform, "data"):
        platform.data.xfrc_applied[platform.model.body("cube").id, :3] = force_N
        return
    import pybullet

    position, _ = _true_cube_pose(platform)
    pybullet.applyExternalForce(
        platform.cube._object_id,
        -1,
        list(force_N),
        list(position),
        pybullet.WORLD_FRAME,
        physicsClientId=platform.simfinger._pybullet_client_id,
    )


def gravity_sag_mrad(kind: str) -> np.ndarray:
    """Mean |error| per joint (upper, middle, lower) over the fingers after 1 s [mrad]."""
    q = _hold(make_platform(kind), HOLD_TARGET_RAD, 1000)[-1]
    return np.abs(q - HOLD_TARGET_RAD).reshape(robot.N_FINGERS, 3).mean(axis=0) * 1e3


def pd_step(kind: str) -> np.ndarray:
    """Joint positions of a 1 s step response after 0.5 s of holding, (1000, 9)."""
    platform = make_platform(kind)
    _hold(platform, HOLD_TARGET_RAD, 500)
    return _hold(platform, HOLD_TARGET_RAD + STEP_RAD, 1000)


def rise_and_overshoot(response: np.ndarray, joint: int = 1) -> tuple[float, float]:
    """10 → 90 % rise time [ms] and overshoot [% of the step] of one joint."""
    start = HOLD_TARGET_RAD[joint]
    fraction = (response[:, joint] - start) / STEP_RAD[joint]
    rise_ms = float(np.argmax(fraction >= 0.9) - np.argmax(fraction >= 0.1))
    return rise_ms, float(max(fraction.max() - 1.0, 0.0) * 100)


def cube_rest_height_mm(kind: str) -> float:
    platform = make_platform(kind)
    _hold(platform, FINGERS_UP_RAD, 1000)
    return float(_true_cube_pose(platform)[0][2] * 1e3)


def table_slip_force_N(kind: str, ramp_N_per_s: float = 0.5) -> float:
    """Force along +x at which the cube has moved 2 mm (NaN if it never does in 3 s)."""
    platform = make_platform(kind)
    _hold(platform, FINGERS_UP_RAD, 300)
    action = platform.Action(position=FINGERS_UP_RAD)
    for k in range(3000):
        force_N = ramp_N_per_s * k / 1000.0
        _push_cube(platform, np.array([force_N, 0.0, 0.0]))
        platform.append_desired_action(action)
        if np.hypot(*_true_cube_pose(platform)[0][:2]) > 0.002:
            return force_N
    return float("nan")


@dataclass(frozen=True)
class CarryFigures:
    score: float  # over the 40 s
    drops: int
    cube_z_at_5s_mm: float
    goal_distance_10_30s_mm: float
    tip_gap_at_20s_mm: float  # mean over the three fingertips
    cube_z_mm: np.ndarray  # camera cube height per step, for the plot


def heuristic_carry(kind: str, ticks: int = 40_000) -> CarryFigures:
    from scipy.spatial.transform import Rotation

    from trifinger_hrl.control.kinematics import TriFingerKinematics
    from trifinger_hrl.planner.policies import load_policy
    from trifinger_hrl.platform.safety import SIMULATION_SAFETY
    from trifinger_hrl.runtime.episode import episode_loop
    from trifinger_hrl.task import sample_trajectory

    platform = make_platform(kind)
    loop = episode_loop(
        load_policy("heuristic"),
        sample_trajectory(0),
        platform,
        ticks,
        safety_config=SIMULATION_SAFETY,
    )
    loop.run(stop_k=20_000)
    position, orientation = _true_cube_pose(platform)
    q = platform.get_robot_observation(platform.get_current_timeindex()).position
    tips_world = TriFingerKinematics().tip_positions(q)
    tips_cube = Rotation.from_quat(orientation).inv().apply(tips_world - position)
    gap_mm = (np.abs(tips_cube).max(axis=1) - robot.CUBE_WIDTH_M / 2).mean() * 1e3
    loop.run()
    result = loop.results()[0]
    trace = result.trace
    error_m = np.linalg.norm(trace.cube_pos_world_m - trace.goal_world_m, axis=1)
    return CarryFigures(
        score=result.score,
        drops=result.drops,
        cube_z_at_5s_mm=float(trace.cube_pos_world_m[5000, 2] * 1e3),
        goal_distance_10_30s_mm=float(error_m[10_000:30_000].mean() * 1e3),
        tip_gap_at_20s_mm=float(gap_mm),
        cube_z_mm=trace.cube_pos_world_m[:, 2] * 1e3,
    )


def _cell(value: float) -> str:
    return "–" if np.isnan(value) else f"{value:.3g}"


@dataclass(frozen=True)
class Calibration:
    rows: list[Row]
    step_response_rad: dict  # backend → (1000, 9)
    carry_cube_z_mm: dict  # backend → (ticks,)

    def markdown(self) -> str:
        lines = [
            "| quantity | unit | PyBullet | MuJoCo |",
            "|---|---|---:|---:|",
        ]
        for r in self.rows:
            lines.append(f"| {r.quantity} | {r.unit} | {_cell(r.pybullet)} | {_cell(r.mujoco)} |")
        return "\n".join(lines) + "\n"


def calibrate(carry_ticks: int = 40_000, progress: bool = True) -> Calibration:
    """Every experiment on both backends (about a minute and a half here)."""
    figures: dict[str, dict] = {name: {} for name in SIMULATORS}
    steps, carries = {}, {}
    for name in SIMULATORS:
        kind = name
        if progress:
            print(f"calibrate: {name}", flush=True)
        f = figures[name]
        sag = gravity_sag_mrad(kind)
        f["sag"] = sag
        steps[name] = pd_step(kind)
        f["rise"], f["overshoot"] = rise_and_overshoot(steps[name])
        f["rest"] = cube_rest_height_mm(kind)
        f["slip"] = table_slip_force_N(kind)
        carries[name] = heuristic_carry(kind, carry_ticks)
    pb, mj = figures["pybullet"], figures["mujoco"]
    step_gap_mrad = float(np.sqrt(((steps["mujoco"] - steps["pybullet"]) ** 2).mean()) * 1e3)
    rows = [
        Row(f"gravity sag, {joint} joint", "mrad", pb["sag"][i], mj["sag"][i])
        for i, joint in enumerate(("upper", "middle", "lower"))
    ]
    rows += [
        Row("PD step 0.3 rad: rise time 10→90 % (middle joint)", "ms", pb["rise"], mj["rise"]),
        Row("PD step 0.3 rad: overshoot (middle joint)", "%", pb["overshoot"], mj["overshoot"]),
        Row("PD step: RMS gap to PyBullet, 9 joints, 1 s", "mrad", float("nan"), step_gap_mrad),
        Row("cube rest height (centre)", "mm", pb["rest"], mj["rest"]),
        Row("table friction: force that slides the cube 2 mm", "N", pb["slip"], mj["slip"]),
    ]
    pc, mc = carries["pybullet"], carries["mujoco"]
    n_s = carry_ticks / 1000
    rows += [
        Row(
            "fingertip centre to held face at 20 s",
            "mm",
            pc.tip_gap_at_20s_mm,
            mc.tip_gap_at_20s_mm,
        ),
        Row("grasp and lift: cube height at 5 s", "mm", pc.cube_z_at_5s_mm, mc.cube_z_at_5s_mm),
        Row(
            "carry: mean distance to goal, 10–30 s",
            "mm",
            pc.goal_distance_10_30s_mm,
            mc.goal_distance_10_30s_mm,
        ),
        Row(f"heuristic, trajectory seed 0: score over {n_s:.0f} s", "", pc.score, mc.score),
        Row(f"heuristic, trajectory seed 0: drops in {n_s:.0f} s", "", pc.drops, mc.drops),
    ]
    return Calibration(
        rows,
        steps,
        {name: carry.cube_z_mm for name, carry in carries.items()},
    )


def settings_markdown() -> str:
    """The MuJoCo settings and where each comes from."""
    from trifinger_hrl.platform.mujoco_model import NOMINAL_PHYSICS as p

    rows = [
        ("cube mass", f"{p.cube_mass_kg} kg", "ColoredCubeV2"),
        (
            "cube inertia",
            f"{p.cube_inertia_kgm2:.3g} kg·m² each axis",
            "PyBullet's (from the mesh)",
        ),
        (
            "pair friction cube–fingertip",
            f"{p.cube_friction * p.tip_friction}",
            "PyBullet: 1.0 × 0.5",
        ),
        (
            "pair friction cube–other finger links",
            f"{p.cube_friction * p.link_friction}",
            "PyBullet: 1.0 × 0.5",
        ),
        (
            "pair friction cube–table/wall",
            f"{p.cube_friction * p.table_friction}",
            "PyBullet: 1.0 × 1.0",
        ),
        (
            "friction cone",
            f"elliptic, impratio {p.impratio:g}",
            "chosen: holds a grasp as PyBullet does",
        ),
        (
            "contact solref",
            f"{p.contact_solref}",
            "chosen: 40 s carry (seed 0) closest to PyBullet",
        ),
        (
            "contact margin: cube / fingers",
            f"{p.cube_margin_m * 1e3:g} / {p.finger_margin_m * 1e3:g} mm",
            "Bullet's gaps (rest height, tip gap)",
        ),
        (
            "joint damping / armature",
            f"{p.joint_damping_Nms_per_rad:g} / {p.joint_armature_kgm2:g}",
            "chosen: PD step gap smallest at 0",
        ),
        ("mesh hulls", f"≤ {p.hull_vertices} vertices", "speed (1.7× per step)"),
        (
            "fingertip collision shape",
            p.tip_shape,
            "speed (capsule–box in closed form); this table as close to PyBullet",
        ),
        (
            "convex collision tolerance",
            f"{p.ccd_tolerance_m:g} m",
            "speed (MuJoCo's default 1e-06); this table unchanged",
        ),
        (
            "PD gains, torque bound, safety damping",
            "kp 15/15/9, kd 0.5/1/0.5, 0.396 N·m, 0.08/0.08/0.04",
            "SimFinger",
        ),
    ]
    lines = ["| setting | value | source |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    return "\n".join(lines) + "\n"


def write_calibration(calibration: Calibration, out_dir: str | Path) -> list[Path]:
    """``calibration.md``, ``calibration.json`` and ``calibration.png`` in ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md = out / "calibration.md"
    md.write_text(
        "# MuJoCo against PyBullet\n\n"
        + calibration.markdown()
        + "\n## MuJoCo settings\n\n"
        + settings_markdown()
    )
    js = out / "calibration.json"
    rows = [
        {k: None if isinstance(v, float) and np.isnan(v) else v for k, v in asdict(r).items()}
        for r in calibration.rows
    ]
    js.write_text(json.dumps(rows, indent=2, allow_nan=False) + "\n")
    png = plot_calibration(calibration, out / "calibration.png", HOLD_TARGET_RAD)
    return [md, js, png]
