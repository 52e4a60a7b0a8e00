"""Joint-space motion control (report Sect. 6.1): PD + gravity, inverse dynamics, robust and adaptive control, and two
industrial yardsticks with integral action: PID + gravity with acceleration feed-forward, computed torque + integral.

All track the joint reference (q_d, q̇_d, q̈_d) of the 2nd-order CLIK (as in the report) with the *nominal* model
of the task (``task.params``: by default without the payload). q̃ = q_d − q throughout.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from scara_baselines.controller import (
    ACCELERATION,
    POSITION,
    VELOCITY,
    Controller,
    add_feed_forward,
    diag4,
    integrate,
    minus,
    row4,
)
from scara_gym import dynamics
from scara_gym.compiled import jit
from scara_gym.dynamics import G0, M3, VISCOUS, inertia_diagonal_of, inverse_dynamics_of, regressor_into
from scara_gym.params import DYNAMIC_PARAMETER_NAMES, dynamic_parameters


def _start_inertia(ctrl: Controller, arms: np.ndarray) -> np.ndarray:
    """b̂_ii, the diagonal of the nominal B̂(q_d(0)) at the start of each arm's reference (len(arms), 4): the decoupled
    joint inertias [kg m², kg m², kg, kg m²] the per-joint gains are placed on."""
    start = np.stack([ctrl._rows.tables[i][0, :4] for i in arms.tolist()])
    return dynamics.inertia_diagonal_rows(start, ctrl.model[arms])


@jit
def _pd_gravity(q, qd, ref, kp, kd, k, out):
    for i in range(q.shape[0]):
        for j in range(4):
            out[i, j] = kp[i, j] * (ref[i, POSITION + j] - q[i, j]) + kd[i, j] * (ref[i, VELOCITY + j] - qd[i, j])
        out[i, 2] = out[i, 2] + -(k[i, M3] * k[i, G0])  # ĝ3 = −m̂_l3 g0
        add_feed_forward(ref, i, out)


@jit
def _outer(q, qd, ref, i, kp, kd) -> tuple:
    """The outer loop's y = q̈_d + K_D q̃̇ + K_P q̃ [rad/s², m/s²] of arm i (4 floats)."""
    a, ev, e = row4(ref, i, ACCELERATION), minus(ref, i, VELOCITY, row4(qd, i, 0)), minus(ref, i, POSITION,
                                                                                          row4(q, i, 0))
    return (a[0] + kd[0] * ev[0] + kp[0] * e[0], a[1] + kd[1] * ev[1] + kp[1] * e[1],
            a[2] + kd[2] * ev[2] + kp[2] * e[2], a[3] + kd[3] * ev[3] + kp[3] * e[3])


@jit
def _inverse_dynamics(q, qd, ref, kp, kd, k, out):
    for i in range(q.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = inverse_dynamics_of(
            q[i, 1], row4(qd, i, 0), _outer(q, qd, ref, i, kp, kd), k[i])
        add_feed_forward(ref, i, out)


@jit
def _computed_torque_integral(q, qd, ref, kp, kd, ki, integral, bound, dt, k, out):
    for i in range(q.shape[0]):
        y = _outer(q, qd, ref, i, kp[i], kd[i])
        integ = integrate(integral, i, minus(ref, i, POSITION, row4(q, i, 0)), dt, bound)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = inverse_dynamics_of(
            q[i, 1], row4(qd, i, 0), (y[0] + ki[i, 0] * integ[0], y[1] + ki[i, 1] * integ[1],
                                      y[2] + ki[i, 2] * integ[2], y[3] + ki[i, 3] * integ[3]), k[i])
        add_feed_forward(ref, i, out)


@jit
def _robust(q, qd, ref, kp, kd, qz, rho, eps, k, out):
    for i in range(q.shape[0]):
        ev, e, a = minus(ref, i, VELOCITY, row4(qd, i, 0)), minus(ref, i, POSITION, row4(q, i, 0)), \
            row4(ref, i, ACCELERATION)
        z = (qz[0] * ev[0], qz[1] * ev[1], qz[2] * ev[2], qz[3] * ev[3])
        nz = math.sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2] + z[3] * z[3])
        gain = rho / (nz if nz >= eps else eps)
        b = inertia_diagonal_of(math.cos(q[i, 1]), k[i])
        for j in range(4):
            out[i, j] = b[j] * (a[j] + kd[j] * ev[j] + kp[j] * e[j] + gain * z[j]) + k[i, VISCOUS + j] * qd[i, j]
        out[i, 2] = out[i, 2] + -(k[i, M3] * k[i, G0])
        add_feed_forward(ref, i, out)


