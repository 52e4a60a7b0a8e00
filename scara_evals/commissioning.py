"""Commissioning a residual policy on the robot it is to run on (``scara-eval --commission``).

Before a scenario's runs, the policy runs once per residual authority g ∈ :data:`GAINS` on one commissioning path
— a random path of reset seed :data:`SEED`, which no scenario draws (``--seeds`` stops at 10 000) — with a
:data:`PAYLOAD_MASS` payload unknown to it, on the scenario's robot type: its drive preset (the one its base is
identified on, :func:`scara_evals.learned.preset_of`) and the delays and noise the scenario's cell adds. g scales the
residual's share ρ of the effort limits (τ = u + g·a·ρ·τ_max); g = 0 is the base alone. Every commissioned residual
run, these and the scenario's, keeps a torque reserve: the residual is cut to what keeps the command within
±HEADROOM·τ_max (:data:`HEADROOM`), the base's own torque never (``residual_headroom``, :mod:`scara_gym.actuation`).

The gain kept is the one of the lowest link-side RMS over the runs that reached the path's end (ties to the smaller
g): a cell's engineer's A/B test before production, which keeps the base where the residual does not help. Its robot
time, the runs' simulated seconds, is counted with the method's (``learning_robot_s``).

A decision, measured in docs/training.md: the residual trained on the industrial drives adds its own jitter, a
floor of ≈ 0.01–0.02 mm, which is nothing against the 0.9 mm its base leaves there and 1.5× its base on the ideal
robot, where the identified model is exact.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

GAINS = (0.0, 0.5, 1.0)  #: the residual authorities tried, g [1]
SEED = 10_000  #: the commissioning path's reset seed (scara-eval's --seeds gives 0 … 9 999)
PAYLOAD_MASS = 3.0  #: kg, the commissioning run's payload (the report's), unknown to the controllers
#: the scenario's env keys that belong to the cell the robot stands in (kept for the commissioning runs)
CELL_KEYS = ("torque_delay", "torque_noise", "position_noise", "velocity_noise")
#: h: the share of each effort limit a commissioned residual may take the command to [1] (a decision,
#: docs/measurements/vibration_guard.md: the base's feedback keeps a 10 % reserve the residual's kicks cannot take)
HEADROOM = 0.9


@dataclass(frozen=True)
class Commissioning:
    """The gain kept and what chose it."""

    gain: float  #: g of :data:`GAINS` kept [1]
    rms_mm: tuple[float, ...]  #: link-side RMS per gain [mm]; inf where the run ended early
    robot_seconds: float  #: the commissioning runs' simulated time [s]


def robot_of(env: dict[str, Any]) -> dict[str, Any]:
    """The commissioning runs' env kwargs for a scenario run's ``env``: its drive preset, its cell's keys, the
    commissioning path and payload."""
    from scara_evals.learned import preset_of

    cell = {k: env[k] for k in CELL_KEYS if k in env}
    return {"drive": preset_of(env), **cell, "trajectory": "random", "payload_mass": PAYLOAD_MASS}


def scaled(kwargs: dict[str, Any], gain: float) -> dict[str, Any]:
    """A residual policy's env ``kwargs`` as commissioned: its ρ scaled by ``gain`` > 0, the residual within
    ±HEADROOM·τ_max (:data:`HEADROOM`)."""
    rho = np.broadcast_to(np.asarray(kwargs["residual_scale"], dtype=float), (4,))
    return {**kwargs, "residual_scale": tuple(float(gain * r) for r in rho), "residual_headroom": HEADROOM}


def base_alone(kwargs: dict[str, Any]) -> Any:
    """The base controller of a residual policy's env ``kwargs``, to run alone (g = 0) as its own controller runs
    are: as the inner controller of the scenario's env, none of the policy's settings."""
    return kwargs["inner_controller"]


def commission(path: str, env: dict[str, Any], trust_pickle: bool = False,
               policy_env: dict[str, Any] | None = None) -> Commissioning:
    """The :class:`Commissioning` of the policy at ``path`` for runs of ``env`` (cached per process: the runs are
    deterministic, so every worker keeps the same gain). A policy without a base keeps g = 1 and uses no time."""
    robot = tuple(sorted((k, _frozen(v)) for k, v in robot_of(env).items()))
    return _cached(path, robot, trust_pickle, json.dumps(policy_env, sort_keys=True))


def _frozen(value: Any) -> Any:
    """``value`` hashable: lists as tuples."""
    return tuple(_frozen(v) for v in value) if isinstance(value, list | tuple) else value


@functools.lru_cache(maxsize=64)
def _cached(path: str, robot: tuple, trust_pickle: bool, policy_env: str) -> Commissioning:
    return _run(path, dict(robot), trust_pickle, json.loads(policy_env))


def _run(path: str, robot: dict[str, Any], trust_pickle: bool, policy_env: dict[str, Any] | None) -> Commissioning:
    from scara_evals.learned import policy_loader
    from scara_evals.metrics import metrics
    from scara_evals.rollout import rollout
    from scara_policies.loading import load_policy

    rms, seconds = [], 0.0
    for gain in GAINS:
        policy, kwargs = load_policy(path, trust_pickle, policy_env, policy_loader(robot))  # a fresh base per run
        if getattr(policy, "base", None) is None:
            return Commissioning(1.0, (), 0.0)
        run = rollout(base_alone(kwargs), seed=SEED, mode="inner", **robot) if gain == 0.0 else \
            rollout(policy, seed=SEED, mode="inner", **{**robot, **scaled(kwargs, gain)})
        m: dict[str, Any] = metrics(run)
        seconds += float(m["duration_s"])
        rms.append(math.inf if m["ended_early"] else float(m["pos_rms_mm"]))
    return Commissioning(chosen(rms), tuple(rms), seconds)


def chosen(rms_mm: list[float]) -> float:
    """The gain of :data:`GAINS` with the lowest RMS (inf: ended early), ties to the smaller; the base (g = 0) if
    none is finite."""
    if len(rms_mm) != len(GAINS):
        raise ValueError(f"rms_mm must hold one RMS per gain ({len(GAINS)}), got {len(rms_mm)}")
    finite = [r if math.isfinite(r) else math.inf for r in rms_mm]
    best = min(finite)
    return GAINS[finite.index(best)] if math.isfinite(best) else GAINS[0]
