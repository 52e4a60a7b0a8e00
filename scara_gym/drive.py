"""The robot's drives as they really are: friction, elastic transmissions, current-loop lag, gain error, cogging,
encoders and delays (issue 26). This module is the data and the per-step formulas; :mod:`scara_gym.mjcf` builds
the MuJoCo model of a :class:`Drive`.

A :class:`Drive` holds per-joint 4-tuples in joint order (θ1, θ2, d3, θ4), link-side units (N m or N, rad or m);
every effect is off by default, so ``Drive()`` is the ideal drive, the report's robot bit for bit. Three presets
(:data:`PRESETS`: ``ideal``, ``industrial``, ``worn``) carry the values of the research note
``research/reality_gap.md`` §6.2; values the note marks as assumptions are marked "assumed" here. The controllers
are never told the drive: only the simulated robot changes.

What is where:

- friction: ``coulomb`` F_c, ``static`` F_s and ``stribeck_velocity`` v_s, as MuJoCo's ``frictionloss`` (a
  constraint that sticks) at the level F(q̇) = F_c + (F_s − F_c) exp(−(q̇/v_s)²), written into the motor dofs'
  ``dof_frictionloss`` before each step (:func:`stribeck_of`); viscous friction is the model's k_r²F_m ×
  ``viscous_scale``; ``friction_drift`` scales F_c, F_s and the viscous friction by one factor per episode;
- elasticity of joints 1 and 2 (two-mass model): ``stiffness`` K1 and ``hardening`` c, τ_spring = K1 φ + c φ³ on
  the deflection φ = link − motor angle, damped by ``elastic_damping_ratio``;
- torque generation: ``current_lag`` (first order), ``gain_error`` ε (applied = (1 + ε) · commanded) and its
  per-episode spread ``gain_error_range``; ``cogging`` A sin(N_p k_r q_motor) (:func:`cogging_of`);
- measurement: ``encoder_bits`` per motor revolution (:func:`quantise_of`) and ``velocity_filter_hz``
  (:func:`filtered_velocity_of`); ``observation_delay`` and ``action_delay`` in physics steps.

Per-episode draws: :func:`draw` turns a :class:`Drive` (its drift and gain-error ranges) or a :class:`DriveRange`
(every numeric field uniform between two drives) into a :class:`DrawnDrive` from a ``numpy.random.Generator``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from scara_gym import dynamics
from scara_gym.compiled import jit
from scara_gym.mjcf import PHYSICS_DT
from scara_gym.params import JOINT_NAMES, ScaraParams

Vec2 = tuple[float, float]
Vec4 = tuple[float, float, float, float]
Range = tuple[float, float]  #: (low, high) of a uniform draw
Bits4 = tuple[int, int, int, int]

ELASTIC_JOINTS = (0, 1)  #: the joints that may be elastic: θ1 and θ2 (harmonic drives)
ENCODER_BITS = (8, 32)  #: the accepted counts per motor revolution, as powers of two [bits]
MAX_DELAY_STEPS = 50  #: the longest observation or action delay [physics steps]: torque_delay's bound, 50 ms
_ZERO4: Vec4 = (0.0, 0.0, 0.0, 0.0)
_ONE4: Vec4 = (1.0, 1.0, 1.0, 1.0)


@dataclass(frozen=True)
class Drive:
    """One drive train per joint (θ1, θ2, d3, θ4); link-side units; every effect off by default (ideal).

    Joints 3 and 4 stay rigid: the quill's ball screw (axial stiffness ≈ 1e8 N/m, assumed; 6 kg moving against
    21.5 kg of reflected rotor) has a ≈ 700 Hz mode, ω·dt ≈ 4.6 > 2 at the 1 ms step, which explicit spring
    integration cannot represent; the wrist's small gear has a mode as high (research note §3).
    """

    #: Coulomb (sliding) friction F_c [N m, N m, N, N m] ≥ 0, as ``frictionloss`` (a sticking constraint).
    coulomb: Vec4 = _ZERO4
    #: static (breakaway) friction F_s ≥ F_c [N m, N m, N, N m]; ``None``: F_s = F_c (no Stribeck peak).
    static: Vec4 | None = None
    #: Stribeck velocity v_s > 0 [rad/s, rad/s, m/s, rad/s] of F(q̇) = F_c + (F_s − F_c) exp(−(q̇/v_s)²).
    stribeck_velocity: Vec4 = (0.02, 0.02, 0.005, 0.02)
    #: factor ≥ 0 on the model's viscous friction k_r²F_m (``ScaraParams.viscous``) [1].
    viscous_scale: Vec4 = _ONE4
    #: (low, high) of a per-episode factor U(low, high) > 0 on F_c, F_s and the viscous friction (temperature) [1].
    friction_drift: Range = (1.0, 1.0)
    #: initial transmission stiffness K1 of joints 1, 2 [N m/rad] ≥ 0; 0 (or ``None``): rigid.
    stiffness: Vec2 = (0.0, 0.0)
    #: hardening c of joints 1, 2 [N m/rad³] ≥ 0: τ_spring = K1 φ + c φ³ (MuJoCo ``stiffness="K1 0 c"``).
    hardening: Vec2 = (0.0, 0.0)
    #: damping ratio ζ ≥ 0 of joints 1, 2's transmission: damping c_e = 2ζ√(K1 J_eff) [N m s/rad], J_eff the
    #: reduced inertia J_m J_l/(J_m + J_l) at the heaviest link inertia over the range (:func:`elastic_damping`).
    elastic_damping_ratio: Vec2 = (0.0, 0.0)
    #: time constant τ_i ≥ 0 [s] of the first-order current loop (MuJoCo ``dyntype="filterexact"``, actearly).
    current_lag: Vec4 = _ZERO4
    #: drive-gain error ε > −1 [1]: applied torque = (1 + ε) · commanded; the controllers do not know it.
    gain_error: Vec4 = _ZERO4
    #: (low, high) of a per-episode U(low, high) added to each joint's ε, drawn per joint [1].
    gain_error_range: Range = (0.0, 0.0)
    #: cogging amplitude A ≥ 0 [link-side N m, N m, N, N m]: τ_cog = A sin(N_p k_r q_motor).
    cogging: Vec4 = _ZERO4
    #: cogging periods N_p per motor revolution (whole numbers ≥ 1) [1].
    cogging_periods: Vec4 = (36.0, 36.0, 36.0, 36.0)
    #: motor encoder counts per MOTOR revolution as bits (ints in [8, 32]), or ``None``: the exact position.
    encoder_bits: Bits4 | None = None
    #: cut-off [Hz] > 0 of the first-order low-pass on the backward difference of the measured position at each
    #: physics step, or ``None``: the exact velocity (:func:`filtered_velocity_of`).
    velocity_filter_hz: float | None = None
    #: delay of the observation [whole physics steps] ≥ 0.
    observation_delay: int = 0
    #: delay of the applied torque after the command [whole physics steps] ≥ 0.
    action_delay: int = 0
    #: lost motion (dead band) of joints 1, 2 [rad]: refused unless 0 (not simulated, see :func:`_check`).
    lost_motion: Vec2 = (0.0, 0.0)

    def __post_init__(self) -> None:
        if self.static is None:
            object.__setattr__(self, "static", self.coulomb)  # F_s = F_c: a drive equals its explicit twin
        object.__setattr__(self, "stiffness", tuple(0.0 if k is None else k for k in _tuple(self.stiffness)))
        _check(self)

    @property
    def elastic(self) -> tuple[int, ...]:
        """The indices (0 = θ1, 1 = θ2) of the elastic joints."""
        return tuple(i for i in ELASTIC_JOINTS if self.stiffness[i] > 0.0)

    @property
    def is_ideal(self) -> bool:
        """Is this today's robot, bit for bit (every effect off)?"""
        return self == IDEAL

    def replace(self, **changes: Any) -> Drive:
        """A validated copy with some fields changed (a new ``coulomb`` without ``static`` keeps F_s = F_c if this
        drive had it: no Stribeck peak appears by the change)."""
        if "coulomb" in changes and "static" not in changes and self.static == self.coulomb:
            changes["static"] = None
        return dataclasses.replace(self, **changes)


