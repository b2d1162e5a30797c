"""The TriFingerPro, the cube and the arena as a MuJoCo model, built at run time.

The robot comes from ``robot_properties_fingers``' URDF and meshes (the files
``trifinger_simulation`` loads), compiled by MuJoCo's URDF importer; nothing is
copied into this repository. Fixed joints are fused, so each fingertip frame
``finger_tip_link_*`` becomes a site on its lower link, at the fixed joint's
origin. The scene adds what ``trifinger_simulation`` adds to PyBullet:

- the 6.5 cm, 94 g cube (a free box);
- the table (a plane at z = 0) and the arena wall (its inner profile, read off
  ``object_containment_sim.stl``, as 24 × 2 flat boxes; MuJoCo would replace the
  concave mesh by its convex hull).

Friction follows PyBullet's rule for a pair, μ = μ_cube · μ_other: the cube's geom
has priority 0 and every other geom priority 1 with ``μ_cube · μ_other``, so the
other geom's coefficient is the pair's.
"""

from __future__ import annotations

import itertools
import math
import pathlib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, get_args

import numpy as np

from trifinger_hrl import robot

if TYPE_CHECKING:
    from trifinger_hrl.platform.randomized import DynamicsSample

FINGER_ANGLES_DEG = (0, 120, 240)
JOINT_NAMES = tuple(
    f"finger_{joint}_{angle}"
    for angle in FINGER_ANGLES_DEG
    for joint in ("base_to_upper_joint", "upper_to_middle_joint", "middle_to_lower_joint")
)
TIP_MESH = "tip_sim"  # the fingertip's collision mesh (tip_sim.stl)
# The fingertip is a 1 cm hemisphere around its frame, on a short cylinder that
# reaches 2.15 cm above it: a touch sensor over this sphere stands in for the
# push sensor, which PyBullet reads off the tip link's contacts.
TOUCH_RADIUS_M = 0.0215
TIP_RADIUS_M = 0.01  # the hemisphere's radius, centred on the fingertip frame
TIP_TOP_M = 0.0215  # the cylinder's top, above the fingertip frame along the link
TipShape = Literal["capsule", "mesh"]
TIP_SITE_NAMES = tuple(f"finger_tip_link_{angle}" for angle in FINGER_ANGLES_DEG)
TIP_GEOM_NAMES = tuple(f"fingertip_{angle}" for angle in FINGER_ANGLES_DEG)


def _link(part: str, angle: int) -> str:
    return f"finger_{part}_link_{angle}"


# Body pairs that cannot touch within the joint limits, so MuJoCo need not test them on
# every step (``tests/test_mujoco_backend.py`` samples the joint space to check that each
# stays ≥ 1 cm apart). Closest approach over 3 000 samples, measured as MuJoCo's own
# contact distance: an upper link and another finger's upper link (28 mm) or middle
# link (29 mm); an upper link and its own lower link, or the lower link of the next
# finger, 0 → 120 → 240 → 0 (over 8 cm); the upper and middle links against the table
# and the wall (the world body; over 6 cm). Contacts come only from pairs closer than
# their margin (a few mm), so leaving these out changes nothing that is simulated.
_NEXT_ANGLE = dict(
    zip(FINGER_ANGLES_DEG, FINGER_ANGLES_DEG[1:] + FINGER_ANGLES_DEG[:1], strict=True)
)
NEVER_TOUCHING_BODIES = (
    *(
        (_link("upper", a), _link("upper", b))
        for a, b in itertools.combinations(FINGER_ANGLES_DEG, 2)
    ),
    *(
        (_link("upper", a), _link("middle", b))
        for a in FINGER_ANGLES_DEG
        for b in FINGER_ANGLES_DEG
        if a != b
    ),
    *((_link("upper", a), _link("lower", a)) for a in FINGER_ANGLES_DEG),
    *((_link("upper", a), _link("lower", _NEXT_ANGLE[a])) for a in FINGER_ANGLES_DEG),
    *(("world", _link(part, a)) for part in ("upper", "middle") for a in FINGER_ANGLES_DEG),
)

# The wall's inner profile (radius, height) [m], read off object_containment_sim.stl:
# upright to 3.7 cm, then leaning outwards by about 31° up to its 17.5 cm top.
ARENA_WALL_PROFILE_M = ((0.195, 0.0), (0.199, 0.037), (0.281, 0.175))
ARENA_WALL_THICKNESS_M = 0.01
ARENA_WALL_SEGMENTS = 24

