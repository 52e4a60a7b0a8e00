"""The MuJoCo model of the SCARA, built from a :class:`~scara_gym.params.ScaraParams` with ``mujoco.MjSpec``.

Two parts, as in MuJoCo Menagerie: the robot (:func:`robot_spec`: compiler and physics options, default classes,
materials, bodies, motors, the ``home`` keyframe) and the scene around it (:func:`scene_spec`: skybox, floor,
light, cameras, then the robot). Bodies follow the report's DH frames: ``link1`` turns about z at height d0
(joint ``theta1``), ``link2`` at (a1, 0, 0) (``theta2``), ``quill`` at (a2, 0, 0) slides along −z (``d3``),
``wrist`` turns about −z (``theta4``), and ``payload`` is a jointless child of the wrist whose mass may be changed
at run time through ``model.body_mass``. The ``tool`` site equals DH frame 4 (z pointing down). Every body has an
explicit inertial; geoms are visual only (no contacts), so MuJoCo integrates exactly the rigid-body model of
:mod:`scara_gym.dynamics`. Joint ``armature`` = k_r² I_m and ``damping`` = k_r² F_m; actuators are direct torque
/force motors whose ``ctrlrange`` is the effort limit.

A :class:`~scara_gym.drive.Drive` (``drive=``; ``None`` or an ideal drive: the model above, bit for bit) changes the
drives (docs/model.md#drives): friction as ``frictionloss`` on the joint that carries the actuator; an elastic joint
i (θ1 or θ2) becomes two coincident hinges in link i's body, the motor hinge named as the rigid joint (its range,
armature, viscous damping, friction and actuator) then the flex hinge ``<name>_flex`` (unlimited, polynomial
stiffness "K1 0 c", transmission damping); link angle = motor angle + flex angle, so ``nq = nv = 4 + the number of
elastic joints`` and :func:`drive_layout` gives the addresses. A current-loop lag makes the joint's actuator a
first-order filter (``dyntype="filterexact"``, ``dynprm[0]`` = τ_i, ``actearly``); the drive-gain error is the
actuator's ``gainprm[0]`` = 1 + ε (``actuator_gainprm[:, 0]``, writable per arm and episode); ``ctrlrange`` stays the
effort limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from scara_gym.params import JOINT_NAMES, ScaraParams, Vec3
from scara_gym.trajectory import REPORT_ELBOW

if TYPE_CHECKING:
    from scara_gym.drive import Drive

PHYSICS_DT = 0.001  #: physics step [s]: the report's sampling period


def physics_steps(seconds: float, name: str, allow_zero: bool = False) -> int:
    """``seconds`` [s] as whole physics steps; ``ValueError`` naming ``name`` unless it is a whole multiple of the
    physics step (and, unless ``allow_zero``, at least one step)."""
    ratio = seconds / PHYSICS_DT
    n = int(round(ratio))
    if abs(ratio - n) > 1e-6 or n < 0 or (n == 0 and not allow_zero):
        raise ValueError(f"{name} must be a whole multiple of the physics step {PHYSICS_DT:g} s, got {seconds!r} s")
    return n

#: Name of the site at DH frame 4 and of the bodies, for lookups.
TOOL_SITE = "tool"
PAYLOAD_BODY = "payload"
HOME_KEY = "home"  #: the keyframe of :func:`home_qpos`
FLEX_SUFFIX = "_flex"  #: an elastic joint's flex hinge is named ``theta1_flex``, ``theta2_flex``
#: ``solreffriction`` of a joint with friction: the shortest time constant MuJoCo's refsafe keeps at the 1 ms step
#: (2 dt), so that a held joint creeps least
FRICTION_SOLREF = (2 * PHYSICS_DT, 1.0)
#: ``solimpfriction``: impedance 0.999 (MuJoCo's default 0.9) makes the friction constraint 100× less soft, so the
#: creep under a held torque below breakaway is 100× slower (docs/model.md#drives); width, midpoint and power as
#: MuJoCo's defaults
FRICTION_SOLIMP = (0.999, 0.999, 0.001, 0.5, 2.0)

#: MJCF's integrator names (``<option integrator=...>``).
INTEGRATORS: dict[str, mujoco.mjtIntegrator] = {
    "Euler": mujoco.mjtIntegrator.mjINT_EULER, "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT, "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "discrete": mujoco.mjtIntegrator.mjINT_DISCRETE,
}

_ROBOT_COLOURS = {"orange": (0.93, 0.45, 0.10, 1), "grey": (0.35, 0.37, 0.40, 1), "steel": (0.75, 0.77, 0.80, 1),
                  "payload": (0.20, 0.45, 0.85, 1)}  # material name -> rgba
#: Default class and axis of joint i (θ1, θ2 about +z; d3 along −z and θ4 about −z: frame 2 points down).
_JOINTS = (("hinge", (0, 0, 1)), ("hinge", (0, 0, 1)), ("slide", (0, 0, -1)), ("hinge", (0, 0, -1)))
_GEOM = mujoco.mjtGeom


def home_qpos(params: ScaraParams) -> np.ndarray:
    """The ``home`` keyframe's q [rad, rad, m, rad]: every joint at the middle of its range, except θ2 at a right
    angle on the report path's elbow branch (REPORT_ELBOW·π/2, the pose of greatest manipulability) when its range
    holds that angle."""
    q = (params.lower + params.upper) / 2.0
    elbow = REPORT_ELBOW * math.pi / 2.0
    if params.joint_lower[1] <= elbow <= params.joint_upper[1]:
        q[1] = elbow
    return q


def robot_spec(params: ScaraParams | None = None, integrator: str = "implicitfast",
               drive: str | Drive | None = None) -> mujoco.MjSpec:
    """The robot alone (no floor, light or camera), with its physics options, ``drive`` and ``home`` keyframe."""
    p = params if params is not None else ScaraParams()
    spec = mujoco.MjSpec()
    _add_robot(spec, p, integrator, _drive_for(drive, p))
    return spec


def scene_spec(params: ScaraParams | None = None, integrator: str = "implicitfast",
               drive: str | Drive | None = None) -> mujoco.MjSpec:
    """The robot in its scene: skybox, floor, light and two cameras, then the robot's elements in the same spec.

    The robot is added like an MJCF ``<include>`` (one namespace), not ``MjSpec.attach``: attach renames every
    element by its prefix, and with an empty one MuJoCo warns at each compile (and writes MUJOCO_LOG.TXT).
    """
    p = params if params is not None else ScaraParams()
    d = _drive_for(drive, p)  # refused before anything is built
    spec = mujoco.MjSpec()
    _add_scene(spec, p)
    _add_robot(spec, p, integrator, d)
    return spec


def to_xml(params: ScaraParams, integrator: str = "implicitfast", drive: str | Drive | None = None) -> str:
    """The MJCF text of the robot in its scene (written by MuJoCo from :func:`scene_spec`)."""
    spec = scene_spec(params, integrator, drive)
    spec.compiler.savecompiled = False  # every number exactly as in the spec (compiled values get 6 digits)
    spec.compiler.savecanonical = False  # fromto and xyaxes as written, not as quaternions
    return spec.to_xml()


def load_model(params: ScaraParams | None = None, integrator: str = "implicitfast",
               drive: str | Drive | None = None) -> mujoco.MjModel:
    """Compile the robot of ``params`` (default :class:`ScaraParams()`) with ``drive`` (a preset name, a
    :class:`~scara_gym.drive.Drive` or ``None``: ideal) in its scene into a ``mujoco.MjModel``."""
    return scene_spec(params, integrator, drive).compile()


def _drive_for(drive: str | Drive | None, params: ScaraParams) -> Drive:
    """``drive`` resolved and checked against ``params`` (``ValueError`` naming the field)."""
    from scara_gym import drive as drives  # (drive.py imports this module's PHYSICS_DT)

    d = drives.resolve(drive)
    drives.check_for(d, params)
    return d


@dataclass(frozen=True, eq=False)
class DriveLayout:
    """Where a model built with a drive keeps each joint: link position q_i = ``qpos[motor_qpos[i]]`` (+
    ``qpos[flex_qpos[k]]`` for the k-th elastic joint ``elastic[k]``); velocities alike with the dofs. Actuator i
    drives joint i's motor hinge."""

    motor_qpos: np.ndarray  #: (4,) qpos address of each joint's motor (or only) coordinate
    motor_dof: np.ndarray  #: (4,) its dof address (qvel, dof_frictionloss, qfrc_applied)
    elastic: np.ndarray  #: (k,) the elastic joints (0 = θ1, 1 = θ2)
    flex_qpos: np.ndarray  #: (k,) their flex hinges' qpos addresses
    flex_dof: np.ndarray  #: (k,) their flex hinges' dof addresses
    flex_joint: np.ndarray  #: (k,) their flex hinges' joint ids (jnt_stiffness)


