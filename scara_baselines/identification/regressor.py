"""The identification model, linear in its parameters: τ = Y(q, q̇, q̇⁺, q̈) θ.

θ (:data:`PARAMETER_NAMES`, 22) = the report's 14 dynamic parameters π (:func:`scara_gym.dynamics.regressor`, same
order), a Coulomb friction F_c,j and a torque offset o_j per joint: τ_j += F_c,j sgn(q̇⁺_j) + o_j [N m, N].

The viscous columns are evaluated at q̇⁺, the velocity at the end of the step: MuJoCo's implicit(fast) integrator
solves (B + dt F_v) (q̇_{k+1} − q̇_k)/dt = τ_k − C q̇_k − g − F_v q̇_k, that is B q̈_k + C q̇_k + g + F_v q̇_{k+1} = τ_k,
and q_{k+1} = q_k + dt q̇_{k+1}; with q̇_k = (q_k − q_{k−1})/dt, q̇⁺ = q̇_{k+1} and q̈_k = (q̇_{k+1} − q̇_k)/dt from
measured positions the relation is exact on the ideal drive (to rounding).

Base parameters (:func:`base`): the columns that are linear combinations of others (here m_l1 l1², I_l1 and
k_r1² I_m1 all multiply q̈_1 alone) are found by QR with column pivoting of Y over random states (Gautier 1990) and
folded into the kept ones: Y θ = Y_K (θ_K + β θ_D).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scara_gym import dynamics
from scara_gym.params import DYNAMIC_PARAMETER_NAMES, ScaraParams, dynamic_parameters

COULOMB_NAMES = ("Fc_1", "Fc_2", "Fc_3", "Fc_4")  #: Coulomb friction per joint [N m, N m, N, N m]
OFFSET_NAMES = ("o_1", "o_2", "o_3", "o_4")  #: torque offset per joint [N m, N m, N, N m]
PARAMETER_NAMES = DYNAMIC_PARAMETER_NAMES + COULOMB_NAMES + OFFSET_NAMES
N_PARAMETERS = len(PARAMETER_NAMES)
VISCOUS_COLUMNS = tuple(DYNAMIC_PARAMETER_NAMES.index(f"F_m{j}") for j in range(1, 5))
COULOMB = len(DYNAMIC_PARAMETER_NAMES)  #: first Coulomb column
OFFSET = COULOMB + 4  #: first offset column
#: QR's threshold on |R_ii| / |R_00| of the column-equilibrated regressor: below it a column depends on the others
RANK_TOLERANCE = 1e-9


def rows(q: np.ndarray, qd: np.ndarray, qd_plus: np.ndarray, qdd: np.ndarray, params: ScaraParams) -> np.ndarray:
    """Y stacked over n samples, (4n, 22): rows 4k..4k+3 are sample k's joints; q, q̇, q̇⁺, q̈ (n, 4)."""
    n = len(q)
    y = np.zeros((n, 4, N_PARAMETERS))
    y[:, :, :COULOMB] = dynamics.regressor_rows(q, qd, qd, qdd, params)
    gears_sq = np.array(params.gear_ratios) ** 2
    joints = np.arange(4)
    y[:, joints, np.array(VISCOUS_COLUMNS)] = gears_sq * qd_plus
    y[:, joints, COULOMB + joints] = np.sign(qd_plus)
    y[:, joints, OFFSET + joints] = 1.0
    return y.reshape(4 * n, N_PARAMETERS)


