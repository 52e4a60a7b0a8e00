"""The MJCF of the SCARA, generated from a :class:`~scara_gym.params.ScaraParams` (never written by hand).

Bodies follow the report's DH frames: ``link1`` turns about z at height d0 (joint ``theta1``), ``link2`` at
(a1, 0, 0) (``theta2``), ``quill`` at (a2, 0, 0) slides along −z (``d3``), ``wrist`` turns about −z (``theta4``),
and ``payload`` is a jointless child of the wrist whose mass may be changed at run time through
``model.body_mass``. The ``tool`` site equals DH frame 4 (z pointing down). Every body has an explicit
``<inertial>``; geoms are visual only (no contacts), so MuJoCo integrates exactly the rigid-body model of
:mod:`scara_gym.dynamics`. Joint ``armature`` = k_r² I_m and ``damping`` = k_r² F_m; actuators are direct torque
/force motors whose ``ctrlrange`` is the effort limit. Menagerie style: default classes, a scene with a floor,
a light and a camera around the robot.
"""

from __future__ import annotations

import mujoco

from scara_gym.params import JOINT_NAMES, ScaraParams

TIMESTEP = 0.001  #: physics step [s]: the report's sampling period

#: Name of the site at DH frame 4 and of the bodies, for lookups.
TOOL_SITE = "tool"
PAYLOAD_BODY = "payload"


def _f(x: float) -> str:
    return repr(float(x))


def _v(values) -> str:
    return " ".join(_f(v) for v in values)


def _inertial(mass: float, pos: tuple[float, float, float], diag: tuple[float, float, float]) -> str:
    return f'<inertial pos="{_v(pos)}" mass="{_f(mass)}" diaginertia="{_v(diag)}"/>'