@jit
def _pid_gravity(q, qd, ref, gains, integral, bound, dt, k, out):
    for i in range(q.shape[0]):
        g = gains[i]  # K_P,j = g[j], K_D,j = g[4 + j], K_I,j = g[8 + j]
        e = minus(ref, i, POSITION, row4(q, i, 0))
        integ = integrate(integral, i, e, dt, bound)
        ff = inverse_dynamics_of(ref[i, POSITION + 1], (0.0, 0.0, 0.0, 0.0), row4(ref, i, ACCELERATION), k[i])
        for j in range(4):
            out[i, j] = ff[j] + g[j] * e[j] + g[4 + j] * (ref[i, VELOCITY + j] - qd[i, j]) + g[8 + j] * integ[j]
        add_feed_forward(ref, i, out)


@jit
def _adaptive(q, qd, ref, lam, kd, pi_hat, adapted, gain, geom, y, out):
    for i in range(q.shape[0]):
        e, ev = minus(ref, i, POSITION, row4(q, i, 0)), minus(ref, i, VELOCITY, row4(qd, i, 0))
        v, a = row4(ref, i, VELOCITY), row4(ref, i, ACCELERATION)
        sigma = (ev[0] + lam[0] * e[0], ev[1] + lam[1] * e[1], ev[2] + lam[2] * e[2], ev[3] + lam[3] * e[3])
        qd_r = (v[0] + lam[0] * e[0], v[1] + lam[1] * e[1], v[2] + lam[2] * e[2], v[3] + lam[3] * e[3])
        qdd_r = (a[0] + lam[0] * ev[0], a[1] + lam[1] * ev[1], a[2] + lam[2] * ev[2], a[3] + lam[3] * ev[3])
        regressor_into(math.cos(q[i, 1]), math.sin(q[i, 1]), row4(qd, i, 0), qd_r, qdd_r, geom, y)
        pi = pi_hat[i]
        for r in range(4):
            yp = 0.0  # Y π̂ in the order of π (a zero entry of Y adds nothing, to the bit)
            for j in range(pi.shape[0]):
                yp = yp + y[r, j] * pi[j]
            out[i, r] = yp + kd[r] * sigma[r]
        add_feed_forward(ref, i, out)
        for a in range(adapted.shape[0]):  # π̂̇_s = K_π,s⁻¹ Y_sᵀ σ, after τ used π̂
            s = adapted[a]
            rate = 0.0
            for r in range(4):
                rate = rate + y[r, s] * sigma[r]
            pi[s] += gain[a] * rate


@dataclass
class PDGravity(Controller):
    """Decentralised PD with gravity compensation: τ = K_P q̃ + K_D q̃̇ + ĝ(q) (not in the report; the usual yardstick).

    Default gains: each joint a critically damped loop of bandwidth ``omega`` on the nominal b̂_ii at the start:
    K_P,i = b̂_ii ω², K_D,i = 2 b̂_ii ω.

    Assumes: ĝ of the nominal model, and b̂_ii at the start for its gains; otherwise nothing of the model, a rigid
    robot with viscous friction only — no Coulomb friction, elastic joint, torque lag, gain error, cogging or delay
    (a drive's; scara_gym.drive) — and that the state it is given is the joints' true one.
    """

    name = "pd_gravity"
    omega: float = 30.0  #: rad/s
    kp: tuple | None = None
    kd: tuple | None = None

    def _allocate(self, n: int) -> None:
        self._kp, self._kd = np.zeros((n, 4)), np.zeros((n, 4))

    def _reset_arms(self, arms: np.ndarray) -> None:
        b = _start_inertia(self, arms)
        self._kp[arms] = diag4(self.kp, "kp") if self.kp is not None else b * self.omega**2
        self._kd[arms] = diag4(self.kd, "kd") if self.kd is not None else 2.0 * b * self.omega

    def law(self, q, qd, ref, out) -> None:
        _pd_gravity(q, qd, ref, self._kp, self._kd, self.model, out)