# The coefficients of trifinger_simulation's PyBullet world, as getDynamicsInfo
# reports them there (``trifinger-hrl calibrate`` prints them again).
PYBULLET_TIP_FRICTION = 0.5
PYBULLET_LINK_FRICTION = 0.5
PYBULLET_TABLE_FRICTION = 1.0
# PyBullet computes the cube's inertia from its mesh, not from the URDF [kg·m²].
PYBULLET_CUBE_INERTIA_KGM2 = 7.89756613626481e-05


@dataclass(frozen=True)
class MujocoPhysics:
    """What the PyBullet world sets (masses, friction) and what calibration chose.

    ``contact_solref``: MuJoCo's (time constant [s], damping ratio) of the contacts;
    ``impratio``: how much harder friction is than the normal direction (MuJoCo's
    soft friction lets a held cube creep down at the default 1);
    ``*_margin_m``: Bullet's collision margins, which keep bodies apart by a gap:
    MuJoCo takes the larger margin of a pair and holds that distance;
    ``tip_shape``: the fingertip as a capsule (the hemisphere and the cylinder above it,
    with a rounded top inside the link; MuJoCo collides it with the cube's box in closed
    form) or as ``tip_sim.stl``'s convex hull (general convex collision, which was
    most of ``mj_step``'s time);
    ``hull_vertices``: MuJoCo collides meshes by their convex hulls, here capped in
    size (a 64-point hull of the 1 cm fingertip is off the sphere by ~0.1 mm);
    ``ccd_tolerance_m``: when MuJoCo's convex collision stops refining a distance, on
    the scale of the hulls' own error (MuJoCo's default is 1e-6 m; the looser one is a
    little faster and leaves the calibration table as it was);
    ``joint_damping_Nms_per_rad`` and ``joint_armature_kgm2`` stand in for PyBullet's
    link velocity damping (see ``trifinger-hrl calibrate``).
    """

    cube_mass_kg: float = robot.CUBE_MASS_KG
    cube_inertia_kgm2: float = PYBULLET_CUBE_INERTIA_KGM2  # each principal moment
    cube_friction: float = 1.0
    tip_friction: float = PYBULLET_TIP_FRICTION
    link_friction: float = PYBULLET_LINK_FRICTION
    table_friction: float = PYBULLET_TABLE_FRICTION
    joint_damping_Nms_per_rad: float = 0.0
    joint_armature_kgm2: float = 0.0
    contact_solref: tuple[float, float] = (0.004, 1.0)
    impratio: float = 50.0
    cube_margin_m: float = 0.001  # PyBullet's cube rests 1.0 mm above the table
    finger_margin_m: float = 0.002  # PyBullet holds the tip centre 12 mm off a face (r 10 mm)
    tip_shape: TipShape = "capsule"
    hull_vertices: int = 64  # per collision mesh; the full hulls cost 1.7× per step
    ccd_tolerance_m: float = 1e-4  # convex collision tolerance (MuJoCo's default 1e-6)
    timestep_s: float = robot.CONTROL_DT_S


NOMINAL_PHYSICS = MujocoPhysics()


def physics_of(sample: DynamicsSample | None) -> MujocoPhysics:
    """The physics of a ``DynamicsSample`` (masses, frictions, damping); nominal for None."""
    if sample is None:
        return NOMINAL_PHYSICS
    return MujocoPhysics(
        cube_mass_kg=sample.cube_mass_kg,
        cube_friction=sample.cube_friction,
        tip_friction=sample.tip_friction,
        joint_damping_Nms_per_rad=sample.joint_damping_Nms_per_rad,
    )


@dataclass(frozen=True)
class ModelIndices:
    """Addresses in ``MjData`` of what the platform reads and writes."""

    joints: slice  # the 9 finger joints, in qpos and in qvel / qfrc_applied alike
    cube_qpos: int  # start of the cube's 7 free-joint numbers (x y z, qw qx qy qz)
    cube_dof: int
    tip_sites: np.ndarray  # (3,) site ids
    tip_geoms: np.ndarray  # (3,) geom ids of the fingertip meshes, in finger order
    touch: slice  # the three touch sensors in sensordata [N]
    cube_geom: int


def _robot_package_dir() -> pathlib.Path:
    import robot_properties_fingers

    return pathlib.Path(robot_properties_fingers.__file__).parent