def _tuple(value: object) -> tuple:
    return tuple(value) if isinstance(value, tuple | list) else (value,)  # (a scalar: rejected by the length check)


def _fail(name: str, why: str) -> None:
    raise ValueError(f"Drive.{name} {why}")


def _reals(d: Drive, name: str, size: int) -> tuple[float, ...]:
    value = getattr(d, name)
    if not (isinstance(value, tuple) and len(value) == size):
        _fail(name, f"must be a tuple of {size} numbers, got {value!r}")
    if not all(isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v) for v in value):
        _fail(name, f"must hold finite numbers, got {value!r}")
    return tuple(float(v) for v in value)


def _whole(value: object) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


_NONNEGATIVE4 = ("coulomb", "static", "viscous_scale", "current_lag", "cogging")
_NONNEGATIVE2 = ("stiffness", "hardening", "elastic_damping_ratio", "lost_motion")


def _check(d: Drive) -> None:
    """Every field against its bound (see the field docs); ``ValueError`` naming the field."""
    for name in _NONNEGATIVE4:
        if min(_reals(d, name, 4)) < 0.0:
            _fail(name, f"must be non-negative, got {getattr(d, name)!r}")
    for name in _NONNEGATIVE2:
        if min(_reals(d, name, 2)) < 0.0:
            _fail(name, f"must be non-negative, got {getattr(d, name)!r}")
    assert d.static is not None
    if any(s < c for s, c in zip(d.static, d.coulomb, strict=True)):
        _fail("static", f"must be at least coulomb {d.coulomb!r} (breakaway ≥ sliding), got {d.static!r}")
    if min(_reals(d, "stribeck_velocity", 4)) <= 0.0:
        _fail("stribeck_velocity", f"must be positive, got {d.stribeck_velocity!r}")
    for i in ELASTIC_JOINTS:
        if d.stiffness[i] == 0.0 and (d.hardening[i] > 0.0 or d.elastic_damping_ratio[i] > 0.0):
            _fail("stiffness", f"of {JOINT_NAMES[i]} is 0 (rigid) but its hardening or elastic damping is set")
    if any(m > 0.0 for m in d.lost_motion):
        # A range-limited middle hinge is a soft limit at 1 ms (a ±0.145 mrad gap opened to ±0.6 mrad under
        # 10 N m, research note §3); an explicit dead-band spring in qfrc_applied is not built (yet).
        _fail("lost_motion", "must be 0: lost motion is not simulated (a MuJoCo range-limited hinge is too soft "
              "at the 1 ms step and no explicit dead-band spring is built)")
    lo, hi = _reals(d, "friction_drift", 2)
    if not 0.0 < lo <= hi:
        _fail("friction_drift", f"must be a range 0 < low <= high, got {d.friction_drift!r}")
    gain = _reals(d, "gain_error", 4)
    glo, ghi = _reals(d, "gain_error_range", 2)
    if glo > ghi:
        _fail("gain_error_range", f"must be a range low <= high, got {d.gain_error_range!r}")
    if min(gain) + glo <= -1.0:
        _fail("gain_error", f"plus gain_error_range's low must exceed -1 (a positive gain), got {gain!r}")
    periods = _reals(d, "cogging_periods", 4)
    if any(p < 1.0 or p != int(p) for p in periods):
        _fail("cogging_periods", f"must be whole numbers >= 1, got {d.cogging_periods!r}")
    if d.encoder_bits is not None:
        bits = d.encoder_bits
        low, high = ENCODER_BITS
        if not (isinstance(bits, tuple) and len(bits) == 4 and all(_whole(b) and low <= b <= high for b in bits)):
            _fail("encoder_bits", f"must be None or 4 ints in [{low}, {high}], got {bits!r}")
    if d.velocity_filter_hz is not None:
        hz = d.velocity_filter_hz
        if not (isinstance(hz, numbers.Real) and not isinstance(hz, bool) and math.isfinite(hz) and hz > 0.0):
            _fail("velocity_filter_hz", f"must be None or a positive number [Hz], got {hz!r}")
    for name in ("observation_delay", "action_delay"):
        steps = getattr(d, name)
        if not (_whole(steps) and 0 <= steps <= MAX_DELAY_STEPS):
            _fail(name, f"must be a whole number of physics steps in [0, {MAX_DELAY_STEPS}] (an int), got {steps!r}")