@dataclass
class InverseDynamics(Controller):
    """Computed torque (Sect. 6.1.1): u = B̂(q) y + n̂(q, q̇), y = q̈_d + K_D q̃̇ + K_P q̃ (nominal B̂, n̂).

    The report gives no gains of its own for this law; the defaults are those of its robust controller.

    Assumes: the nominal model exact (B̂, n̂ of ``task.params``), a rigid robot with viscous friction only — no
    Coulomb friction, elastic joint, torque lag, gain error, cogging or delay (a drive's; scara_gym.drive) — and
    that the state it is given is the joints' true one.
    """

    name = "inverse_dynamics"
    kp: tuple = (1250.0, 1250.0, 2000.0, 1250.0)
    kd: tuple = (100.0, 100.0, 250.0, 100.0)

    def _allocate(self, n: int) -> None:
        self._kp, self._kd = diag4(self.kp, "kp"), diag4(self.kd, "kd")

    def law(self, q, qd, ref, out) -> None:
        _inverse_dynamics(q, qd, ref, self._kp, self._kd, self.model, out)


@dataclass
class Robust(Controller):
    """Unit-vector robust control with a boundary layer (Sect. 6.1.2).

    u = B̂ y + n̂ with B̂ = diag B(q) and n̂ = F_v q̇ + g(q) (no C q̇), y = q̈_d + K_D q̃̇ + K_P q̃ + w,
    z = Dᵀ Q ξ (ξ = [q̃; q̃̇], D = [0; I]), w = ρ z/‖z‖ if ‖z‖ ≥ ε else ρ z/ε.

    Assumes: the model's error bounded by what ρ covers (diag B̂, F̂_v, ĝ of the nominal model), a rigid robot with
    viscous friction only — no Coulomb friction, elastic joint, torque lag, gain error, cogging or delay (a drive's;
    scara_gym.drive) — and that the state it is given is the joints' true one.
    """

    name = "robust"
    kp: tuple = (1250.0, 1250.0, 2000.0, 1250.0)
    kd: tuple = (100.0, 100.0, 250.0, 100.0)
    q_diag: tuple = (100.0, 100.0, 100.0, 100.0, 0.1, 0.1, 0.1, 0.1)  #: diagonal of Q (8×8)
    rho: float = 10.0
    eps: float = 0.01

    def _allocate(self, n: int) -> None:
        self._kp, self._kd = diag4(self.kp, "kp"), diag4(self.kd, "kd")
        qd = np.asarray(self.q_diag, dtype=float)
        if qd.shape != (8,) or (qd < 0).any():
            raise ValueError(f"q_diag must hold the 8 non-negative diagonal entries of Q, got {self.q_diag!r}")
        if not (self.rho >= 0 and self.eps > 0):
            raise ValueError(f"rho must be >= 0 and eps > 0, got rho={self.rho}, eps={self.eps}")
        # with a diagonal Q, z = Dᵀ Q ξ keeps only the velocity block: z = Q₂₂ q̃̇
        self._qz = qd[4:].copy()

    def law(self, q, qd, ref, out) -> None:
        _robust(q, qd, ref, self._kp, self._kd, self._qz, float(self.rho), float(self.eps), self.model, out)


#: The largest phase the sample-and-hold of the control period may cost at a tuned loop's crossover [rad].
HOLD_PHASE_LAG = math.radians(5.0)
#: ω_c/ω, the crossover of L(s) = (3ωs² + 3ω²s + ω³)/s³ (the open loop whose closed loop is (s + ω)³): |L(jrω)| = 1
#: ⇔ r⁶ = 9r⁴ + 3r² + 1.
CROSSOVER_RATIO = math.sqrt(max(np.roots([1.0, -9.0, -3.0, -1.0]).real))
#: The integral action alone may supply at most this share of a joint's effort limit (the anti-windup clamp).
INTEGRAL_SHARE = 0.25


def bandwidth(dt: float) -> float:
    """ω [rad/s] of the (s + ω)³ loops called every ``dt`` [s]: the hold's delay dt/2 costs :data:`HOLD_PHASE_LAG`
    at the crossover ω_c = :data:`CROSSOVER_RATIO`·ω (57.1 rad/s at 1 kHz; phase margin 71° − 5°)."""
    return 2.0 * HOLD_PHASE_LAG / (CROSSOVER_RATIO * dt)


def _omega(omega: float | Sequence[float] | None, dt: float) -> float | np.ndarray:
    """The pole ω [rad/s] of a controller: ``omega`` if given (> 0; one number, or one per joint (4,)), else
    :func:`bandwidth` of its period ``dt``."""
    if omega is None:
        return bandwidth(dt)
    if isinstance(omega, bool | str | bytes):
        raise ValueError(f"omega must be a positive number of rad/s (or four), got {omega!r}")
    if np.ndim(omega) == 1:
        w = diag4(omega, "omega")
        if not (w > 0).all():
            raise ValueError(f"omega must be positive numbers of rad/s, got {omega!r}")
        return w
    w0 = float(omega)  # type: ignore[arg-type]  # (one number here: np.ndim(omega) == 0)
    if not (np.isfinite(w0) and w0 > 0):
        raise ValueError(f"omega must be a positive number of rad/s (or four), got {omega!r}")
    return w0