def to_xml(params: ScaraParams, integrator: str = "implicitfast") -> str:
    """The MJCF text of the robot in its scene."""
    p = params
    arm, visc = p.armature, p.viscous
    lo, hi, eff = p.joint_lower, p.joint_upper, p.effort_limits
    # MuJoCo needs a positive mass on a body; a jointless body may carry zero mass (it is welded to its parent).
    payload_inertial = _inertial(p.payload_mass, (0, 0, 0), p.payload_inertia) if p.payload_mass > 0 else \
        _inertial(0.0, (0, 0, 0), (0, 0, 0))

    def joint(i: int, kind: str, axis: str) -> str:
        return (f'<joint name="{JOINT_NAMES[i]}" class="{kind}" axis="{axis}" range="{_f(lo[i])} {_f(hi[i])}" '
                f'armature="{_f(arm[i])}" damping="{_f(visc[i])}"/>')

    motors = "\n    ".join(
        f'<motor name="{n}" joint="{n}" ctrlrange="{_f(-eff[i])} {_f(eff[i])}"/>' for i, n in enumerate(JOINT_NAMES))
    reach = p.a1 + p.a2
    return f"""<mujoco model="scara">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="{_f(TIMESTEP)}" integrator="{integrator}" gravity="0 0 {_f(-p.gravity)}">
    <flag contact="disable"/>
  </option>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.55 0.65 0.80" rgb2="0.10 0.12 0.16" width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1=".82 .84 .86" rgb2=".72 .74 .76" width="300" height="300"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.05"/>
    <material name="orange" rgba="0.93 0.45 0.10 1"/>
    <material name="grey" rgba="0.35 0.37 0.40 1"/>
    <material name="steel" rgba="0.75 0.77 0.80 1"/>
    <material name="payload" rgba="0.20 0.45 0.85 1"/>
  </asset>
  <default>
    <default class="scara">
      <geom type="capsule" contype="0" conaffinity="0" group="2" material="orange"/>
      <default class="hinge"><joint type="hinge" limited="true"/></default>
      <default class="slide"><joint type="slide" limited="true"/></default>
      <site group="3" rgba="1 0 0 1" size="0.01"/>
    </default>
  </default>
  <worldbody>
    <light name="key" pos="0.5 -1.5 3" dir="-0.2 0.5 -1" directional="true"/>
    <geom name="floor" type="plane" size="{_f(2 * reach)} {_f(2 * reach)} 0.05" pos="0 0 -0.01" material="floor"
          contype="0" conaffinity="0"/>
    <camera name="overview" pos="{_f(2.0 * reach)} {_f(-2.3 * reach)} {_f(p.d0 + 1.2)}"
            xyaxes="0.77 0.64 0 -0.3 0.36 0.88"/>
    <camera name="top" pos="0.3 0 {_f(p.d0 + 2.2)}" xyaxes="1 0 0 0 1 0"/>
    <body name="base" childclass="scara">
      <geom name="pedestal" type="cylinder" size="0.09 {_f(p.d0 / 2)}" pos="0 0 {_f(p.d0 / 2)}" material="grey"/>
      <body name="link1" pos="0 0 {_f(p.d0)}">
        {_inertial(p.link1_mass, (p.l1, 0, 0), p.link1_inertia)}
        {joint(0, "hinge", "0 0 1")}
        <geom name="link1" fromto="0 0 0.04 {_f(p.a1)} 0 0.04" size="0.06"/>
        <body name="link2" pos="{_f(p.a1)} 0 0">
          {_inertial(p.link2_mass, (p.l2, 0, 0), p.link2_inertia)}
          {joint(1, "hinge", "0 0 1")}
          <geom name="link2" fromto="0 0 0.12 {_f(p.a2)} 0 0.12" size="0.05"/>
          <geom name="joint2" type="cylinder" size="0.065 0.06" pos="0 0 0.08" material="grey"/>
          <body name="quill" pos="{_f(p.a2)} 0 0">
            {_inertial(p.quill_mass, (0, 0, 0), p.quill_inertia)}
            {joint(2, "slide", "0 0 -1")}
            <geom name="quill" type="cylinder" fromto="0 0 0.02 0 0 {_f(hi[2] + 0.2)}" size="0.015" material="steel"/>
            <body name="wrist">
              {_inertial(p.wrist_mass, (0, 0, 0), p.wrist_inertia)}
              {joint(3, "hinge", "0 0 -1")}
              <geom name="flange" type="box" size="0.05 0.02 0.01" pos="0 0 0.03" material="grey"/>
              <site name="{TOOL_SITE}" quat="0 1 0 0"/>
              <body name="{PAYLOAD_BODY}">
                {payload_inertial}
                <geom name="payload" type="box" size="0.025 0.025 0.02" pos="0 0 0.0" material="payload"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    {motors}
  </actuator>
</mujoco>
"""


def load_model(params: ScaraParams | None = None, integrator: str = "implicitfast") -> mujoco.MjModel:
    """Compile the robot of ``params`` (default :class:`ScaraParams()`) into a ``mujoco.MjModel``."""
    return mujoco.MjModel.from_xml_string(to_xml(params if params is not None else ScaraParams(), integrator))


def payload_fields(model: mujoco.MjModel, params: ScaraParams) -> tuple[int, float, tuple[float, float, float]]:
    """(payload body id, mass [kg], diagonal inertia [kg m²]) that ``params``' payload writes into a model."""
    return model.body(PAYLOAD_BODY).id, params.payload_mass, params.payload_inertia


def set_payload(model: mujoco.MjModel, params: ScaraParams, data: mujoco.MjData | None = None) -> None:
    """Write ``params``' payload mass and inertia into a compiled ``model`` (no recompilation).

    ``mj_setConst`` then refreshes the derived constants (subtree masses, constraint weights); it uses ``data``
    as scratch space, so reset ``data`` afterwards.
    """
    bid, mass, inertia = payload_fields(model, params)
    model.body_mass[bid] = mass
    model.body_inertia[bid] = inertia
    mujoco.mj_setConst(model, data if data is not None else mujoco.MjData(model))