# ---- presets (research note §6.2; joints θ1, θ2, d3, θ4) ----

IDEAL = Drive()  #: today's robot: rigid, viscous friction only, exact torque and measurement

#: A new harmonic-drive SCARA (research note §6.2, "industrial"). Coulomb 2 % of the effort limit (Panda 0.6–7 % of
#: max, Gaz et al. RA-L 2019; Stäubli TX40 6–8 N m, FIGAROH's TX40 config); F_s = 1.3 F_c, v_s 0.02 rad/s and
#: 5 mm/s (assumed); friction drift ×U(0.9, 1.1) (assumed spread; temperature dependence: Bittencourt et al. IROS
#: 2010, Simoni et al. Robotica 2017); stiffness: Harmonic Drive CHA manual Table 50.4, joint 1 CHA-25 ratio 50
#: (K1 2.5e4 N m/rad, c 2.4e9 fitted so τ(φ2) = T2), joint 2 CHA-20 ratio 30 (K1 5.7e3, c 6.8e7); ζ 0.03 (assumed);
#: current loop 0.2 ms (assumed: 1–3 kHz loops); gain error U(−2 %, +2 %) per joint (assumed; drive gains must be
#: identified: Gautier & Briot IROS 2011); cogging 2 % of τ_cont = effort/5 at N_p 36 (1–5 % of rated: MuJoCo
#: dcmotor tech note; N_p assumed); 20-bit motor encoders (Yaskawa Σ-7 20–24 bit); velocity: backward difference
#: through a 1 kHz first-order filter (assumed); delays one servo cycle each, 1 ms (assumed).
INDUSTRIAL = Drive(
    coulomb=(2.0, 1.0, 6.0, 0.2), static=(2.6, 1.3, 7.8, 0.26), stribeck_velocity=(0.02, 0.02, 0.005, 0.02),
    friction_drift=(0.9, 1.1), stiffness=(2.5e4, 5.7e3), hardening=(2.4e9, 6.8e7), elastic_damping_ratio=(0.03, 0.03),
    current_lag=(2e-4, 2e-4, 2e-4, 2e-4), gain_error_range=(-0.02, 0.02), cogging=(0.4, 0.2, 1.2, 0.04),
    cogging_periods=(36.0, 36.0, 36.0, 36.0), encoder_bits=(20, 20, 20, 20), velocity_filter_hz=1000.0,
    observation_delay=1, action_delay=1,
)