def _integral_bound(i_max, ki: np.ndarray, torque_per_unit: np.ndarray, effort: np.ndarray) -> np.ndarray:
    """The clamp on |∫q̃_i| [rad s, m s]: ``i_max`` if given, else the ∫q̃ at which the integral action
    torque_per_unit·K_I ∫q̃ reaches :data:`INTEGRAL_SHARE` of the effort limit (unbounded where K_I = 0)."""
    if i_max is not None:
        return np.broadcast_to(diag4(i_max, "i_max"), ki.shape).copy()
    per_unit = torque_per_unit * ki
    with np.errstate(divide="ignore"):
        return np.where(per_unit > 0, INTEGRAL_SHARE * effort / per_unit, math.inf)


@dataclass
class PIDGravity(Controller):
    """Decentralised PID with gravity compensation and acceleration feed-forward, as industrial drives run it (not in
    the report): τ = B̂(q_d) q̈_d + ĝ(q) + K_P q̃ + K_D q̃̇ + K_I ∫q̃ dt [N m, N].

    B̂(q_d) q̈_d + ĝ is the nominal inverse dynamics at (q_d, 0, q̈_d) (ĝ = (0, 0, −m̂_l3 g0, 0) does not depend on q):
    no Coriolis, friction or feedback linearisation, the payload only if the task's nominal model has it.
    Default gains, per joint, by pole placement on the decoupled inertia b̂_ii = B̂_ii(q_d(0)) of each arm: the
    closed loop b̂_ii s³ + K_D s² + K_P s + K_I = b̂_ii (s + ω)³, i.e. K_P = 3b̂ω², K_D = 3b̂ω, K_I = b̂ω³, with
    ω = :func:`bandwidth` of the call period (57.1 rad/s at 1 kHz) unless ``omega`` is given.
    Anti-windup: after every step each ∫q̃_i is clamped to ±``i_max``; by default the bound at which K_I ∫q̃ alone
    reaches :data:`INTEGRAL_SHARE` (25 %) of the joint's effort limit. The integral is per arm, zero at reset.

    Assumes: B̂(q_d), ĝ of the nominal model; the integral takes up a constant torque error, a rigid robot with
    viscous friction only — no Coulomb friction, elastic joint, torque lag, gain error, cogging or delay (a drive's;
    scara_gym.drive) — and that the state it is given is the joints' true one.
    """

    name = "pid_gravity"
    omega: float | tuple | None = None  #: rad/s, one or one per joint; None: bandwidth(dt)
    kp: tuple | None = None
    kd: tuple | None = None
    ki: tuple | None = None
    i_max: tuple | None = None  #: bound on |∫q̃| [rad s, rad s, m s, rad s]

    def _allocate(self, n: int) -> None:
        self._gains = np.zeros((n, 12))  #: per arm [K_P, K_D, K_I] (one row read per call)
        self._bound, self.integral = np.zeros((n, 4)), np.zeros((n, 4))

    def _reset_arms(self, arms: np.ndarray) -> None:
        b, w = _start_inertia(self, arms), _omega(self.omega, self.dt)
        for j, (given, name, placed) in enumerate(((self.kp, "kp", 3.0 * b * w**2), (self.kd, "kd", 3.0 * b * w),
                                                   (self.ki, "ki", b * w**3))):
            self._gains[arms, 4 * j:4 * j + 4] = diag4(given, name) if given is not None else placed
        ki = self._gains[arms, 8:12]
        self._bound[arms] = _integral_bound(self.i_max, ki, np.ones_like(ki), self._effort)
        self.integral[arms] = 0.0

    def law(self, q, qd, ref, out) -> None:
        _pid_gravity(q, qd, ref, self._gains, self.integral, self._bound, self.dt, self.model, out)

    def log_state(self) -> dict[str, np.ndarray]:
        """∫q̃ dt of every arm (N, 4) [rad s, m s] (the live array: copy to keep)."""
        return {"integral": self.integral}