def truth(params: ScaraParams, coulomb=(0.0, 0.0, 0.0, 0.0), offset=(0.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    """θ of a robot (22,): its π, then F_c and the offsets."""
    return np.concatenate([dynamic_parameters(params), np.asarray(coulomb, float), np.asarray(offset, float)])


def equilibrated(y: np.ndarray) -> np.ndarray:
    """Y with every column scaled to unit norm (a zero column stays zero)."""
    norms = np.linalg.norm(y, axis=0)
    return y / np.where(norms > 0, norms, 1.0)


def condition_number(y: np.ndarray) -> float:
    """The 2-norm condition number of the column-equilibrated Y (invariant to the parameters' units), from the
    eigenvalues of its Gram matrix (a k × k problem however many rows Y has)."""
    ye = equilibrated(y)
    ev = np.linalg.eigvalsh(ye.T @ ye)
    return float(np.sqrt(ev[-1] / ev[0])) if ev[0] > 0 else float("inf")


@dataclass(frozen=True)
class BaseParameters:
    """Which parameters are identifiable: θ_base = θ_K + β θ_D, ``kept`` K and ``dropped`` D index θ."""

    kept: np.ndarray  #: (r,) indices of the kept columns, ascending
    dropped: np.ndarray  #: (d,) the others
    beta: np.ndarray  #: (r, d)

    @property
    def rank(self) -> int:
        return len(self.kept)

    def of(self, theta: np.ndarray) -> np.ndarray:
        """θ_base (r,) of a full θ (22,)."""
        theta = np.asarray(theta, dtype=float)
        return theta[self.kept] + self.beta @ theta[self.dropped]

    def projection(self) -> np.ndarray:
        """P (r, 22) with θ_base = P θ."""
        p = np.zeros((self.rank, N_PARAMETERS))
        p[np.arange(self.rank), self.kept] = 1.0
        p[:, self.dropped] = self.beta
        return p

    def names(self) -> list[str]:
        """Each base parameter as its combination, e.g. ``m_l1 + 16·I_l1 + 4e+04·I_m1 − 0.4077·o_3``."""
        out = []
        for i, k in enumerate(self.kept.tolist()):
            terms = [f"{'−' if c < 0 else '+'} {abs(c):.4g}·{PARAMETER_NAMES[d]}" for c, d in
                     zip(self.beta[i].tolist(), self.dropped.tolist(), strict=True) if c != 0.0]
            out.append(" ".join([PARAMETER_NAMES[k], *terms]))
        return out

    def unidentifiable(self) -> list[str]:
        """The parameters that are not identifiable on their own (folded into a kept one)."""
        return [PARAMETER_NAMES[d] for d in self.dropped.tolist()]


def decompose(y: np.ndarray, tolerance: float = RANK_TOLERANCE) -> BaseParameters:
    """The base parameters of the regressor ``y`` (m, 22) by QR with column pivoting of its equilibrated columns."""
    from scipy import linalg

    ye = equilibrated(y)
    _, r, perm = linalg.qr(ye, mode="economic", pivoting=True)
    diag = np.abs(np.diag(r))
    rank = int(np.sum(diag > tolerance * diag[0])) if diag.size and diag[0] > 0 else 0
    kept, dropped = np.sort(perm[:rank]), np.sort(perm[rank:])
    beta = np.linalg.lstsq(y[:, kept], y[:, dropped], rcond=None)[0] if len(dropped) else np.zeros((rank, 0))
    beta[np.abs(beta) < 1e-12 * max(1.0, float(np.abs(beta).max(initial=0.0)))] = 0.0
    return BaseParameters(kept, dropped, beta)


_BASE: dict[ScaraParams, BaseParameters] = {}


def base(params: ScaraParams, samples: int = 64) -> BaseParameters:
    """The structural base parameters of the robot ``params``: :func:`decompose` over random states in its joint
    box (a fixed seed: the same answer every call; cached per robot)."""
    hit = _BASE.get(params)
    if hit is None:
        rng = np.random.default_rng(20260420)
        q = rng.uniform(params.lower, params.upper, size=(samples, 4))
        qd, qd_plus, qdd = (rng.normal(size=(samples, 4)) for _ in range(3))
        hit = _BASE[params] = decompose(rows(q, qd, qd_plus, qdd, params))
    return hit


def base_columns(params: ScaraParams) -> np.ndarray:
    """The kept columns of :func:`base`."""
    return base(params).kept
