"""Exciting trajectories for identification: a finite Fourier series per joint (Swevers et al. 1997).

    q_j(t) = q0_j + Σ_{l=1..L} [A_jl sin(l ω_f t) + B_jl (cos(l ω_f t) − 1)],   ω_f = 2π f_base

Periodic with the period 1/f_base, so that periods can be averaged and the band is the harmonics' (l f_base). It starts
at rest at q0 (q(0) = q0 by construction, q̇(0) = q̈(0) = 0 by the choice of the first harmonic's coefficients:
A_j1 = −Σ_{l≥2} l A_jl, B_j1 = −Σ_{l≥2} l² B_jl), so a robot standing at q0 follows it from its first step.
The free coefficients (l ≥ 2) are chosen to minimise the condition number of the stacked, column-equilibrated
base regressor over one period, within the joint range (less a margin), the velocity and acceleration limits and a
share of the effort limits (the torque the nominal model needs): :func:`design`. The condition number is blind to
the amplitude (a column's scale cancels), and on real drives a weak excitation leaves the inertial terms under the
friction; so the cost adds −log σ_min of the regressor in relative units (each column times its parameter's
nominal magnitude: the torque a 100 % change of the weakest combination makes), which drives the motion to its
limits (a decision: Swevers et al. combine the condition number with the limits the same way).

Stored designs: SLSQP's path follows the rounding of the BLAS kernels its cost runs on (OpenBLAS picks them per CPU),
and a different path ends at another excitation, so the same arguments designed on two machines give two
identified models. The designs the shipped identifications used are kept as data (``designs.json`` beside this
module, keyed by :func:`design_key`; written by ``tools/store_excitations.py``): :func:`design` returns a stored
design for its arguments and designs only the others (docs/identification.md).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import optimize

from scara_gym import dynamics
from scara_gym.params import ScaraParams
from scara_gym.validation import is_seed, positive, vec

#: Default acceleration limits [rad/s², rad/s², m/s², rad/s²] (assumed: a few times what the report's path asks).
ACCELERATION_LIMITS = (15.0, 20.0, 4.0, 40.0)


@dataclass(frozen=True)
class Limits:
    """What an excitation may ask of the robot: q within [lower + margin, upper − margin], |q̇| ≤ ``velocity`` ×
    the velocity limits, |q̈| ≤ ``acceleration`` [rad/s², m/s²], |τ| of the nominal model ≤ ``effort`` × the effort
    limits."""

    margin: tuple[float, float, float, float] = (0.1, 0.1, 0.03, 0.2)  #: [rad, rad, m, rad]
    velocity: float = 0.5  #: share of ScaraParams.velocity_limits
    acceleration: tuple[float, float, float, float] = ACCELERATION_LIMITS
    effort: float = 0.5  #: share of ScaraParams.effort_limits

    def __post_init__(self) -> None:
        if (vec(self.margin, "margin") < 0).any():
            raise ValueError(f"margin must be non-negative, got {self.margin!r}")
        if (vec(self.acceleration, "acceleration") <= 0).any():
            raise ValueError(f"acceleration must be positive, got {self.acceleration!r}")
        for name in ("velocity", "effort"):
            value = positive(getattr(self, name), name)
            if value > 1.0:
                raise ValueError(f"{name} is a share of the robot's limit: in (0, 1], got {value}")


@dataclass(frozen=True)
class Excitation:
    """A periodic Fourier excitation (module docstring): start q0 (4,), base frequency [Hz], coefficients A, B (4, L)
    [rad, m], and how many periods it runs."""

    q0: np.ndarray
    base_frequency: float
    a: np.ndarray
    b: np.ndarray
    periods: int = 1

    @property
    def period(self) -> float:
        """One period [s]."""
        return 1.0 / self.base_frequency

    @property
    def duration(self) -> float:
        """The whole excitation [s]: ``periods`` periods (the robot time it uses)."""
        return self.periods * self.period

    @property
    def harmonics(self) -> int:
        return self.a.shape[1]

    def with_periods(self, periods: int) -> Excitation:
        """The same motion over ``periods`` periods."""
        return Excitation(self.q0, self.base_frequency, self.a, self.b, _count(periods, "periods"))

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q̇, q̈ at the times ``t`` (n,) [s]: three (n, 4) arrays."""
        return series(basis(t, self.base_frequency, self.harmonics), self.q0, self.a, self.b)

    def to_dict(self) -> dict:
        return {"q0": self.q0.tolist(), "base_frequency": self.base_frequency, "a": self.a.tolist(),
                "b": self.b.tolist(), "periods": self.periods}


Basis = tuple[np.ndarray, np.ndarray, np.ndarray]  #: sin(lω_f t), cos(lω_f t) (n, L) and lω_f (L,)