@dataclass
class ComputedTorqueIntegral(InverseDynamics):
    """Computed torque with integral action: u = B̂(q) y + Ĉ(q, q̇)q̇ + F̂_v q̇ + ĝ(q),
    y = q̈_d + K_D q̃̇ + K_P q̃ + K_I ∫q̃ dt (the law of :class:`InverseDynamics` plus the integral) [N m, N].

    With the nominal model exact, the error obeys q̃⃛ + K_D q̃̈ + K_P q̃̇ + K_I q̃ = 0 per joint. Default gains by pole
    placement, the same for every joint: (s + ω)³ → K_P = 3ω², K_D = 3ω, K_I = ω³, with ω = :func:`bandwidth` of the
    call period (57.1 rad/s at 1 kHz) unless ``omega`` is given. Anti-windup: each ∫q̃_i is clamped to ±``i_max``
    after every step; by default the bound at which b̂_ii K_I ∫q̃ (b̂_ii = B̂_ii(q_d(0))) reaches
    :data:`INTEGRAL_SHARE` (25 %) of the joint's effort limit. The integral is per arm, zero at reset.

    Assumes: the nominal model (B̂, Ĉ, F̂_v, ĝ); the integral takes up a constant torque error, a rigid robot with
    viscous friction only — no Coulomb friction, elastic joint, torque lag, gain error, cogging or delay (a drive's;
    scara_gym.drive) — and that the state it is given is the joints' true one.
    """

    name = "computed_torque_integral"
    # None: the pole-placement gains of _allocate (InverseDynamics has fixed defaults)
    kp: tuple | None = None  # type: ignore[assignment]
    kd: tuple | None = None  # type: ignore[assignment]
    ki: tuple | None = None
    omega: float | tuple | None = None  #: rad/s, one or one per joint; None: bandwidth(dt)
    i_max: tuple | None = None  #: bound on |∫q̃| [rad s, rad s, m s, rad s]

    def _allocate(self, n: int) -> None:
        w = self._poles()
        self._kp, self._kd, self._ki = (diag4(given if given is not None else placed, name) for given, name, placed
                                        in ((self.kp, "kp", 3.0 * w**2), (self.kd, "kd", 3.0 * w),
                                            (self.ki, "ki", w**3)))
        self._bound, self.integral = np.zeros((n, 4)), np.zeros((n, 4))
        #: each arm's K_P, K_D, K_I (3, N, 4): the placed ones, or lower (scara_baselines.vibration)
        self._placed = np.stack([self._kp, self._kd, self._ki])
        self._rows_of_gains = np.tile(self._placed[:, None], (1, n, 1))

    def _poles(self) -> float | np.ndarray:
        """ω [rad/s] (one, or per joint) of the pole-placed gains: ``omega`` or the call period's bandwidth."""
        return _omega(self.omega, self.dt)

    def _reset_arms(self, arms: np.ndarray) -> None:
        ki = np.broadcast_to(self._ki, (len(arms), 4))
        self._bound[arms] = _integral_bound(self.i_max, ki, _start_inertia(self, arms), self._effort)
        self.integral[arms], self._rows_of_gains[:, arms] = 0.0, self._placed[:, None]

    def law(self, q, qd, ref, out) -> None:
        """y of :class:`InverseDynamics` plus K_I ∫q̃ dt, the integral advanced by this call's q̃."""
        kp, kd, ki = self._rows_of_gains
        _computed_torque_integral(q, qd, ref, kp, kd, ki, self.integral, self._bound, self.dt,
                                  self.model, out)

    def log_state(self) -> dict[str, np.ndarray]:
        """∫q̃ dt of every arm (N, 4) [rad s, m s] (the live array: copy to keep)."""
        return {"integral": self.integral}


#: The report's anisotropic K_π (Sect. 6.1.3), in the order of scara_gym.params.DYNAMIC_PARAMETER_NAMES.
REPORT_K_PI = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.001, 1.0, 1.0, 0.001, 1.0, 1.0)
#: The default K_π: the report's, except I_l4 = 1 (with 0.001 the wrist's tiny b44 makes the discrete 1 kHz
#: adaptation loop diverge). Only the entries of the adapted parameters act.
DEFAULT_K_PI = REPORT_K_PI[:11] + (1.0,) + REPORT_K_PI[12:]
#: The parameters the report adapts: those the payload changes (m_l3, I_l4); the other twelve are "good".
PAYLOAD_PARAMETERS: tuple[str, ...] = ("m_l3", "I_l4")


