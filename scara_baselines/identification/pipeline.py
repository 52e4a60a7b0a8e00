"""The identification pipeline: design → run → estimate → validate on held-out motion → the identified model."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from scara_baselines.datasheet import Datasheet, bandwidths
from scara_baselines.identification import data, estimate, regressor
from scara_baselines.identification.excitation import Excitation, Limits, design
from scara_baselines.identification.model import IdentifiedModel
from scara_gym.params import ScaraParams

DEFAULT_CUTOFF = 10.0  #: [Hz] of the zero-phase low-pass: 20× the excitation's top harmonic (0.5 Hz)
#: The held-out excitation's design seed is the identification's plus this (another motion, the same limits).
HELD_OUT_SEED = 1000


@dataclass
class Identification:
    """What :func:`identify` found: the excitation, the fit, the held-out errors, the model and the robot time."""

    excitation: Excitation
    estimate: estimate.Estimate
    held_out_error: np.ndarray  #: (4,) relative torque prediction error per joint on the held-out run
    fit_error: np.ndarray  #: (4,) the same on the identification data
    model: IdentifiedModel
    robot_seconds: float  #: of the identification run and the held-out run
    meta: dict[str, Any] = field(default_factory=dict)
    #: the held-out run's torques: commanded and predicted (n, 4) [N m, N m, N, N m] (the figure's)
    held_out_torques: tuple[np.ndarray, np.ndarray] | None = None

    def report(self, truth: np.ndarray | None = None) -> dict[str, Any]:
        """A JSON-ready account: parameters, condition number, residuals, held-out errors, robot time."""
        est = self.estimate
        return {"base_parameters": est.summary(truth), "unidentifiable": est.basis.unidentifiable(),
                "condition_number": est.condition, "samples": est.samples,
                "residual_std": est.sigma.tolist(), "fit_error": self.fit_error.tolist(),
                "held_out_error": self.held_out_error.tolist(), "robot_seconds": self.robot_seconds,
                "model": self.model.to_dict(), "excitation": self.excitation.to_dict(), **self.meta}


def start(env_kwargs: dict[str, Any] | None, seed: int) -> tuple[np.ndarray, ScaraParams]:
    """The env's robot at reset (its q0 (4,)) and its nominal model (what the controllers are told)."""
    env: Any = gym.make("Scara-Track-v0", **dict(env_kwargs or {})).unwrapped
    _, info = env.reset(seed=seed)
    q0, nominal = info["q_true"].copy(), env.task.params
    env.close()
    return q0, nominal


def identify(env_kwargs: dict[str, Any] | None = None, seed: int = 0, periods: int = 6, harmonics: int = 5,
             base_frequency: float = 0.1, cutoff: float | None = DEFAULT_CUTOFF, limits: Limits | None = None,
             decimate: int | None = None, starts: int = 2, iterations: int = 100,
             datasheet: Datasheet | None = None) -> Identification:
    """Identify the robot of ``Scara-Track-v0(**env_kwargs)`` (its drive and measurement noise included): a
    ``periods``-period excitation designed from the env's start (seed ``seed``), its run, the fit, and a held-out
    run of another excitation (one period) for validation. ``cutoff=None``: no filter (noise-free data)."""
    kwargs = dict(env_kwargs or {})
    _check(cutoff, decimate, datasheet, limits, periods, harmonics, starts, iterations)
    q0, nominal = start(kwargs, seed)
    exc, held = (design(nominal, q0, seed=s, base_frequency=base_frequency, harmonics=harmonics, limits=limits,
                        periods=p, starts=starts, iterations=iterations)
                 for s, p in ((seed, periods), (seed + HELD_OUT_SEED, 1)))
    # the PD loop's K_D = 2b̂ω against the rule's 3b̂ω of computed torque: ω_PD ≤ 1.5 ω_rule
    omega = np.minimum(data.TRACKING_OMEGA, 1.5 * bandwidths(datasheet or Datasheet(), nominal, data.TRACKING_OMEGA))
    run, check = (data.collect(e, kwargs, s, omega) for e, s in ((exc, seed), (held, seed + HELD_OUT_SEED)))
    samples, held_samples = data.states(run, cutoff, decimate), data.states(check, cutoff, decimate)
    est = estimate.fit(*samples, nominal)
    seconds = run.seconds + check.seconds
    model = IdentifiedModel.from_theta(est.theta, nominal, seconds)
    predicted = (regressor.rows(*held_samples[:4], nominal) @ est.theta).reshape(-1, 4)
    return Identification(exc, est, estimate.prediction_error(est.theta, *held_samples, nominal),
                          estimate.prediction_error(est.theta, *samples, nominal), model, seconds,
                          {"env": {k: repr(v) for k, v in kwargs.items()}, "seed": seed, "cutoff": cutoff,
                           "tracking_omega": omega.tolist()}, (held_samples[4], predicted))


def _check(cutoff, decimate, datasheet, limits, periods, harmonics, starts, iterations) -> None:
    """Every argument of :func:`identify` that is not the env's, before any work (ValueError naming it)."""
    from scara_baselines.identification.excitation import _count
    from scara_gym.mjcf import PHYSICS_DT

    if cutoff is not None:
        data.lowpass(np.zeros((16, 1)), cutoff, PHYSICS_DT)  # (its check: within (0, Nyquist))
    if decimate is not None and (isinstance(decimate, bool) or not isinstance(decimate, int) or not
                                 1 <= decimate <= 1000):
        raise ValueError(f"decimate must be a whole number in [1, 1000], got {decimate!r}")
    if datasheet is not None and not isinstance(datasheet, Datasheet):
        raise ValueError(f"datasheet must be a scara_baselines.datasheet.Datasheet, got {type(datasheet).__name__}")
    if limits is not None and not isinstance(limits, Limits):
        raise ValueError(f"limits must be an excitation.Limits, got {type(limits).__name__}")
    for value, name in ((periods, "periods"), (harmonics, "harmonics"), (starts, "starts"),
                        (iterations, "iterations")):
        _count(value, name)


def true_theta(params: ScaraParams) -> np.ndarray:
    """θ (22,) of a robot without drive friction: its π, no Coulomb friction, no offsets (the ideal drive's)."""
    return regressor.truth(params)