def basis(t: np.ndarray, base_frequency: float, harmonics: int) -> Basis:
    """The harmonics at the times ``t`` (n,) [s], for :func:`series`."""
    t = np.asarray(t, dtype=float).reshape(-1)
    w = 2.0 * math.pi * base_frequency * np.arange(1, harmonics + 1)
    return np.sin(np.outer(t, w)), np.cos(np.outer(t, w)), w


def series(harm: Basis, q0: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, q̇, q̈ (n, 4) of the series (module docstring) with coefficients A, B (4, L) on a :func:`basis`."""
    s, c, w = harm
    return (q0 + s @ a.T + (c - 1.0) @ b.T, (c * w) @ a.T - (s * w) @ b.T,
            -(s * w**2) @ a.T - (c * w**2) @ b.T)


def coefficients(free: np.ndarray, harmonics: int) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) (4, L) from the free coefficients of the harmonics l ≥ 2 (a flat array of 2·4·(L − 1)): the first
    harmonic's make q̇(0) = q̈(0) = 0."""
    rest = np.asarray(free, dtype=float).reshape(2, 4, harmonics - 1)
    orders = np.arange(2, harmonics + 1, dtype=float)
    a = np.concatenate([-(rest[0] @ orders)[:, None], rest[0]], axis=1)
    b = np.concatenate([-(rest[1] @ orders**2)[:, None], rest[1]], axis=1)
    return a, b


def joint_violations(exc: Excitation, params: ScaraParams, limits: Limits, samples: int = 400,
                     harm: Basis | None = None) -> dict[str, np.ndarray]:
    """How far each joint (4,) goes beyond each limit over one period (≤ 0: within), relative to the limit:
    {"position", "velocity", "acceleration", "effort"}; at ``samples`` points of a period, or on ``harm``."""
    if harm is None:
        harm = basis(np.linspace(0.0, exc.period, samples, endpoint=False), exc.base_frequency, exc.harmonics)
    q, qd, qdd = series(harm, exc.q0, exc.a, exc.b)
    lo = np.array(params.joint_lower) + np.array(limits.margin)
    hi = np.array(params.joint_upper) - np.array(limits.margin)
    span = np.maximum(hi - lo, 1e-9)
    tau = dynamics.inverse_dynamics_rows(q, qd, qdd, np.broadcast_to(dynamics.constants(params), (len(q), 14)))
    return {"position": np.max(np.maximum(lo - q, q - hi) / span, axis=0),
            "velocity": np.max(np.abs(qd) / (limits.velocity * np.array(params.velocity_limits)), axis=0) - 1.0,
            "acceleration": np.max(np.abs(qdd) / np.array(limits.acceleration), axis=0) - 1.0,
            "effort": np.max(np.abs(tau) / (limits.effort * params.effort), axis=0) - 1.0}


def violations(exc: Excitation, params: ScaraParams, limits: Limits, samples: int = 400,
               harm: Basis | None = None) -> dict[str, float]:
    """The worst joint's :func:`joint_violations` per limit."""
    return {k: float(v.max()) for k, v in joint_violations(exc, params, limits, samples, harm).items()}


def check(exc: Excitation, params: ScaraParams, limits: Limits) -> None:
    """ValueError naming the first limit the excitation breaks (and by how much), else nothing."""
    if not np.allclose(exc.at(np.zeros(1))[0][0], exc.q0, atol=1e-12, rtol=0.0):
        raise ValueError("excitation does not start at its q0")
    for name, excess in violations(exc, params, limits).items():
        if excess > 1e-9:
            raise ValueError(f"excitation is outside the {name} limit by {100 * excess:.1f} % of it "
                             f"(Limits.{'margin' if name == 'position' else name})")


def design(params: ScaraParams, q0: np.ndarray, seed: int = 0, base_frequency: float = 0.1, harmonics: int = 5,
           limits: Limits | None = None, periods: int = 1, samples: int = 100, starts: int = 2,
           iterations: int = 100, stored: bool = True) -> Excitation:
    """The excitation from ``q0`` [rad, m] that minimises the condition number of the base regressor (module
    docstring): ``starts`` seeded random starts, each scaled into the limits, refined by SLSQP with the limits as
    constraints over ``samples`` points of a period. Reproducible: the same arguments give the same bits on one
    machine; a stored design of these arguments is returned instead unless ``stored`` is False (module docstring)."""
    from scara_baselines.identification.estimate import SCALE_FLOOR
    from scara_baselines.identification.regressor import base_columns, condition_number, rows, truth

    limits = limits or Limits()
    q0 = vec(q0, "q0")
    base_frequency = positive(base_frequency, "base_frequency")
    harmonics, iterations = _count(harmonics, "harmonics"), _count(iterations, "iterations")
    periods = _count(periods, "periods")
    if not isinstance(limits, Limits):
        raise ValueError(f"limits must be an excitation.Limits, got {type(limits).__name__}")
    lo, hi = np.array(params.joint_lower) + limits.margin, np.array(params.joint_upper) - limits.margin
    if ((q0 < lo) | (q0 > hi)).any():
        raise ValueError(f"q0 {q0.tolist()} must lie within the joint range less the margin, [{lo.tolist()}, "
                         f"{hi.tolist()}]")
    kept = _stored().get(design_key(params, q0, seed, base_frequency, harmonics, limits, samples, starts,
                                    iterations)) if stored and is_seed(seed) else None
    if kept is not None:
        return Excitation(q0, base_frequency, *kept).with_periods(periods)
    rng = np.random.default_rng(seed)
    base = base_columns(params)
    scale = np.maximum(np.abs(truth(params)), SCALE_FLOOR)[base]
    harm = basis(np.linspace(0.0, 1.0 / base_frequency, samples, endpoint=False), base_frequency, harmonics)

    def make(x: np.ndarray) -> Excitation:
        return Excitation(q0, base_frequency, *coefficients(x, harmonics))

    def cost(x: np.ndarray) -> float:
        q, qd, qdd = series(harm, q0, *coefficients(x, harmonics))
        y = rows(q, qd, qd, qdd, params)[:, base]
        relative = y * scale / math.sqrt(len(y))
        weakest = float(np.sqrt(max(np.linalg.eigvalsh(relative.T @ relative)[0], 1e-300)))
        cost = math.log(condition_number(y)) - math.log(weakest)
        return cost if math.isfinite(cost) else 1e3

    def limit(x: np.ndarray) -> np.ndarray:
        return -np.concatenate(list(joint_violations(make(x), params, limits, harm=harm).values()))

    def feasible(x: np.ndarray) -> np.ndarray:
        """x shrunk towards q0 until the limits hold on 4× the design's samples (between its points too)."""
        for _ in range(400):  # 0.95⁴⁰⁰ ≈ 1e-9: at rest, which holds (checked below)
            if max(violations(make(x), params, limits, 4 * samples).values()) <= 0.0:
                return x
            x = 0.95 * x
        return np.zeros_like(x)

    at_rest = joint_violations(make(np.zeros(2 * 4 * (harmonics - 1))), params, limits, 8)
    for name, excess in at_rest.items():
        if (excess > 0.0).any():
            raise ValueError(f"the robot at rest at q0 already breaks the {name} limit (joint "
                             f"{int(np.argmax(excess)) + 1}): Limits.{'margin' if name == 'position' else name}")

    best: tuple[float, np.ndarray] | None = None
    n = 2 * 4 * (harmonics - 1)
    for _ in range(_count(starts, "starts")):  # (a start at rest stays at rest: the design then fails below)
        x = rng.normal(size=n) / np.tile(np.arange(2, harmonics + 1), 8) ** 2 * 0.1
        res = optimize.minimize(cost, feasible(x), method="SLSQP", constraints=[{"type": "ineq", "fun": limit}],
                                options={"maxiter": iterations, "ftol": 1e-6})
        cand = feasible(res.x)
        c = cost(cand)
        if best is None or c < best[0]:
            best = (c, cand)
    assert best is not None
    if not np.any(best[1]):
        raise ValueError("no excitation within the limits moves the robot (every start shrank to rest): widen Limits")
    return make(best[1]).with_periods(periods)


STORE = Path(__file__).with_name("designs.json")  #: the stored designs (module docstring)


def design_key(params: ScaraParams, q0: np.ndarray, seed: int, base_frequency: float, harmonics: int, limits: Limits,
               samples: int, starts: int, iterations: int) -> str:
    """SHA-256 of every argument a design depends on (the periods are not one: they repeat the motion), each number
    exactly (``repr`` of its float)."""
    fields = {"params": dataclasses.asdict(params), "q0": [float(x) for x in q0], "seed": int(seed),
              "base_frequency": float(base_frequency), "harmonics": int(harmonics),
              "limits": dataclasses.asdict(limits), "samples": int(samples), "starts": int(starts),
              "iterations": int(iterations)}
    return hashlib.sha256(json.dumps(fields, sort_keys=True, default=float).encode()).hexdigest()


@functools.cache
def _stored() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """key → (A, B) of the stored designs (none if the file is absent)."""
    if not STORE.is_file():
        return {}
    data = json.loads(STORE.read_text())
    return {key: (np.array(d["a"], dtype=float), np.array(d["b"], dtype=float)) for key, d in data["designs"].items()}


#: Bounds of the whole-number arguments: harmonics (the design samples 100 points a period), periods (robot time),
#: starts and iterations of the design.
COUNTS = {"harmonics": (2, 20), "periods": (1, 100), "starts": (1, 100), "iterations": (1, 10_000)}


def _count(value: object, name: str) -> int:
    least, most = COUNTS[name]
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not least <= value <= most:
        raise ValueError(f"{name} must be a whole number in [{least}, {most}], got {value!r}")
    return int(value)