def drive_layout(model: mujoco.MjModel) -> DriveLayout:
    """The :class:`DriveLayout` of a model from :func:`load_model` (with or without a drive)."""
    motor = [model.joint(name).id for name in JOINT_NAMES]
    elastic = [i for i, name in enumerate(JOINT_NAMES) if mujoco.mj_name2id(
        model, mujoco.mjtObj.mjOBJ_JOINT, name + FLEX_SUFFIX) >= 0]
    flex = [model.joint(JOINT_NAMES[i] + FLEX_SUFFIX).id for i in elastic]
    def ints(values: object) -> np.ndarray:
        return np.array(values, dtype=np.int64)

    return DriveLayout(ints(model.jnt_qposadr[motor]), ints(model.jnt_dofadr[motor]), ints(elastic),
                       ints(model.jnt_qposadr[flex]), ints(model.jnt_dofadr[flex]), ints(flex))


def payload_fields(model: mujoco.MjModel, params: ScaraParams) -> tuple[int, float, tuple[float, float, float]]:
    """(payload body id, mass [kg], diagonal inertia [kg m²]) that ``params``' payload writes into a model."""
    return model.body(PAYLOAD_BODY).id, params.payload_mass, params.payload_inertia


#: The bodies whose mass and inertia :func:`body_fields` gives, in order.
MASS_BODIES = ("link1", "link2", "quill", "wrist", PAYLOAD_BODY)