#: An old, hot, cheap one (research note §6.2, "worn"). Coulomb 4 % of the effort limit, F_s = 1.5 F_c, v_s
#: 0.01 rad/s (assumed; 2.5 mm/s on z: the rotary joints' halving, assumed); viscous ×2 (TX40's identified
#: viscous friction exceeds this model's); drift ×U(0.7, 1.5) (assumed); stiffness 0.7× industrial's curve
#: (flexspline wear, assumed); ζ 0.02 (assumed); current loop 1 ms (assumed); gain error −5 % (thermal derating,
#: assumed) with industrial's ±2 % spread (assumed); cogging 5 % of τ_cont (dcmotor tech note's upper end); 13-bit
#: encoders (2048 lines × 4, assumed) and a 300 Hz velocity filter (assumed); delays 2 ms each (assumed). The note's
#: 1 arcmin lost motion (CHA Table 50.3) is not simulated (``lost_motion``).
WORN = Drive(
    coulomb=(4.0, 2.0, 12.0, 0.4), static=(6.0, 3.0, 18.0, 0.6), stribeck_velocity=(0.01, 0.01, 0.0025, 0.01),
    viscous_scale=(2.0, 2.0, 2.0, 2.0), friction_drift=(0.7, 1.5), stiffness=(0.7 * 2.5e4, 0.7 * 5.7e3),
    hardening=(0.7 * 2.4e9, 0.7 * 6.8e7), elastic_damping_ratio=(0.02, 0.02), current_lag=(1e-3, 1e-3, 1e-3, 1e-3),
    gain_error=(-0.05, -0.05, -0.05, -0.05), gain_error_range=(-0.02, 0.02), cogging=(1.0, 0.5, 3.0, 0.1),
    cogging_periods=(36.0, 36.0, 36.0, 36.0), encoder_bits=(13, 13, 13, 13), velocity_filter_hz=300.0,
    observation_delay=2, action_delay=2,
)

PRESETS: Mapping[str, Drive] = {"ideal": IDEAL, "industrial": INDUSTRIAL, "worn": WORN}



def resolve(drive: str | Drive | None) -> Drive:
    """A :class:`Drive` from a preset name, a ``Drive`` or ``None`` (ideal); ``ValueError`` for unknown names."""
    if drive is None:
        return IDEAL
    if isinstance(drive, Drive):
        return drive
    if isinstance(drive, str) and drive in PRESETS:
        return PRESETS[drive]
    raise ValueError(f"drive must be a Drive, None or one of {sorted(PRESETS)}, got {drive!r}")


# ---- what a drive means for a given robot ----

def deflection_at(torque: float, k1: float, c: float) -> float:
    """The deflection φ ≥ 0 [rad] with K1 φ + c φ³ = ``torque`` ≥ 0 (K1 > 0): the one real root of
    φ³ + pφ − q = 0 (p = K1/c, q = τ/c) in its hyperbolic form 2√(p/3) sinh(asinh(3q/(2p) √(3/p))/3), which does
    not cancel as Cardano's sum of cube roots does when the cubic term is small."""
    if c == 0.0:
        return torque / k1
    p, q = k1 / c, torque / c
    return 2.0 * math.sqrt(p / 3.0) * math.sinh(math.asinh(1.5 * q / p * math.sqrt(3.0 / p)) / 3.0)


def tangent_stiffness(phi: float, k1: float, c: float) -> float:
    """dτ/dφ = K1 + 3c φ² [N m/rad] of the spring K1 φ + c φ³ at deflection ``phi`` [rad]."""
    return k1 + 3.0 * c * phi * phi


def motor_inertia(params: ScaraParams) -> np.ndarray:
    """J_m = k_r² I_m (4,) [kg m², kg m², kg, kg m²]: the motor hinge's armature."""
    return params.armature


def link_inertia_bounds(drive: Drive, params: ScaraParams, samples: int = 721) -> tuple[np.ndarray, np.ndarray]:
    """(smallest, largest) link-side inertia J_l [kg m²] of joints 1 and 2 (2,) over θ2's range.

    J_l,i = 1/[(B_l(q)⁻¹)]_ii: the inertia joint i's link hinge sees with every other joint free (the linearised
    two-mass mode is ω² = K (1/J_l + 1/J_m) exactly), B_l = B(q) (``dynamics.inertia``) less the armature of every
    elastic joint's motor hinge. B depends on θ2 only; ``samples`` points of its range, ends included. (Computed once
    per robot and set of elastic joints: every episode's reset asks for it.)
    """
    low, high = _link_inertia_bounds(drive.elastic, params, samples)
    return low.copy(), high.copy()


@functools.lru_cache(maxsize=64)
def _link_inertia_bounds(elastic: tuple[int, ...], params: ScaraParams, samples: int) -> tuple[np.ndarray,
                                                                                                 np.ndarray]:
    armature = motor_inertia(params)
    theta2 = np.linspace(params.joint_lower[1], params.joint_upper[1], samples)
    values = np.empty((samples, 2))
    for k, t2 in enumerate(theta2):
        b = dynamics.inertia(np.array([0.0, t2, 0.0, 0.0]), params)
        for i in elastic:
            b[i, i] -= armature[i]
        values[k] = 1.0 / np.diag(np.linalg.inv(b))[:2]
    return values.min(axis=0), values.max(axis=0)


