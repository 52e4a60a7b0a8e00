"""Identification data: the excitation run in the env, and the states the regressor needs from its positions.

:func:`collect` drives ``Scara-Track-v0`` along an :class:`~scara_baselines.identification.excitation.Excitation`
with a PD loop on the nominal model's feed-forward, at the 1 ms physics step, whatever drive and measurement noise
the env kwargs give; it logs what a controller has: the measured positions (``info["q"]``: on a drive the motor
encoders' reading, quantised and delayed) and the torque it commanded. :func:`states` turns the positions into
(q, q̇, q̇⁺, q̈) by the integrator's own differences (exact on the ideal drive), after an optional zero-phase
Butterworth low-pass (``scipy.signal.filtfilt``: no lag, squared magnitude) applied alike to the positions and the
torques, and decimation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from scara_baselines.filters import zero_phase
from scara_baselines.identification.excitation import Excitation
from scara_gym import dynamics
from scara_gym.mjcf import PHYSICS_DT

#: The excitation's tracking loop: ω [rad/s] of K_P = b̂ω², K_D = 2b̂ω per joint (b̂ = nominal B̂_ii(q0)); low
#: enough for the sampled motor-side loop of an elastic joint (issue 26's finding).
TRACKING_OMEGA = 10.0
FILTER_ORDER = 4  #: of the Butterworth low-pass (doubled by filtfilt's two passes)


@dataclass
class Record:
    """A run's log on the physics grid: measured positions q (n + 1, 4) at t = 0..n·dt, the torques commanded over
    each step τ (n, 4), and what was run."""

    q: np.ndarray
    tau: np.ndarray
    dt: float = PHYSICS_DT
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def seconds(self) -> float:
        """Robot time used [s]."""
        return len(self.tau) * self.dt


def collect(excitation: Excitation, env_kwargs: dict[str, Any] | None = None, seed: int = 0,
            omega: np.ndarray | float = TRACKING_OMEGA) -> Record:
    """Run ``excitation`` once in ``Scara-Track-v0(**env_kwargs)`` (its path ignored: the episode is made long and
    its error bounds wide) from the env's start, which must be the excitation's q0, under a PD loop of poles
    ``omega`` [rad/s] (one or per joint). RuntimeError if the episode ends early (the run left the env's limits)."""
    kwargs = dict(env_kwargs or {})
    for key in ("control_dt", "inner_controller", "window", "hold_time", "max_position_error",
                "max_orientation_error"):
        if key in kwargs:
            raise ValueError(f"env_kwargs: {key} is set by the identification run, not by the caller")
    env: Any = gym.make("Scara-Track-v0", control_dt=PHYSICS_DT, hold_time=excitation.duration + 1.0,
                   max_position_error=100.0, max_orientation_error=100.0, **kwargs).unwrapped
    _, info = env.reset(seed=seed)
    if not np.allclose(info["q_true"], excitation.q0, atol=1e-9, rtol=0.0):
        raise ValueError(f"the excitation starts at {excitation.q0.tolist()}, the env's robot at "
                         f"{info['q_true'].tolist()}: design it from the env's start")
    n = int(round(excitation.duration / PHYSICS_DT))
    q_d, qd_d, qdd_d = excitation.at(np.arange(n + 1) * PHYSICS_DT)
    nominal = env.task.params
    k = np.broadcast_to(dynamics.constants(nominal), (n + 1, dynamics.N_CONSTANTS))
    feed_forward = dynamics.inverse_dynamics_rows(q_d, qd_d, qdd_d, k)
    b = dynamics.inertia_diagonal_rows(excitation.q0[None], k[:1])[0]
    w = np.broadcast_to(np.asarray(omega, dtype=float), (4,))
    kp, kd = b * w**2, 2.0 * b * w
    effort = nominal.effort
    q, tau = np.empty((n + 1, 4)), np.empty((n, 4))
    q[0] = info["q"]
    qd_m = info["qd"]
    for i in range(n):
        u = feed_forward[i] + kp * (q_d[i] - q[i]) + kd * (qd_d[i] - qd_m)
        action = np.clip(u / effort, -1.0, 1.0).astype(np.float32)
        tau[i] = action.astype(np.float64) * effort
        _, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            raise RuntimeError(f"the excitation run ended at t = {info['t']:.3f} s ({info['termination'] or 'time'})")
        q[i + 1], qd_m = info["q"], info["qd"]
    env.close()
    meta = {"seed": seed, "env": {k: repr(v) for k, v in kwargs.items()}, "excitation": excitation.to_dict()}
    return Record(q, tau, PHYSICS_DT, meta)


def lowpass(x: np.ndarray, cutoff: float, dt: float) -> np.ndarray:
    """``x`` (n, …) low-passed along its first axis at ``cutoff`` [Hz] with zero phase (filtfilt of a Butterworth
    of order :data:`FILTER_ORDER`)."""
    nyquist = 0.5 / dt
    if not (0.0 < cutoff < nyquist):
        raise ValueError(f"cutoff must lie in (0, {nyquist:g}) Hz (the Nyquist frequency), got {cutoff!r}")
    return zero_phase(x, cutoff, dt, FILTER_ORDER)


def states(record: Record, cutoff: float | None = None, decimate: int | None = None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(q, q̇, q̇⁺, q̈, τ) at the steps k = 1..n−1 of ``record`` (module docstring); with ``cutoff`` [Hz] the positions
    and torques are low-passed first and the ends (three filter time constants each) dropped; every ``decimate``-th
    sample kept (default: one per quarter of the filter's period, or all without a filter)."""
    q, tau, dt = record.q, record.tau, record.dt
    if cutoff is not None:
        q, tau = lowpass(q, cutoff, dt), lowpass(tau, cutoff, dt)
    v = np.diff(q, axis=0) / dt  # v[k] = q̇_{k+1} = (q_{k+1} − q_k)/dt
    qdd = np.diff(v, axis=0) / dt  # at steps 1..n−1
    sl = slice(1, len(tau))
    out = q[sl], v[:-1], v[1:], qdd, tau[sl]
    edge = 0 if cutoff is None else int(math.ceil(3.0 / (cutoff * dt)))
    step = decimate if decimate is not None else (1 if cutoff is None else max(1, int(0.25 / (cutoff * dt))))
    if isinstance(step, bool) or not isinstance(step, int) or step < 1:
        raise ValueError(f"decimate must be a whole number >= 1, got {decimate!r}")
    if len(out[0]) <= 2 * edge + 1:
        raise ValueError(f"the record ({record.seconds:g} s) is too short for the filter's edges ({2 * edge} steps)")
    return tuple(a[edge:len(a) - edge:step] for a in out)  # type: ignore[return-value]
