"""ScaraParams: every number of the robot, in one place.

The MJCF (:mod:`scara_gym.mjcf`), the closed-form kinematics and dynamics and every controller read this
dataclass; no number of the robot is written anywhere else. Units are SI: m, kg, kg m², s, rad.
Joint index i = 0..3 is the report's joint i+1: q = (θ1, θ2, d3, θ4).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

Vec3 = tuple[float, float, float]
Vec4 = tuple[float, float, float, float]

#: The report's order of the dynamic parameters (Sect. 6.1.3).
DYNAMIC_PARAMETER_NAMES: tuple[str, ...] = (
    "m_l1", "I_l1", "I_m1", "F_m1",
    "m_l2", "I_l2", "I_m2", "F_m2",
    "m_l3", "I_m3", "F_m3",
    "I_l4", "I_m4", "F_m4",
)  # fmt: skip

JOINT_NAMES: tuple[str, ...] = ("theta1", "theta2", "d3", "theta4")

#: Squared radii of gyration of the default payload [m²]: a 3 kg load with I = 3e-3 kg m² on each axis.
PAYLOAD_GYRATION_SQ: Vec3 = (1e-3, 1e-3, 1e-3)


#: Upper bound on an effort limit [N m or N]: MuJoCo silently zeroes controls beyond ~1e10 (mjWARN_BADCTRL).
MAX_EFFORT = 1e6

@dataclass(frozen=True)
class ScaraParams:
    """Geometry, inertia, drive and limit parameters of the SCARA (defaults: docs/model.md's parameter table).

    Inertias are principal moments (I_xx, I_yy, I_zz) about each body's centre of mass, in the body's axes
    (x along the link, z along the joint axes); only I_zz enters the dynamics because every joint axis is vertical,
    the other two only make the MuJoCo bodies physical.
    """

    # Geometry [m]
    a1: float = 0.5  #: length of link 1 (DH a_1)
    a2: float = 0.5  #: length of link 2 (DH a_2)
    l1: float = 0.25  #: distance of link 1's centre of mass from joint 1
    l2: float = 0.25  #: distance of link 2's centre of mass from joint 2
    d0: float = 1.0  #: height of frame 0 above the base frame (T_0^b)

    # Bodies [kg], [kg m²]
    link1_mass: float = 10.0
    link2_mass: float = 8.0
    quill_mass: float = 2.0  #: the prismatic quill: translates with d3, turns with θ1+θ2
    wrist_mass: float = 1.0  #: the wrist/tool: translates with d3, turns with θ1+θ2−θ4
    link1_inertia: Vec3 = (0.0100, 0.2117, 0.2167)
    link2_inertia: Vec3 = (0.0080, 0.1693, 0.1733)
    quill_inertia: Vec3 = (0.0420, 0.0420, 4e-4)  #: a 0.5 m rod of radius 2 cm
    wrist_inertia: Vec3 = (1.0e-3, 1.0e-3, 1.25e-3)
    payload_mass: float = 3.0  #: the report's concentrated tip payload
    payload_inertia: Vec3 = (3e-3, 3e-3, 3e-3)

    # Drives: gear ratio k_r, rotor inertia I_m [kg m²], motor viscous friction F_m [N m s/rad]
    gear_ratios: Vec4 = (50.0, 30.0, 2.0 * math.pi / 0.02, 20.0)  #: joint 3: a 20 mm-lead ball screw [rad/m]
    rotor_inertias: Vec4 = (2e-4, 1e-4, 2.18e-4, 2e-5)  #: joint 3: see docs/model.md (the robust offset)
    motor_viscous: Vec4 = (1e-3, 8e-4, 1e-4, 5e-4)

    # Limits: joint ranges [rad, rad, m, rad] and actuator effort limits [N m, N m, N, N m]
    joint_lower: Vec4 = (-math.radians(170.0), -math.radians(175.0), 0.25, -2.0 * math.pi)
    joint_upper: Vec4 = (math.radians(170.0), math.radians(175.0), 1.05, 2.0 * math.pi)
    effort_limits: Vec4 = (100.0, 50.0, 300.0, 10.0)
    velocity_limits: Vec4 = (7.0, 12.0, 1.5, 35.0)  #: [rad/s, rad/s, m/s, rad/s]; the env ends an episode beyond

    gravity: float = 9.81  #: g0 [m/s²], along −z of the base frame

    def __post_init__(self) -> None:
        for name in ("a1", "a2", "d0", "gravity"):
            _require(getattr(self, name) > 0.0, name, "must be positive")
        for name, link in (("l1", "a1"), ("l2", "a2")):
            value = getattr(self, name)
            _require(0.0 <= value <= getattr(self, link), name, f"must lie in [0, {link}]")
        for name in ("link1_mass", "link2_mass", "quill_mass", "wrist_mass"):
            _require(getattr(self, name) > 0.0, name, "must be positive (a moving body needs mass)")
        _require(self.payload_mass >= 0.0, "payload_mass", "must be non-negative")
        for name in ("link1_inertia", "link2_inertia", "quill_inertia", "wrist_inertia", "payload_inertia"):
            _check_inertia(name, getattr(self, name))
        for name in ("gear_ratios", "rotor_inertias", "motor_viscous", "joint_lower", "joint_upper",
                     "effort_limits", "velocity_limits"):
            _check_vec4(name, getattr(self, name))
        _require(all(k > 0 for k in self.gear_ratios), "gear_ratios", "must be positive")
        _require(all(i >= 0 for i in self.rotor_inertias), "rotor_inertias", "must be non-negative")
        _require(all(f >= 0 for f in self.motor_viscous), "motor_viscous", "must be non-negative")
        _require(all(0 < t <= MAX_EFFORT for t in self.effort_limits), "effort_limits",
                 f"must be positive and at most {MAX_EFFORT:g} (MuJoCo zeroes a control it deems huge)")
        _require(all(v > 0 for v in self.velocity_limits), "velocity_limits", "must be positive")
        for i, (lo, hi) in enumerate(zip(self.joint_lower, self.joint_upper, strict=True)):
            _require(lo < hi, "joint_lower", f"joint {JOINT_NAMES[i]} has an empty range [{lo}, {hi}]")
        _require(self.joint_upper[1] <= math.pi and self.joint_lower[1] >= -math.pi, "joint_upper",
                 "theta2 range must lie in [-pi, pi]")
        _require(self.joint_lower[2] >= 0.0, "joint_lower", "d3 must not go above frame 0 (d3 >= 0)")

    # ---- derived quantities (computed once per instance) ----
    @property
    def tip_mass(self) -> float:
        """m_l3: everything that translates with the quill (quill, wrist, payload) [kg]."""
        return self.quill_mass + self.wrist_mass + self.payload_mass

    @property
    def link2_izz(self) -> float:
        """I_l2: link 2 plus the quill, which turns with θ1+θ2 [kg m²]."""
        return self.link2_inertia[2] + self.quill_inertia[2]

    @property
    def wrist_izz(self) -> float:
        """I_l4: everything that turns with θ1+θ2−θ4 (wrist and payload) [kg m²]."""
        return self.wrist_inertia[2] + self.payload_inertia[2]

    @property
    def armature(self) -> np.ndarray:
        """Diagonal of B_m = K_r I_m K_r, the reflected rotor inertias [kg m², kg m², kg, kg m²]."""
        return np.array([k * k * i for k, i in zip(self.gear_ratios, self.rotor_inertias, strict=True)])

    @property
    def viscous(self) -> np.ndarray:
        """Diagonal of F_v = diag(k_ri² F_mi)."""
        return np.array([k * k * f for k, f in zip(self.gear_ratios, self.motor_viscous, strict=True)])

    @property
    def lower(self) -> np.ndarray:
        return np.array(self.joint_lower)

    @property
    def upper(self) -> np.ndarray:
        return np.array(self.joint_upper)

    @property
    def effort(self) -> np.ndarray:
        return np.array(self.effort_limits)

    def __getstate__(self) -> dict:
        # without the cache beside the fields (scara_gym.dynamics.constants): rebuilt read-only after a pickle
        return {k: v for k, v in self.__dict__.items() if k != "_dynamics_constants"}

    def with_payload(self, mass: float, inertia: Vec3 | None = None) -> ScaraParams:
        """A copy carrying a payload of ``mass`` kg at the tip.

        Without ``inertia`` the payload keeps its radius of gyration (inertia scales with the mass), so
        ``with_payload(0.0)`` is the bare robot: the nominal model of a controller that does not know the load.
        """
        mass = float(mass)
        if not (math.isfinite(mass) and mass >= 0.0):
            raise ValueError(f"mass must be a finite non-negative number, got {mass}")
        moments = tuple(mass * k2 for k2 in PAYLOAD_GYRATION_SQ) if inertia is None else tuple(inertia)
        # a tuple of any length: __post_init__ checks that it holds 3 moments
        return dataclasses.replace(self, payload_mass=mass, payload_inertia=moments)  # type: ignore[arg-type]

    def replace(self, **changes: Any) -> ScaraParams:
        """A validated copy with some fields changed."""
        return dataclasses.replace(self, **changes)


def dynamic_parameters(params: ScaraParams) -> np.ndarray:
    """The report's 14 dynamic parameters π (Sect. 6.1.3), in :data:`DYNAMIC_PARAMETER_NAMES` order.

    I_l1, I_l2, I_l4 are moments about each body's own centre of mass (the Steiner terms sit in the regressor).
    """
    p = params
    return np.array([
        p.link1_mass, p.link1_inertia[2], p.rotor_inertias[0], p.motor_viscous[0],
        p.link2_mass, p.link2_izz, p.rotor_inertias[1], p.motor_viscous[1],
        p.tip_mass, p.rotor_inertias[2], p.motor_viscous[2],
        p.wrist_izz, p.rotor_inertias[3], p.motor_viscous[3],
    ])  # fmt: skip


def _require(ok: bool, name: str, why: str) -> None:
    if not ok:
        raise ValueError(f"ScaraParams.{name} {why}")


def _check_vec4(name: str, value: Any) -> None:
    _require(isinstance(value, tuple) and len(value) == 4, name, f"must be a tuple of 4 numbers, got {value!r}")
    _require(all(isinstance(v, int | float) and math.isfinite(v) for v in value), name,
             f"must hold finite numbers, got {value!r}")


def _check_inertia(name: str, value: Any) -> None:
    _require(isinstance(value, tuple) and len(value) == 3, name, f"must be a tuple (Ixx, Iyy, Izz), got {value!r}")
    _require(all(isinstance(v, int | float) and math.isfinite(v) and v >= 0 for v in value), name,
             f"must hold finite non-negative moments, got {value!r}")
    ixx, iyy, izz = value
    _require(ixx + iyy >= izz and iyy + izz >= ixx and izz + ixx >= iyy, name,
             f"violates the triangle inequality of principal moments: {value!r}")