def elastic_damping(drive: Drive, params: ScaraParams) -> tuple[float, float]:
    """The damping c_e = 2ζ√(K1 J_eff) [N m s/rad] of joints 1, 2's flex hinges (0 where rigid), J_eff =
    J_m J_l/(J_m + J_l) with J_l the largest link inertia of :func:`link_inertia_bounds` (so the mode's damping
    ratio is at least ζ over the whole range)."""
    _, j_l = link_inertia_bounds(drive, params)
    j_m = motor_inertia(params)
    out = [0.0, 0.0]
    for i in drive.elastic:
        j_eff = j_m[i] * j_l[i] / (j_m[i] + j_l[i])
        out[i] = 2.0 * drive.elastic_damping_ratio[i] * math.sqrt(drive.stiffness[i] * j_eff)
    return out[0], out[1]


def largest_stiffness(drive: Drive, params: ScaraParams, dt: float = PHYSICS_DT) -> tuple[float, float]:
    """The largest tangent stiffness [N m/rad] joints 1, 2 can have at the step ``dt`` [s]: ω·dt < 2, ω² =
    K_t (1/J_l + 1/J_m) with J_l the smallest link inertia of :func:`link_inertia_bounds` (inf where rigid)."""
    j_l, _ = link_inertia_bounds(drive, params)
    j_m = motor_inertia(params)
    out = [math.inf, math.inf]
    for i in drive.elastic:
        out[i] = (2.0 / dt) ** 2 / (1.0 / j_l[i] + 1.0 / j_m[i])
    return out[0], out[1]


def check_for(drive: Drive, params: ScaraParams, dt: float = PHYSICS_DT) -> None:
    """Refuse (``ValueError`` naming ``Drive.stiffness``) an elastic joint whose two-mass mode the step ``dt`` [s]
    cannot integrate (stiffness is explicit in every MuJoCo integrator: stable iff ω·dt < 2), with ω² =
    K_t (1/J_l + 1/J_m), K_t the tangent stiffness at the deflection under the joint's effort limit (the stiffest
    the spring gets while the drive can push), J_l the smallest link-side inertia over the joint range with
    ``params``' payload (pass the lightest payload an episode may carry), J_m = k_r² I_m. Also refuses an elastic
    joint without rotor inertia (the mass matrix would be singular)."""
    for i in drive.elastic:
        if motor_inertia(params)[i] <= 0.0:
            _fail("stiffness", f"of {JOINT_NAMES[i]} needs a rotor inertia (ScaraParams.rotor_inertias > 0)")
    limits = largest_stiffness(drive, params, dt)
    for i in drive.elastic:
        k1, c = drive.stiffness[i], drive.hardening[i]
        k_t = tangent_stiffness(deflection_at(params.effort_limits[i], k1, c), k1, c)
        if k_t >= limits[i]:
            omega_dt = 2.0 * math.sqrt(k_t / limits[i])  # limits[i] is K_t at ω·dt = 2
            _fail("stiffness", f"of {JOINT_NAMES[i]}: tangent stiffness {k_t:.4g} N m/rad at the effort limit "
                  f"{params.effort_limits[i]:g} gives ω·dt = {omega_dt:.3g} >= 2 at dt = {dt:g} s; the largest "
                  f"stiffness that can be simulated is {limits[i]:.4g} N m/rad (K1 + 3cφ² at the effort limit)")


def stiffest(r: DriveRange) -> tuple[Drive, Drive]:
    """The two drives of the box ``r`` whose stability check (:func:`check_for`) covers every drive ``r`` draws:
    K1 at each end with the hardening c at its high end, per joint (``low``'s K1 with ``high``'s c, and ``high``).

    Why two corners suffice. The check is K_t < K_max per elastic joint, where K_max (:func:`largest_stiffness`)
    depends only on the robot and on which joints are elastic (the same for every draw: a range keeps them), and
    K_t(K1, c) = K1 + 3cφ² is the tangent stiffness at φ, the deflection under the effort limit τ:
    K1 φ + c φ³ = τ. Joint i's K_t depends on its own K1 and c only, drawn independently in [K1_lo, K1_hi] ×
    [c_lo, c_hi]. From the spring equation, K_t = 3τ/φ − 2K1; by implicit differentiation, ∂φ/∂c = −φ³/K_t and
    ∂φ/∂K1 = −φ/K_t, so

    - ∂K_t/∂c = −(3τ/φ²)·∂φ/∂c = 3τφ/K_t ≥ 0: K_t grows with c, its largest at c_hi for any K1;
    - ∂K_t/∂K1 = 3τ/(φ K_t) − 2 = (K1 − 3cφ²)/K_t (with τ/φ = K1 + cφ²): not of one sign (K_t is *not*
      monotone in K1: a soft spring with a hard cubic term is stiff at the effort limit), but K1 − 3cφ² strictly
      grows with K1 (φ falls), so it changes sign at most once, from − to +: K_t falls then rises, and its largest
      value on [K1_lo, K1_hi] is at an end.

    So max K_t over the box = max(K_t(K1_lo, c_hi), K_t(K1_hi, c_hi)): the two returned drives. The corner
    (K1_lo, c_hi) is neither end of the range, and it can be the unstable one (tests/test_drive.py)."""
    return dataclasses.replace(r.low, hardening=r.high.hardening), r.high


