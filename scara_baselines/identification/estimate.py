"""Least-squares estimates of the identification model's parameters, and their validation on held-out motion.

- OLS on the base parameters (:mod:`~scara_baselines.identification.regressor`): θ̂ = argmin ‖Y_K θ − τ‖²;
- WLS: each joint's rows weighted by 1/σ̂_j², σ̂_j² its OLS residual variance (the maximum-likelihood estimate
  for independent torque noise per joint; Swevers et al., IEEE CSM 2007), with the covariance σ²(Y_Kᵀ W Y_K)⁻¹
  and 95 % intervals (1.96 standard errors; valid when the residuals are white: hence the decimation of
  :func:`~scara_baselines.identification.data.states`);
- physically consistent: the full θ (22) within bounds — masses > 0, moments I_zz ≥ 0, rotor inertias, viscous
  and Coulomb friction ≥ 0 — fitting the same weighted data with the nominal (CAD) model as a prior
  (:func:`consistent`): it sets the split of the unidentifiable combinations, and holds near the CAD value a
  parameter whose column carries little of the excitation's energy next to what the rigid model cannot explain
  (on the worn drive, the wrist's inertia: without the prior it came out 40× too large, with friction ten times the
  wrist's inertial torque). For this robot the pseudo-inertia LMI of Wensing, Kim & Slotine (RA-L
  2017) reduces to these bounds: every axis is vertical, the centres of mass lie at the known l1, l2 and on the tip
  axis, and for any I_zz ≥ 0 there are I_xx, I_yy meeting the triangle inequalities; a bounded least squares
  (``scipy.optimize.lsq_linear``) is therefore the exact problem and no SDP solver is needed (a decision).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize

from scara_baselines.identification import regressor
from scara_baselines.identification.regressor import N_PARAMETERS, PARAMETER_NAMES, BaseParameters
from scara_gym.params import ScaraParams

#: Largest condition number of the equilibrated base regressor accepted for an estimate.
MAX_CONDITION = 1e8
#: Weight of the nominal (CAD) prior in :func:`consistent`, relative to the weighted data's mean column energy (each
#: parameter in units of its nominal magnitude): 1 %, a decision (docs/identification.md). A parameter whose column
#: carries far less than 1 % of the mean energy stays near its CAD value; the well-excited ones follow the data.
PRIOR_WEIGHT = 1e-2
#: Magnitudes below which a parameter's scale is this floor [SI] (the Coulomb and offset terms are nominally 0).
SCALE_FLOOR = np.array([1.0, 0.1, 1e-4, 1e-4, 1.0, 0.1, 1e-4, 1e-4, 1.0, 1e-4, 1e-4, 1e-3, 1e-5, 1e-4,
                        1.0, 1.0, 1.0, 0.1, 1.0, 1.0, 1.0, 0.1])


@dataclass(frozen=True)
class Estimate:
    """A fit: the base parameters' OLS and WLS estimates with the WLS covariance, the consistent full θ, and how
    good the data were."""

    basis: BaseParameters
    ols: np.ndarray  #: (r,)
    wls: np.ndarray  #: (r,)
    covariance: np.ndarray  #: (r, r) of the WLS estimate
    sigma: np.ndarray  #: (4,) residual std of each joint's torque [N m, N m, N, N m] (OLS)
    theta: np.ndarray  #: (22,) physically consistent full parameters
    condition: float  #: of the equilibrated base regressor
    samples: int

    @property
    def half_width(self) -> np.ndarray:
        """95 % confidence half-widths of the WLS base estimate (r,)."""
        return 1.96 * np.sqrt(np.diag(self.covariance))

    def summary(self, truth: np.ndarray | None = None) -> list[dict]:
        """One row per base parameter: name, OLS, WLS ± half-width, consistent (and the truth if given)."""
        consistent = self.basis.of(self.theta)
        true_base = None if truth is None else self.basis.of(truth)
        out = []
        for i, name in enumerate(self.basis.names()):
            row = {"parameter": name, "ols": float(self.ols[i]), "wls": float(self.wls[i]),
                   "ci95": float(self.half_width[i]), "consistent": float(consistent[i])}
            if true_base is not None:
                row["truth"] = float(true_base[i])
            out.append(row)
        return out


def fit(q: np.ndarray, qd: np.ndarray, qd_plus: np.ndarray, qdd: np.ndarray, tau: np.ndarray,
        params: ScaraParams, nominal: np.ndarray | None = None) -> Estimate:
    """Estimate θ from samples (n, 4) of q, q̇, q̇⁺, q̈ and τ (``params``: the robot's known geometry and gears;
    ``nominal`` θ (22,) the prior of the consistent split, default the nominal model's without friction)."""
    y = regressor.rows(q, qd, qd_plus, qdd, params)
    t = np.asarray(tau, dtype=float).reshape(-1)
    basis = regressor.base(params)
    yk = y[:, basis.kept]
    n_rows = len(t)
    if n_rows < 2 * basis.rank:
        raise ValueError(f"too short to identify the {basis.rank} base parameters: {len(q)} samples "
                         f"({n_rows} equations); give a longer excitation")
    cond = regressor.condition_number(yk)
    if not cond < MAX_CONDITION:
        weak = _weakest(yk, basis)
        raise ValueError(f"the regressor is singular on these data (condition number {cond:.3g} > "
                         f"{MAX_CONDITION:g}): {weak} is not excited")
    ols = np.linalg.lstsq(yk, t, rcond=None)[0]
    resid = (t - yk @ ols).reshape(-1, 4)
    dof = max(n_rows - basis.rank, 1)
    sigma = np.sqrt(np.sum(resid**2, axis=0) / (dof / 4.0))
    w = 1.0 / np.maximum(sigma, 1e-12 * max(float(np.abs(t).max(initial=0.0)), 1.0))
    ws = np.tile(w, len(q))
    wls, *_ = np.linalg.lstsq(yk * ws[:, None], t * ws, rcond=None)
    r_w = (t - yk @ wls) * ws
    s2 = float(r_w @ r_w) / dof
    info = (yk * ws[:, None]).T @ (yk * ws[:, None])
    covariance = s2 * np.linalg.inv(info)
    prior = regressor.truth(params.with_payload(0.0)) if nominal is None else np.asarray(nominal, dtype=float)
    theta = consistent(y * ws[:, None], t * ws, prior)
    return Estimate(basis, ols, wls, covariance, sigma, theta, cond, len(q))


def bounds() -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of the physically consistent θ (22,) (module docstring)."""
    lower = np.zeros(N_PARAMETERS)
    lower[[PARAMETER_NAMES.index(m) for m in ("m_l1", "m_l2", "m_l3")]] = 1e-3  # a moving body has mass
    lower[regressor.OFFSET:] = -np.inf
    return lower, np.full(N_PARAMETERS, np.inf)


def consistent(y: np.ndarray, t: np.ndarray, prior: np.ndarray) -> np.ndarray:
    """The full θ within :func:`bounds` minimising ‖Y θ − t‖² + λ‖D(θ − θ_prior)‖² (D: 1/scale of each
    parameter, λ = :data:`PRIOR_WEIGHT` × the data's mean column energy in those units): rows already weighted."""
    scale = np.maximum(np.abs(prior), SCALE_FLOOR)
    ys = y * scale  # in units of each parameter's scale
    lam = PRIOR_WEIGHT * float(np.sum(ys**2)) / N_PARAMETERS
    a = np.vstack([ys, np.sqrt(lam) * np.eye(N_PARAMETERS)])
    b = np.concatenate([t, np.sqrt(lam) * prior / scale])
    lower, upper = bounds()
    res = optimize.lsq_linear(a, b, bounds=(lower / scale, upper / scale), method="bvls", tol=1e-14)
    if res.status < 0 or not np.isfinite(res.x).all():
        raise ValueError(f"the physically consistent fit failed: {res.message}")
    return res.x * scale


def _weakest(yk: np.ndarray, basis: BaseParameters) -> str:
    """The base parameter(s) the smallest singular direction of the equilibrated regressor loads most."""
    _, _, vt = np.linalg.svd(regressor.equilibrated(yk), full_matrices=False)
    names = basis.names()
    order = np.argsort(-np.abs(vt[-1]))[:2]
    return " and ".join(repr(names[i]) for i in order.tolist())


def prediction_error(theta: np.ndarray, q: np.ndarray, qd: np.ndarray, qd_plus: np.ndarray, qdd: np.ndarray,
                     tau: np.ndarray, params: ScaraParams) -> np.ndarray:
    """Relative torque prediction error per joint, ‖τ_j − (Yθ)_j‖ / ‖τ_j‖ (4,), of a full θ (22,)."""
    pred = (regressor.rows(q, qd, qd_plus, qdd, params) @ np.asarray(theta, dtype=float)).reshape(-1, 4)
    tau = np.asarray(tau, dtype=float)
    return np.linalg.norm(tau - pred, axis=0) / np.maximum(np.linalg.norm(tau, axis=0), 1e-300)
