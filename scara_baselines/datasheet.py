"""What an engineer knows of the drives from their datasheets, and the gains it leads to (issue 27).

A :class:`Datasheet` holds the catalogue stiffness of each joint's transmission (``inf``: rigid) and the servo
loop's delay T_d [s] from measurement to applied torque (encoder and command cycles, half the hold, the current
loop). It is not the simulated drive (:mod:`scara_gym.drive`, which no baseline reads): a worn drive is softer than
its catalogue says, and the controllers are told the catalogue.

The tuning rule (:func:`bandwidths`): on an elastic joint driven from its motor encoder, the feedback's velocity
gain K_v = 3ω b̂_jj (computed torque + integral: K_D = 3ω on the decoupled b̂_jj) acts, above the transmission's mode,
on the rotor's reflected inertia J_j = k_rj² I_mj alone; its crossover K_v / J_j must leave a phase margin φ_m
against the loop delay: (K_v / J_j) T_d ≤ π/2 − φ_m, so ω_j ≤ (π/2 − φ_m) J_j / (3 b̂_jj T_d). A rigid joint's
inertia is b̂_jj itself. b̂_jj is its largest over the θ2 range (the stretched arm for joint 1; the gains do not
depend on the path), and ω_j the smaller of the rule's and the hold's bound
(:func:`scara_baselines.joint_space.bandwidth`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scara_gym import dynamics
from scara_gym.params import ScaraParams
from scara_gym.validation import positive

PHASE_MARGIN = math.radians(30.0)  #: φ_m of the rule: the usual least margin of a servo loop
RIGID = math.inf


@dataclass(frozen=True)
class Datasheet:
    """Catalogue stiffness per joint [N m/rad, N m/rad, N/m, N m/rad] (``inf``: rigid) and the loop delay T_d [s]."""

    stiffness: tuple[float, float, float, float] = (RIGID, RIGID, RIGID, RIGID)
    loop_delay: float = 0.0

    def __post_init__(self) -> None:
        if not (isinstance(self.stiffness, tuple) and len(self.stiffness) == 4
                and all(isinstance(k, int | float) and not isinstance(k, bool) for k in self.stiffness)):
            raise ValueError(f"stiffness must be a tuple of 4 numbers (inf: rigid), got {self.stiffness!r}")
        k = np.asarray(self.stiffness, dtype=float)
        if k.shape != (4,) or np.isnan(k).any() or (k <= 0).any():
            raise ValueError(f"stiffness must hold 4 positive numbers (inf: rigid), got {self.stiffness!r}")
        delay = positive(self.loop_delay, "loop_delay", allow_zero=True)
        if delay > 0.1:
            raise ValueError(f"loop_delay must be at most 0.1 s (a servo loop's), got {delay}")

    @property
    def elastic(self) -> tuple[int, ...]:
        """The joints with a finite catalogue stiffness."""
        return tuple(j for j, k in enumerate(self.stiffness) if math.isfinite(k))


def largest_inertia(params: ScaraParams) -> np.ndarray:
    """max over θ2 in its range of the nominal B̂_jj (4,) [kg m², kg m², kg, kg m²] (B̂ depends on θ2 only)."""
    q = np.zeros((181, 4))
    q[:, 1] = np.linspace(params.joint_lower[1], params.joint_upper[1], len(q))
    return dynamics.inertia_diagonal_rows(q, np.broadcast_to(dynamics.constants(params), (len(q),
                                                                                           dynamics.N_CONSTANTS))).max(0)


def _margin_inertia(sheet: Datasheet, params: ScaraParams, catalogue: ScaraParams | None) -> np.ndarray:
    """(π/2 − φ_m) J_j (4,): J_j the catalogue's rotor inertia on an elastic joint, b̂_jj of ``params`` (its largest)
    on a rigid one; ``catalogue``: whose rotor inertias are the catalogue's (default ``params``: an identified
    model's are estimates, the motor's datasheet knows them)."""
    inertia = np.where(np.isfinite(sheet.stiffness), (catalogue or params).armature, largest_inertia(params))
    return (0.5 * math.pi - PHASE_MARGIN) * inertia


def velocity_gain_bound(sheet: Datasheet, params: ScaraParams, catalogue: ScaraParams | None = None) -> np.ndarray:
    """The rule's largest velocity gain K_v = (π/2 − φ_m) J_j / T_d per joint (4,) [N m s/rad, N s/m]; inf without
    a loop delay."""
    if sheet.loop_delay <= 0.0:
        return np.full(4, math.inf)
    return _margin_inertia(sheet, params, catalogue) / sheet.loop_delay


def bandwidths(sheet: Datasheet, params: ScaraParams, hold_bound: float,
               catalogue: ScaraParams | None = None) -> np.ndarray:
    """ω (4,) [rad/s] of the rule (module docstring) for a law on the model ``params`` (its b̂_jj scales the
    gain K_v = 3ω b̂_jj): ω_j = (π/2 − φ_m) J_j / (3 b̂_jj T_d), at most ``hold_bound`` (the control period's)."""
    omega = np.full(4, float(hold_bound))
    if sheet.loop_delay > 0.0:
        omega = np.minimum(omega, _margin_inertia(sheet, params, catalogue)
                           / (3.0 * largest_inertia(params) * sheet.loop_delay))
    return omega


#: [Hz] of the zero-phase low-pass on the feed-forward deflection K⁻¹τ_s before it is differentiated: τ_s jumps
#: with q̈_d at the path's segment joins, and its raw second difference asked several times the effort limits there;
#: well below the transmissions' modes (37-41 Hz), above the path's content.
DEFLECTION_CUTOFF = 5.0


def flexible_reference(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, spring_torque: np.ndarray,
                       sheet: Datasheet, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The motor reference of the flexible-joint feed-forward: θ_m,d = q_d + K⁻¹ τ_s (n, 4) with the catalogue K and
    the spring torque τ_s the link needs, low-passed with zero phase at :data:`DEFLECTION_CUTOFF`, and its first
    two time derivatives by central differences on the grid ``dt`` [s]; rigid joints keep q_d."""
    from scara_baselines.filters import zero_phase

    k = np.asarray(sheet.stiffness, dtype=float)
    deflection = np.where(np.isfinite(k), spring_torque / np.where(np.isfinite(k), k, 1.0), 0.0)
    if len(deflection) > 12:  # (filtfilt's padding needs a few samples; a shorter table keeps the raw one)
        deflection = zero_phase(deflection, DEFLECTION_CUTOFF, dt)
    d1 = np.gradient(deflection, dt, axis=0)
    return q + deflection, qd + d1, qdd + np.gradient(d1, dt, axis=0)