def check_range_for(r: DriveRange, params: ScaraParams, dt: float = PHYSICS_DT) -> None:
    """Refuse (``ValueError`` naming ``DriveRange.stiffness``) a range any of whose draws :func:`check_for` would
    refuse: the check of its two stiffest corners (:func:`stiffest` says why they cover the whole box)."""
    for corner, what in zip(stiffest(r), ("low's stiffness with high's hardening", "high"), strict=True):
        try:
            check_for(corner, params, dt)
        except ValueError as exc:
            raise ValueError(f"DriveRange.stiffness: a drive it draws ({what}) cannot be simulated: {exc}") from None


def encoder_quantum(drive: Drive, params: ScaraParams) -> np.ndarray:
    """The link-side quantum Δ = 2π/(2^bits k_r) (4,) [rad, rad, m, rad] of the motor encoders; 0 where exact."""
    if drive.encoder_bits is None:
        return np.zeros(4)
    return np.array([2.0 * math.pi / (2.0 ** b * k) for b, k in zip(drive.encoder_bits, params.gear_ratios,
                                                                      strict=True)])


def filter_coefficient(hz: float | None, dt: float = PHYSICS_DT) -> float:
    """α = 1 − exp(−2π f_c dt) of the velocity filter (the exact discretisation of a first-order low-pass of
    cut-off ``hz`` [Hz] held over the step ``dt`` [s]); 1 (no filtering) for ``None``."""
    return 1.0 if hz is None else 1.0 - math.exp(-2.0 * math.pi * hz * dt)


# ---- per-episode draws ----

@dataclass(frozen=True)
class DriveRange:
    """Two drives, ``low`` and ``high``: an episode's drive has every numeric field drawn U(low, high), per
    element (ints: uniformly among the whole numbers between; F_s with the same uniform number as F_c, so that
    F_s ≥ F_c); ``friction_drift`` and ``gain_error_range`` must be equal in both (they are ranges already, drawn
    after by :func:`draw`). Both must have the same structure: the same elastic joints and lagged joints, encoders on
    or off alike, the velocity filter on or off alike (the MuJoCo model depends on them), the same action delay (the
    arms share one delay line)."""

    low: Drive
    high: Drive

    def __post_init__(self) -> None:
        lo, hi = self.low, self.high
        if lo.elastic != hi.elastic:
            raise ValueError(f"DriveRange.stiffness: low and high must have the same elastic joints, got "
                             f"{lo.elastic} and {hi.elastic}")
        for name in ("encoder_bits", "velocity_filter_hz"):
            if (getattr(lo, name) is None) != (getattr(hi, name) is None):
                raise ValueError(f"DriveRange.{name}: must be None in both or in neither")
        for name in ("friction_drift", "gain_error_range"):
            if getattr(lo, name) != getattr(hi, name):
                raise ValueError(f"DriveRange.{name}: must be the same in low and high (it is a range already)")
        if [t > 0 for t in lo.current_lag] != [t > 0 for t in hi.current_lag]:
            raise ValueError("DriveRange.current_lag: low and high must lag the same joints (0 in both or neither: "
                             "the actuators' dynamics are the model's)")
        if lo.action_delay != hi.action_delay:
            raise ValueError(f"DriveRange.action_delay: must be the same in low and high (one torque delay line for "
                             f"every arm), got {lo.action_delay} and {hi.action_delay}")
        for name, a, b in _numeric_pairs(lo, hi):
            if np.any(np.asarray(a) > np.asarray(b)):
                raise ValueError(f"DriveRange.{name}: low must not exceed high, got {a!r} and {b!r}")


def _numeric_pairs(lo: Drive, hi: Drive) -> list[tuple[str, Any, Any]]:
    out = []
    for f in dataclasses.fields(Drive):
        a, b = getattr(lo, f.name), getattr(hi, f.name)
        if a is not None and f.name not in ("friction_drift", "gain_error_range"):
            out.append((f.name, a, b))
    return out


@dataclass(frozen=True, eq=False)
class DrawnDrive:
    """One arm's drive for one episode: the drive (drawn from a :class:`DriveRange`, or the one given), the
    friction factor drawn from its ``friction_drift`` and each joint's total gain error ε + U(gain_error_range)."""

    drive: Drive
    friction_factor: float  #: factor on F_c, F_s and the viscous friction [1]
    gain_error: np.ndarray  #: (4,) applied = (1 + gain_error) · commanded [1]

    @property
    def gain(self) -> np.ndarray:
        """1 + ε (4,): the actuators' ``actuator_gainprm[:, 0]`` for this episode."""
        return 1.0 + self.gain_error

    @property
    def coulomb(self) -> np.ndarray:
        """F_c × the friction factor (4,) [N m, N m, N, N m]."""
        return np.array(self.drive.coulomb) * self.friction_factor

    @property
    def static(self) -> np.ndarray:
        """F_s × the friction factor (4,) [N m, N m, N, N m]."""
        return np.array(self.drive.static) * self.friction_factor

    def viscous(self, params: ScaraParams) -> np.ndarray:
        """The motor dofs' damping k_r²F_m × ``viscous_scale`` × the friction factor (4,)."""
        return params.viscous * np.array(self.drive.viscous_scale) * self.friction_factor