def body_fields(model: mujoco.MjModel, params: ScaraParams) -> tuple[list[int], np.ndarray, np.ndarray]:
    """(body ids, masses (5,) [kg], diagonal inertias (5, 3) [kg m²]) of :data:`MASS_BODIES` that ``params``
    writes into a model."""
    p = params
    ids = [model.body(name).id for name in MASS_BODIES]
    masses = np.array([p.link1_mass, p.link2_mass, p.quill_mass, p.wrist_mass, p.payload_mass])
    inertias = np.array([p.link1_inertia, p.link2_inertia, p.quill_inertia, p.wrist_inertia, p.payload_inertia])
    return ids, masses, inertias


def set_robot(model: mujoco.MjModel, params: ScaraParams, friction: float | np.ndarray = 1.0,
              data: mujoco.MjData | None = None) -> None:
    """Write every mass, inertia, armature (k_r² I_m) and damping (``friction`` · k_r² F_m; ``friction`` a number
    or (4,) factors) of ``params`` into a compiled ``model``'s bodies and motor dofs (a flex hinge keeps its own),
    then ``mj_setConst`` (with ``data`` as scratch space, as :func:`set_payload`)."""
    ids, masses, inertias = body_fields(model, params)
    model.body_mass[ids] = masses
    model.body_inertia[ids] = inertias
    dofs = drive_layout(model).motor_dof
    model.dof_armature[dofs] = params.armature
    model.dof_damping[dofs] = params.viscous * friction
    mujoco.mj_setConst(model, data if data is not None else mujoco.MjData(model))


def set_payload(model: mujoco.MjModel, params: ScaraParams, data: mujoco.MjData | None = None) -> None:
    """Write ``params``' payload mass and inertia into a compiled ``model`` (no recompilation).

    ``mj_setConst`` then refreshes the derived constants (subtree masses, constraint weights); it uses ``data``
    as scratch space, so reset ``data`` afterwards.
    """
    bid, mass, inertia = payload_fields(model, params)
    model.body_mass[bid] = mass
    model.body_inertia[bid] = inertia
    mujoco.mj_setConst(model, data if data is not None else mujoco.MjData(model))


# ---- the robot part ----

def _add_robot(spec: mujoco.MjSpec, p: ScaraParams, integrator: str, drive: Drive) -> None:
    """The robot's options, classes, materials, bodies, motors and ``home`` keyframe, added to ``spec``."""
    spec.modelname = "scara"
    _set_physics(spec, p, integrator)
    _add_classes(spec)
    for name, rgba in _ROBOT_COLOURS.items():
        spec.add_material(name=name, rgba=rgba)
    _add_arm(spec, p, drive)
    for i, name in enumerate(JOINT_NAMES):
        actuator = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                                     ctrlrange=(-p.effort_limits[i], p.effort_limits[i]))
        if drive.gain_error[i] != 0.0:
            actuator.gainprm[0] = 1.0 + drive.gain_error[i]
        if drive.current_lag[i] > 0.0:
            actuator.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
            actuator.dynprm[0] = drive.current_lag[i]
            actuator.actearly = True  # the force of step k uses the filter state after it: no extra step of delay
    key = home_qpos(p)
    spec.add_key(name=HOME_KEY, qpos=np.insert(key, [i + 1 for i in drive.elastic], 0.0))