def _urdf_for_mujoco(urdf_path: pathlib.Path, mesh_dir: pathlib.Path) -> tuple[str, dict]:
    """The URDF with MuJoCo's compiler element, and each fingertip's offset on its lower link."""
    root = ET.parse(urdf_path).getroot()
    for mesh in root.iter("mesh"):
        mesh.set("filename", pathlib.Path(mesh.get("filename")).name)
    tip_offsets = {}
    for joint in root.iter("joint"):
        child = joint.find("child").get("link")
        if child in TIP_SITE_NAMES:
            xyz = joint.find("origin").get("xyz", "0 0 0")
            tip_offsets[child] = (joint.find("parent").get("link"), [float(v) for v in xyz.split()])
    mujoco_element = ET.SubElement(root, "mujoco")
    ET.SubElement(
        mujoco_element,
        "compiler",
        meshdir=str(mesh_dir),
        discardvisual="true",
        balanceinertia="true",
        fusestatic="true",
        strippath="true",
    )
    return ET.tostring(root, encoding="unicode"), tip_offsets


def _quat_product(a, b) -> list[float]:
    """Hamilton product of two (w, x, y, z) quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return [
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ]


def _name_tips(spec, shape: TipShape) -> None:
    """Name the fingertip geoms ``TIP_GEOM_NAMES``; for ``"capsule"``, replace their mesh.

    The capsule lies along the link: its lower cap is the fingertip's 1 cm hemisphere,
    and its cylinder ends ``TIP_RADIUS_M`` short of ``TIP_TOP_M`` so that its upper cap
    reaches the mesh's top.
    """
    import mujoco

    if shape not in get_args(TipShape):
        raise ValueError(f"tip_shape must be one of {get_args(TipShape)}, got {shape!r}")
    half_length_m = (TIP_TOP_M - TIP_RADIUS_M) / 2
    for site_name, geom_name in zip(TIP_SITE_NAMES, TIP_GEOM_NAMES, strict=True):
        (geom,) = (g for g in spec.body(site_name).geoms if g.meshname == TIP_MESH)
        geom.name = geom_name
        if shape == "capsule":
            geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
            geom.meshname = ""
            geom.size = [TIP_RADIUS_M, half_length_m, 0.0]
            geom.pos = [0.0, 0.0, half_length_m]
            geom.quat = [1.0, 0.0, 0.0, 0.0]


def assign_collision_bits(model, affinity) -> None:
    """Give body b, and its geoms, ``contype`` bit b and ``conaffinity`` ``affinity[b]``
    (the bits of the bodies it may touch). MuJoCo tests a pair of geoms when either's
    ``contype`` shares a bit with the other's ``conaffinity``."""
    if model.nbody > 31:
        raise ValueError(f"one collision bit per body allows 31 bodies, not {model.nbody}")
    for body in range(model.nbody):
        geoms = model.geom_bodyid == body
        model.geom_contype[geoms] = model.body_contype[body] = 1 << body
        model.geom_conaffinity[geoms] = model.body_conaffinity[body] = affinity[body]


def _filter_collisions(model, excluded_bodies) -> None:
    """Keep MuJoCo from testing the geoms of ``excluded_bodies`` against each other.

    Each body may touch every body but those it is excluded with
    (``assign_collision_bits``), so a pair is tested exactly when neither body is
    excluded for the other. (An ``<exclude>`` in the spec would do the same, but it
    keeps the compiler from fusing the URDF's fixed links, and the unfused model steps
    differently.)
    """
    excluded = {(model.body(a).id, model.body(b).id) for a, b in excluded_bodies}
    affinity = [
        sum(
            1 << other
            for other in range(model.nbody)
            if (body, other) not in excluded and (other, body) not in excluded
        )
        for body in range(model.nbody)
    ]
    assign_collision_bits(model, affinity)