def draw(drive: Drive | DriveRange, rng: np.random.Generator) -> DrawnDrive:
    """One episode's drive from ``rng``. Order of the draws: a :class:`DriveRange`'s fields in declaration order,
    one number per element that differs between low and high (a uniform, an integer for the whole-number fields;
    none for ``static`` where ``coulomb``'s was drawn); then the friction factor, then the four gain errors. A
    range with low == high draws nothing, so an ideal drive consumes no random numbers."""
    d = _draw_drive(drive, rng) if isinstance(drive, DriveRange) else drive
    lo, hi = d.friction_drift
    factor = float(rng.uniform(lo, hi)) if lo < hi else lo
    glo, ghi = d.gain_error_range
    spread = rng.uniform(glo, ghi, size=4) if glo < ghi else np.full(4, glo)
    return DrawnDrive(d, factor, np.array(d.gain_error) + spread)


#: The fields of whole numbers: drawn uniformly among the whole numbers between low and high.
_WHOLE_FIELDS = ("cogging_periods", "encoder_bits", "observation_delay", "action_delay")


def _draw_drive(r: DriveRange, rng: np.random.Generator) -> Drive:
    changes: dict[str, Any] = {}
    coulomb_u: list[float | None] = [None] * 4
    for name, a, b in _numeric_pairs(r.low, r.high):
        lows, highs = (a, b) if isinstance(a, tuple) else ((a,), (b,))
        drawn: list[Any] = []
        for j, (x, y) in enumerate(zip(lows, highs, strict=True)):
            if x == y:
                drawn.append(x)
            elif name in _WHOLE_FIELDS:
                drawn.append(type(x)(rng.integers(int(x), int(y), endpoint=True)))
            else:
                shared = coulomb_u[j] if name == "static" else None  # F_s with F_c's number: F_s >= F_c
                u = float(rng.uniform()) if shared is None else shared
                if name == "coulomb":
                    coulomb_u[j] = u
                drawn.append(x + (y - x) * u)
        changes[name] = tuple(drawn) if isinstance(a, tuple) else drawn[0]
    return dataclasses.replace(r.low, **changes)


def around(drive: Drive, factors: Mapping[str, Range], **ends: tuple[Any, Any]) -> DriveRange:
    """The range of drives about ``drive``: each field of ``factors`` scaled by (low, high) factors (``static`` with
    ``coulomb``'s, so F_s stays ≥ F_c), each field of ``ends`` given as its (low, high) values."""
    lo: dict[str, Any] = {}
    hi: dict[str, Any] = {}
    for name, (a, b) in factors.items():
        value = getattr(drive, name)
        scale = (lambda v, f: tuple(x * f for x in v)) if isinstance(value, tuple) else (lambda v, f: v * f)
        lo[name], hi[name] = scale(value, a), scale(value, b)
        if name == "coulomb":
            lo["static"], hi["static"] = scale(drive.static, a), scale(drive.static, b)
    for name, (a, b) in ends.items():
        lo[name], hi[name] = a, b
    return DriveRange(dataclasses.replace(drive, **lo), dataclasses.replace(drive, **hi))


_FRICTION = ("coulomb", "viscous_scale")
#: Named ranges (``drive_range="industrial_train"``). ``industrial_train``: the residual's training robots about
#: ``industrial``: friction (F_c, F_s, viscous) ×[0.6, 1.6] per joint on top of the preset's own ×U(0.9, 1.1) drift
#: (one unit against another and warm against cold; Coulomb friction of one robot type spreads ±30 % and halves from
#: cold to warm: Bittencourt et al. IROS 2010, assumed for this arm), stiffness and hardening ×[0.8, 1.2] (a
#: catalogue's typical value, ±20 % assumed), current lag 0.1–0.5 ms, cogging ×[0.5, 1.5], 18–22-bit encoders, the
#: velocity filter 500–2000 Hz and 1–2 ms observation delay (assumed spreads of the preset's assumed values).
#: ``industrial_wide``: the held-out draws no training sees, wider each way: friction ×[0.4, 2.5], stiffness
#: ×[0.6, 1.4], lag 0.05–1 ms, cogging ×[0, 2.5], 16–24 bits, 300–3000 Hz, 1–3 ms observation delay. Both keep the
#: preset's 1 ms action delay (every arm shares one torque delay line).
RANGES: Mapping[str, DriveRange] = {
    "industrial_train": around(
        INDUSTRIAL, {**dict.fromkeys(_FRICTION, (0.6, 1.6)), "stiffness": (0.8, 1.2), "hardening": (0.8, 1.2),
                     "cogging": (0.5, 1.5)},
        current_lag=((1e-4,) * 4, (5e-4,) * 4), encoder_bits=((18,) * 4, (22,) * 4), velocity_filter_hz=(500.0, 2000.0),
        observation_delay=(1, 2)),
    "industrial_wide": around(
        INDUSTRIAL, {**dict.fromkeys(_FRICTION, (0.4, 2.5)), "stiffness": (0.6, 1.4), "hardening": (0.6, 1.4),
                     "cogging": (0.0, 2.5)},
        current_lag=((5e-5,) * 4, (1e-3,) * 4), encoder_bits=((16,) * 4, (24,) * 4), velocity_filter_hz=(300.0, 3000.0),
        observation_delay=(1, 3)),
}
#: The preset each named range is drawn about (where an engineer's model of that robot type is identified).
RANGE_PRESETS: Mapping[str, str] = {"industrial_train": "industrial", "industrial_wide": "industrial"}


