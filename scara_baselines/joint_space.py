"""Joint-space motion control (report Sect. 6.1): PD + gravity, inverse dynamics, robust and adaptive control.

All track the joint reference (q_d, q̇_d, q̈_d) of the 2nd-order CLIK (as in the report) with the *nominal* model
of the task (``task.params``: by default without the payload). q̃ = q_d − q throughout.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from scara_baselines.controller import Controller, diag4
from scara_gym import dynamics
from scara_gym.params import DYNAMIC_PARAMETER_NAMES, dynamic_parameters


def _tracking(ctrl: Controller, t: np.ndarray, q: np.ndarray, qd: np.ndarray):
    """(q_d, q̇_d, q̈_d, q̃, q̃̇) of the arms at times t: the joint reference and the errors (N, 4) each."""
    rows = ctrl._rows(t)
    qr, vr, ar = rows[:, 0:4], rows[:, 4:8], rows[:, 8:12]
    return qr, vr, ar, qr - q, vr - qd


def _floats(value, name: str) -> tuple[float, float, float, float]:
    """A gain of one number or four as four Python floats (so that the per-arm law stays in plain floats)."""
    return tuple(diag4(value, name).tolist())  # type: ignore[return-value]


@dataclass
class PDGravity(Controller):
    """Decentralised PD with gravity compensation: τ = K_P q̃ + K_D q̃̇ + ĝ(q) (not in the report; the usual yardstick).

    Default gains: each joint a critically damped loop of bandwidth ``omega`` on the nominal b̂_ii at the start:
    K_P,i = b̂_ii ω², K_D,i = 2 b̂_ii ω.
    """

    name = "pd_gravity"
    omega: float = 30.0  #: rad/s
    kp: tuple | None = None
    kd: tuple | None = None

    def _allocate(self, n: int) -> None:
        self._kp, self._kd = np.zeros((n, 4)), np.zeros((n, 4))

    def _reset_arms(self, arms: np.ndarray) -> None:
        start = np.stack([self._rows.tables[i][0, :4] for i in arms.tolist()])
        b = dynamics.inertia_diagonal_rows(start, dynamics.arm_constants([self.tasks[i].params for i in arms]))
        self._kp[arms] = diag4(self.kp, "kp") if self.kp is not None else b * self.omega**2
        self._kd[arms] = diag4(self.kd, "kd") if self.kd is not None else 2.0 * b * self.omega

    def law(self, arm, q, qd, ref, xp):
        kp, kd, k = self._per_arm(self._kp, arm), self._per_arm(self._kd, arm), self._model(arm)
        tau = [kp[j] * (ref[j] - q[j]) + kd[j] * (ref[4 + j] - qd[j]) for j in range(4)]
        tau[2] = tau[2] + -(k.m3 * k.g0)  # ĝ3 = −m̂_l3 g0
        return tau


@dataclass
class InverseDynamics(Controller):
    """Computed torque (Sect. 6.1.1): u = B̂(q) y + n̂(q, q̇), y = q̈_d + K_D q̃̇ + K_P q̃ (nominal B̂, n̂).

    The report gives no gains of its own for this law; the defaults are those of its robust controller.
    """

    name = "inverse_dynamics"
    kp: tuple = (1250.0, 1250.0, 2000.0, 1250.0)
    kd: tuple = (100.0, 100.0, 250.0, 100.0)

    def _allocate(self, n: int) -> None:
        self._kp, self._kd = _floats(self.kp, "kp"), _floats(self.kd, "kd")

    def law(self, arm, q, qd, ref, xp):
        kp, kd = self._kp, self._kd
        y = [ref[8 + j] + kd[j] * (ref[4 + j] - qd[j]) + kp[j] * (ref[j] - q[j]) for j in range(4)]
        return dynamics.inverse_dynamics_terms(q[1], qd, y, self._model(arm), xp.sin, xp.cos)


@dataclass
class Robust(Controller):
    """Unit-vector robust control with a boundary layer (Sect. 6.1.2).

    u = B̂ y + n̂ with B̂ = diag B(q) and n̂ = F_v q̇ + g(q) (no C q̇), y = q̈_d + K_D q̃̇ + K_P q̃ + w,
    z = Dᵀ Q ξ (ξ = [q̃; q̃̇], D = [0; I]), w = ρ z/‖z‖ if ‖z‖ ≥ ε else ρ z/ε.
    """

    name = "robust"
    kp: tuple = (1250.0, 1250.0, 2000.0, 1250.0)
    kd: tuple = (100.0, 100.0, 250.0, 100.0)
    q_diag: tuple = (100.0, 100.0, 100.0, 100.0, 0.1, 0.1, 0.1, 0.1)  #: diagonal of Q (8×8)
    rho: float = 10.0
    eps: float = 0.01

    def _allocate(self, n: int) -> None:
        self._kp, self._kd = _floats(self.kp, "kp"), _floats(self.kd, "kd")
        qd = np.asarray(self.q_diag, dtype=float)
        if qd.shape != (8,) or (qd < 0).any():
            raise ValueError(f"q_diag must hold the 8 non-negative diagonal entries of Q, got {self.q_diag!r}")
        if not (self.rho >= 0 and self.eps > 0):
            raise ValueError(f"rho must be >= 0 and eps > 0, got rho={self.rho}, eps={self.eps}")
        # with a diagonal Q, z = Dᵀ Q ξ keeps only the velocity block: z = Q₂₂ q̃̇
        self._qz = tuple(qd[4:].tolist())

    def law(self, arm, q, qd, ref, xp):
        kp, kd, qz, k = self._kp, self._kd, self._qz, self._model(arm)
        ev = [ref[4 + j] - qd[j] for j in range(4)]
        z = [qz[j] * ev[j] for j in range(4)]
        nz = xp.sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2] + z[3] * z[3])
        gain = self.rho / xp.where(nz >= self.eps, nz, self.eps)
        b = dynamics.inertia_diagonal_terms(xp.cos(q[1]), k)
        tau = [b[j] * (ref[8 + j] + kd[j] * ev[j] + kp[j] * (ref[j] - q[j]) + gain * z[j]) + k.visc[j] * qd[j]
               for j in range(4)]
        tau[2] = tau[2] + -(k.m3 * k.g0)
        return tau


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
    K_D,44 departs from the report's 1500: the wrist's b44 ≈ 0.01 kg m², and a discrete 1 kHz loop needs
    K_D,ii·dt/b_ii < 2 to be stable; 5 N m s/rad gives 0.4–0.5.
    """

    name = "adaptive"
    lam: tuple = (80.0, 50.0, 80.0, 50.0)
    kd: tuple = (1500.0, 1500.0, 1500.0, 5.0)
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

    def _reset_arms(self, arms: np.ndarray) -> None:
        self.pi_hat[arms] = [dynamic_parameters(self.tasks[i].params) for i in arms.tolist()]

    def torque(self, t, q, qd):
        _, vr, ar, e, ev = _tracking(self, t, q, qd)
        lam = self._lam
        sigma = ev + lam * e
        Y = dynamics.regressor_rows(q, qd, vr + lam * e, ar + lam * ev, self.params)
        tau = np.einsum("nij,nj->ni", Y, self.pi_hat) + self._kd * sigma
        s = self._adapted
        if len(s):
            self.pi_hat[:, s] += self._gain * np.einsum("nij,ni->nj", Y[:, :, s], sigma)
        return tau

    def log_state(self) -> dict[str, np.ndarray]:
        """π̂ of every arm (N, 14), in DYNAMIC_PARAMETER_NAMES order (the live array: copy to keep)."""
        return {"pi_hat": self.pi_hat}