def adapted_indices(adapted: tuple[str, ...] | str) -> np.ndarray:
    """Sorted indices into π of the names ``adapted`` ("all": the 14; one name; or a sequence of names).

    ValueError naming the unknown names and listing the valid ones.
    """
    if isinstance(adapted, str):
        names = DYNAMIC_PARAMETER_NAMES if adapted == "all" else (adapted,)
    else:
        names = tuple(adapted) if isinstance(adapted, Sequence) else (adapted,)
    unknown = [n for n in names if n not in DYNAMIC_PARAMETER_NAMES]
    if unknown:
        raise ValueError(f"adapted: unknown parameter name(s) {', '.join(map(repr, unknown))}; give \"all\" or "
                         f"names among {', '.join(DYNAMIC_PARAMETER_NAMES)}")
    return np.array(sorted({DYNAMIC_PARAMETER_NAMES.index(n) for n in names}), dtype=np.int64)


@dataclass
class Adaptive(Controller):
    """Slotine–Li adaptive control (Sect. 6.1.3) with the 14-parameter regressor Y.

    u = Y(q, q̇, q̇_r, q̈_r) π̂ + K_D σ, σ = q̃̇ + Λ q̃, q̇_r = q̇_d + Λ q̃, q̈_r = q̈_d + Λ q̃̇, π̂(0) = π of the nominal
    model. Only the parameters s named in ``adapted`` (default the payload's m_l3 and I_l4) adapt,
    π̂̇_s = K_π,s⁻¹ Y_sᵀ σ (forward Euler at the call period); the other entries of π̂ keep their nominal value, bit
    for bit.

    The selection is the report's intent ("it doesn't make sense to adapt all the other good parameters") stated
    exactly rather than through K_π: the report's small entries (0.001 on m_l3 and I_l4) make the payload adapt
    1000× faster, but no finite K_π holds the twelve others still, and its unit entries make them diverge at 1 kHz
    (their columns of Y carry k_r², up to 9.9e4). ``adapted="all", k_pi=REPORT_K_PI`` is the literal law.
    K_D departs from the report's 1500 on θ1, θ2 and θ4 (a decision, docs/baselines.md): the largest gains of a
    coarse grid for which the linearised sampled 1 kHz loop (K_D σ + B̂Λq̃̇, applied up to 2 ms late) stays stable
    over the whole workspace and payloads of 0–5 kg (:mod:`scara_baselines.loop_margin`); not 3 ms at 0 kg. With
    1500 the loop is unstable without any delay at 0 kg wherever |θ2| < 1.18 rad: it chatters at the torque limit.

    Assumes: the dynamics linear in the 14 parameters of Y (the rigid model's), only those in ``adapted`` unknown, a
    rigid robot with viscous friction only — no Coulomb friction, elastic joint, torque lag, gain error, cogging or
    delay (a drive's; scara_gym.drive) — and that the state it is given is the joints' true one.
    """

    name = "adaptive"
    lam: tuple = (80.0, 50.0, 80.0, 50.0)
    kd: tuple = (150.0, 150.0, 1500.0, 4.0)
    k_pi: tuple = DEFAULT_K_PI
    adapted: tuple[str, ...] | str = PAYLOAD_PARAMETERS

    def __post_init__(self) -> None:
        adapted_indices(self.adapted)  # an unknown name fails at construction

    def _allocate(self, n: int) -> None:
        self._lam, self._kd = diag4(self.lam, "lam"), diag4(self.kd, "kd")
        kpi = np.asarray(self.k_pi, dtype=float)
        if kpi.shape != (14,) or not (kpi > 0).all():
            raise ValueError(f"k_pi must hold 14 positive numbers, got {self.k_pi!r}")
        self._adapted = adapted_indices(self.adapted)
        self._gain = self.dt / kpi[self._adapted]  # dt K_π,s⁻¹
        self.pi_hat = np.zeros((n, len(kpi)))
        self._y = np.zeros((4, len(kpi)))  # Y's scratch: its zero entries stay zero

    def _reset_arms(self, arms: np.ndarray) -> None:
        self.pi_hat[arms] = [dynamic_parameters(self._nominal(self.tasks[i])) for i in arms.tolist()]

    def law(self, q, qd, ref, out) -> None:
        _adaptive(q, qd, ref, self._lam, self._kd, self.pi_hat, self._adapted, self._gain,
                  dynamics.geometry(self.params), self._y, out)

    def log_state(self) -> dict[str, np.ndarray]:
        """π̂ of every arm (N, 14), in DYNAMIC_PARAMETER_NAMES order (the live array: copy to keep)."""
        return {"pi_hat": self.pi_hat}