def _set_physics(spec: mujoco.MjSpec, p: ScaraParams, integrator: str) -> None:
    """Radians, limits from ranges, inertias as written; 1 ms steps, gravity along −z, no contacts."""
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {sorted(INTEGRATORS)}, got {integrator!r}")
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = PHYSICS_DT
    spec.option.integrator = INTEGRATORS[integrator]
    spec.option.gravity = (0.0, 0.0, -p.gravity)
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT


def _add_classes(spec: mujoco.MjSpec) -> None:
    """Class ``scara``: visual capsules (no contacts, group 2), red tool site (group 3); ``hinge``/``slide``
    inside it: limited joints."""
    scara = spec.add_default("scara", spec.default)
    scara.geom.type, scara.geom.contype, scara.geom.conaffinity, scara.geom.group = _GEOM.mjGEOM_CAPSULE, 0, 0, 2
    scara.geom.material = "orange"
    scara.site.group, scara.site.rgba, scara.site.size[0] = 3, (1, 0, 0, 1), 0.01
    for name, kind in (("hinge", mujoco.mjtJoint.mjJNT_HINGE), ("slide", mujoco.mjtJoint.mjJNT_SLIDE)):
        cls = spec.add_default(name, scara)
        cls.joint.type, cls.joint.limited = kind, mujoco.mjtLimited.mjLIMITED_TRUE


def _add_arm(spec: mujoco.MjSpec, p: ScaraParams, drive: Drive) -> None:
    """Base, links 1 and 2, quill, wrist with the tool site, payload: the report's DH frames."""
    scara = spec.find_default("scara")
    base = spec.worldbody.add_body(name="base", childclass="scara")
    base.add_geom(scara, name="pedestal", type=_GEOM.mjGEOM_CYLINDER, size=(0.09, p.d0 / 2, 0), pos=(0, 0, p.d0 / 2),
                  material="grey")
    link1 = _add_link(spec, base, p, 0, "link1", (0, 0, p.d0), p.link1_mass, (p.l1, 0, 0), p.link1_inertia, drive)
    link1.add_geom(scara, name="link1", fromto=(0, 0, 0.04, p.a1, 0, 0.04), size=(0.06, 0, 0))
    link2 = _add_link(spec, link1, p, 1, "link2", (p.a1, 0, 0), p.link2_mass, (p.l2, 0, 0), p.link2_inertia,
                      drive)
    link2.add_geom(scara, name="link2", fromto=(0, 0, 0.12, p.a2, 0, 0.12), size=(0.05, 0, 0))
    link2.add_geom(scara, name="joint2", type=_GEOM.mjGEOM_CYLINDER, size=(0.065, 0.06, 0), pos=(0, 0, 0.08),
                   material="grey")
    quill = _add_link(spec, link2, p, 2, "quill", (p.a2, 0, 0), p.quill_mass, (0, 0, 0), p.quill_inertia, drive)
    quill.add_geom(scara, name="quill", type=_GEOM.mjGEOM_CYLINDER, fromto=(0, 0, 0.02, 0, 0, p.joint_upper[2] + 0.2),
                   size=(0.015, 0, 0), material="steel")
    wrist = _add_link(spec, quill, p, 3, "wrist", (0, 0, 0), p.wrist_mass, (0, 0, 0), p.wrist_inertia, drive)
    wrist.add_geom(scara, name="flange", type=_GEOM.mjGEOM_BOX, size=(0.05, 0.02, 0.01), pos=(0, 0, 0.03),
                   material="grey")
    wrist.add_site(scara, name=TOOL_SITE, quat=(0, 1, 0, 0))
    # MuJoCo needs a positive mass on a moving body; a jointless body may carry zero mass (welded to its parent).
    inertia = p.payload_inertia if p.payload_mass > 0 else (0.0, 0.0, 0.0)
    payload = wrist.add_body(name=PAYLOAD_BODY, mass=p.payload_mass, ipos=(0, 0, 0), inertia=inertia,
                             explicitinertial=True)
    payload.add_geom(scara, name="payload", type=_GEOM.mjGEOM_BOX, size=(0.025, 0.025, 0.02), material="payload")