def resolve_range(drive_range: str | DriveRange | tuple | list) -> DriveRange:
    """A :class:`DriveRange` from a name of :data:`RANGES`, a ``DriveRange`` or (low, high) drives (names or
    ``Drive``s); ValueError otherwise."""
    if isinstance(drive_range, DriveRange):
        return drive_range
    if isinstance(drive_range, str) and drive_range in RANGES:
        return RANGES[drive_range]
    if isinstance(drive_range, tuple | list) and len(drive_range) == 2:
        return DriveRange(resolve(drive_range[0]), resolve(drive_range[1]))
    raise ValueError(f"drive_range must be one of {sorted(RANGES)}, (low, high) drives or a DriveRange, got "
                     f"{drive_range!r}")

# ---- the per-step formulas, one scalar each (the plant's kernels, scara_gym.drivetrain, loop them over arms) ----

@jit
def stribeck_of(qd: float, coulomb: float, static: float, v_s: float) -> float:
    """F(q̇) = F_c + (F_s − F_c) exp(−(q̇/v_s)²) [N m or N]: the friction level at velocity ``qd``, written into the
    motor dof's ``dof_frictionloss`` before each step."""
    x = qd / v_s
    return coulomb + (static - coulomb) * math.exp(-x * x)


@jit
def cogging_of(q_motor: float, amplitude: float, wavenumber: float) -> float:
    """τ_cog = A sin(N_p k_r q_motor) [N m or N] at the motor hinge's link-side position ``q_motor`` [rad, m], the
    wave number N_p k_r [1/rad, 1/m]: the motor dof's ``qfrc_applied``."""
    return amplitude * math.sin(wavenumber * q_motor)


@jit
def quantise_of(q: float, quantum: float) -> float:
    """q̂ = Δ·round(q/Δ), halves to the even count (IEEE round-half-even, as ``numpy.rint``); q for Δ = 0 (the
    quantum of :func:`encoder_quantum`)."""
    exact = quantum == 0.0
    # (one division, by a divisor that is never 0: behind a branch, the compiled code divided by 0 ahead of it)
    reading = quantum * np.rint(q / (1.0 if exact else quantum))
    return q if exact else reading


@jit
def filtered_velocity_of(velocity: float, q_hat: float, previous: float, alpha: float, dt: float) -> float:
    """One step of the velocity estimate: v_k = v_{k−1} + α ((q̂_k − q̂_{k−1})/dt − v_{k−1}) [rad/s, m/s], from the
    readings q̂_k, q̂_{k−1}, α from :func:`filter_coefficient` and the physics step dt [s]."""
    return velocity + alpha * ((q_hat - previous) / dt - velocity)


# ---- the presets as a table (docs/model.md#drives) ----

#: Each field's unit, in the order of the table.
FIELD_UNITS: Mapping[str, str] = {
    "coulomb": "N m, N m, N, N m", "static": "N m, N m, N, N m", "stribeck_velocity": "rad/s, rad/s, m/s, rad/s",
    "viscous_scale": "× k_r²F_m", "friction_drift": "× per episode (low, high)", "stiffness": "N m/rad (θ1, θ2)",
    "hardening": "N m/rad³ (θ1, θ2)", "elastic_damping_ratio": "1 (θ1, θ2)", "current_lag": "s",
    "gain_error": "1", "gain_error_range": "1, per episode (low, high)", "cogging": "N m, N m, N, N m (link side)",
    "cogging_periods": "per motor revolution", "encoder_bits": "bits per motor revolution",
    "velocity_filter_hz": "Hz", "observation_delay": "physics steps", "action_delay": "physics steps",
    "lost_motion": "rad (θ1, θ2)",
}


def _cell(value: object) -> str:
    if value is None:
        return "exact"
    if isinstance(value, tuple):
        return ", ".join(_cell(v) for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def preset_table() -> str:
    """The presets' values, one row per :class:`Drive` field (Markdown)."""
    rows = ["| field | unit | " + " | ".join(PRESETS) + " |", "| --- | --- |" + " --- |" * len(PRESETS)]
    for name, unit in FIELD_UNITS.items():
        cells = [_cell(getattr(d, name)) for d in PRESETS.values()]
        rows.append(f"| `{name}` | {unit} | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"