def build_model(physics: MujocoPhysics = NOMINAL_PHYSICS):
    """Compile the scene; returns ``(mujoco.MjModel, ModelIndices)``."""
    import mujoco

    package = _robot_package_dir()
    urdf, tip_offsets = _urdf_for_mujoco(
        package / "urdf" / "pro" / "trifingerpro.urdf", package / "meshes" / "pro"
    )
    spec = mujoco.MjSpec.from_string(urdf)
    for mesh in spec.meshes:
        mesh.maxhullvert = physics.hull_vertices
    spec.option.timestep = physics.timestep_s
    spec.option.gravity = [0.0, 0.0, -9.81]
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = physics.impratio
    spec.option.ccd_tolerance = physics.ccd_tolerance_m

    _name_tips(spec, physics.tip_shape)
    for site_name, (parent, offset) in tip_offsets.items():
        spec.body(parent).add_site(name=site_name, pos=offset, size=[TOUCH_RADIUS_M, 0, 0])
        spec.add_sensor(
            name=f"touch_{site_name}",
            type=mujoco.mjtSensor.mjSENS_TOUCH,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=site_name,
        )

    def other_friction(mu: float) -> list[float]:
        return [physics.cube_friction * mu, 0.0, 0.0]

    for geom in spec.geoms:
        is_tip = geom.name in TIP_GEOM_NAMES
        geom.friction = other_friction(physics.tip_friction if is_tip else physics.link_friction)
        geom.priority = 1
        geom.solref = list(physics.contact_solref)
        geom.condim = 3
        geom.margin = physics.finger_margin_m
    for name in JOINT_NAMES:
        joint = spec.joint(name)
        joint.damping = physics.joint_damping_Nms_per_rad
        joint.armature = physics.joint_armature_kgm2

    world = spec.worldbody
    world.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.5, 0.5, 0.01],
        friction=other_friction(physics.table_friction),
        priority=1,
        solref=list(physics.contact_solref),
    )
    for k in range(ARENA_WALL_SEGMENTS):
        angle = 2 * math.pi * k / ARENA_WALL_SEGMENTS
        for (r0, z0), (r1, z1) in itertools.pairwise(ARENA_WALL_PROFILE_M):
            tilt = math.atan2(r1 - r0, z1 - z0)  # about the tangent, top leaning outwards
            center_r = (r0 + r1) / 2 + ARENA_WALL_THICKNESS_M / 2 * math.cos(tilt)
            spin = (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))
            lean = (math.cos(tilt / 2), 0.0, math.sin(tilt / 2), 0.0)
            world.add_geom(
                name=f"wall_{k}_{z0:.3f}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[
                    ARENA_WALL_THICKNESS_M / 2,
                    max(r0, r1) * math.tan(math.pi / ARENA_WALL_SEGMENTS) * 1.05,
                    math.hypot(r1 - r0, z1 - z0) / 2,
                ],
                pos=[center_r * math.cos(angle), center_r * math.sin(angle), (z0 + z1) / 2],
                quat=_quat_product(spin, lean),
                friction=other_friction(physics.table_friction),
                priority=1,
                solref=list(physics.contact_solref),
            )
    half = robot.CUBE_WIDTH_M / 2
    cube = world.add_body(
        name="cube",
        pos=list(robot.INITIAL_CUBE_POS_WORLD),
        mass=physics.cube_mass_kg,
        ipos=[0.0, 0.0, 0.0],
        inertia=[physics.cube_inertia_kgm2] * 3,
        explicitinertial=True,
    )
    cube.add_freejoint(name="cube")
    cube.add_geom(
        name="cube",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[half, half, half],
        margin=physics.cube_margin_m,
        friction=[physics.cube_friction, 0.0, 0.0],
        priority=0,
        solref=list(physics.contact_solref),
    )

    model = spec.compile()
    _filter_collisions(model, NEVER_TOUCHING_BODIES)
    tip_geoms = [model.geom(name).id for name in TIP_GEOM_NAMES]
    joint_ids = [model.joint(name).id for name in JOINT_NAMES]
    qpos_adr = [int(model.jnt_qposadr[j]) for j in joint_ids]
    dof_adr = [int(model.jnt_dofadr[j]) for j in joint_ids]
    if qpos_adr != list(range(robot.N_JOINTS)) or dof_adr != qpos_adr:
        raise RuntimeError(f"unexpected joint layout in the compiled model: {qpos_adr}, {dof_adr}")
    touch = [int(model.sensor(f"touch_{name}").adr[0]) for name in TIP_SITE_NAMES]
    cube_joint = model.joint("cube").id
    indices = ModelIndices(
        joints=slice(0, robot.N_JOINTS),
        cube_qpos=int(model.jnt_qposadr[cube_joint]),
        cube_dof=int(model.jnt_dofadr[cube_joint]),
        tip_sites=np.array([model.site(name).id for name in TIP_SITE_NAMES]),
        tip_geoms=np.array(tip_geoms),
        touch=slice(touch[0], touch[0] + len(touch)),
        cube_geom=model.geom("cube").id,
    )
    return model, indices