def _add_link(spec: mujoco.MjSpec, parent: mujoco.MjsBody, p: ScaraParams, i: int, name: str, pos: Vec3,
              mass: float, com: Vec3, inertia: Vec3, drive: Drive) -> mujoco.MjsBody:
    """A body at ``pos`` [m] in ``parent`` with its inertial (mass [kg], COM [m], principal moments [kg m²]) and
    joint i: range, armature k_r² I_m and damping k_r² F_m × the drive's viscous scale from ``p``, the drive's
    friction at rest (F_s) and, for an elastic joint, its flex hinge."""
    body = parent.add_body(name=name, pos=pos, mass=mass, ipos=com, inertia=inertia, explicitinertial=True)
    kind, axis = _JOINTS[i]
    damping = p.viscous[i] * drive.viscous_scale[i]  # (× 1.0: the same bits)
    joint = body.add_joint(spec.find_default(kind), name=JOINT_NAMES[i], axis=axis,
                           range=(p.joint_lower[i], p.joint_upper[i]), armature=p.armature[i], damping=(damping, 0, 0))
    assert drive.static is not None
    if drive.static[i] > 0.0:
        joint.frictionloss = drive.static[i]  # the level at rest; the per-step Stribeck kernel writes it after
    if not drive.is_ideal:  # every drive's friction constraint alike (a range may draw friction its low end lacks)
        joint.solref_friction = FRICTION_SOLREF
        joint.solimp_friction = FRICTION_SOLIMP
    if i in drive.elastic:
        from scara_gym.drive import elastic_damping  # (drive.py imports this module's PHYSICS_DT)

        body.add_joint(name=JOINT_NAMES[i] + FLEX_SUFFIX, type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis,
                       limited=mujoco.mjtLimited.mjLIMITED_FALSE,
                       stiffness=(drive.stiffness[i], 0.0, drive.hardening[i]),
                       damping=(elastic_damping(drive, p)[i], 0.0, 0.0))
    return body


# ---- the scene part ----

def _add_scene(spec: mujoco.MjSpec, p: ScaraParams) -> None:
    """Offscreen buffer, skybox, a matte checker floor 2.5 times the reach wide, a directional light, a dimmed
    headlight, two cameras.

    The floor has no specular highlight and the headlight (which moves with the camera) is dimmed from MuJoCo's
    0.4 diffuse, 0.5 specular to 0.3: straight down from ``top`` both met the floor head-on and washed it out (56 %
    of the frame near-white, the default headlight with the default specular 0.5; tests/test_env.py)."""
    spec.visual.global_.offwidth, spec.visual.global_.offheight = 1280, 960
    spec.visual.quality.shadowsize = 2048
    spec.visual.headlight.diffuse = spec.visual.headlight.specular = (0.3, 0.3, 0.3)
    spec.add_texture(type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     rgb1=(0.55, 0.65, 0.80), rgb2=(0.10, 0.12, 0.16), width=256, height=256)
    spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=(0.82, 0.84, 0.86), rgb2=(0.72, 0.74, 0.76), width=300, height=300)
    floor = spec.add_material(name="floor", texrepeat=(10, 10), reflectance=0.05, specular=0.0, shininess=0.0)
    floor.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    world, reach = spec.worldbody, p.a1 + p.a2
    world.add_light(name="key", pos=(0.5, -1.5, 3), dir=(-0.2, 0.5, -1), type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    world.add_geom(name="floor", type=_GEOM.mjGEOM_PLANE, size=(2.5 * reach, 2.5 * reach, 0.05), pos=(0, 0, -0.01),
                   material="floor", contype=0, conaffinity=0)
    world.add_camera(name="overview", pos=(2.0 * reach, -2.3 * reach, p.d0 + 1.2),
                     xyaxes=(0.77, 0.64, 0, -0.3, 0.36, 0.88))
    # straight down on the base, the reach (a disc of a1 + a2) inside the frame and the frame inside the floor
    world.add_camera(name="top", pos=(0, 0, p.d0 + 2.6 * reach), xyaxes=(1, 0, 0, 0, 1, 0))
