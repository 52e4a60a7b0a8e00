"""The training set-up around ``Scara-Residual-v0`` (:mod:`scara_policies.residual_env`: the env, its features,
reward and period): the training env on a base controller (``scara-train --base``; the shipped method's is the
adaptive controller) and the zero start. Its episodes on a pool of random paths with payloads drawn per episode are
:class:`scara_policies.residual_env.TrainingPaths` / ``PathPool`` (named here too, as RL Zoo files name them), the
wrapper of the registered training id ``Scara-ResidualTrain-v0``.

- **Zero start**: the actor's last layer is zero-initialised, so the untrained deterministic policy outputs a = 0
  and the residual env *is* its base controller.
- ``base="none"``: plain RL, ``Scara-Track-v0`` with the residual task's reward and period, torques directly.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

import scara_gym
from scara_policies.residual_env import (
    BASE_CONTROLLER,
    NO_BASE,
    TASK_DEFAULTS,
    PathPool,
    TrainingPaths,
    TrainingPool,
    track_kwargs,
)

# the pool: scara_policies.residual_env's
__all__ = ["PathPool", "TrainingPaths", "TrainingPool", "env_settings", "make_env", "plain_kwargs", "zero_last_layer"]


def make_env(base: str = BASE_CONTROLLER, **overrides: Any) -> gym.Env:
    """The training env: ``Scara-Residual-v0`` on ``base`` with ``overrides`` (features included), or for
    ``base="none"`` ``Scara-Track-v0`` with the same reward and period, acting on torques directly."""
    if base == NO_BASE:
        return gym.make(scara_gym.ENV_ID, **plain_kwargs(**overrides))
    return gym.make(scara_gym.RESIDUAL_ENV_ID, base=base, **overrides)


def plain_kwargs(**overrides: Any) -> dict[str, Any]:
    """The ``Scara-Track-v0`` kwargs of plain RL (``base="none"``): the residual task's reward and period without
    a residual scale, ``overrides`` over them."""
    return {**{k: v for k, v in TASK_DEFAULTS.items() if k != "residual_scale"}, **overrides}


def env_settings(base: str = BASE_CONTROLLER, **overrides: Any) -> tuple[dict[str, Any], int | None]:
    """(the ``Scara-Track-v0`` kwargs, the feature history) of the training env :func:`make_env` builds with these
    arguments; the history is None for ``base="none"`` (the track env's observation as it is). A vector env of N
    arms (:mod:`scara_training.vec_env`) is made from them."""
    if base == NO_BASE:
        return plain_kwargs(**overrides), None
    overrides = dict(overrides)
    history = overrides.pop("history", 0)
    return track_kwargs(base, history, overrides.pop("base_kwargs", None), **overrides), history


def zero_last_layer(model) -> None:
    """Zero the actor's output layer, so that the deterministic policy starts at a = 0 (the baseline itself)."""
    import torch

    policy = model.policy
    layers = []
    if hasattr(policy, "actor") and hasattr(policy.actor, "mu"):  # SAC, TD3
        mu = policy.actor.mu
        layers = [mu] if isinstance(mu, torch.nn.Linear) else [m for m in mu if isinstance(m, torch.nn.Linear)][-1:]
        if hasattr(policy, "actor_target"):
            tmu = policy.actor_target.mu
            layers += [tmu] if isinstance(tmu, torch.nn.Linear) else \
                [m for m in tmu if isinstance(m, torch.nn.Linear)][-1:]
    elif hasattr(policy, "action_net"):  # PPO
        layers = [policy.action_net]
    if not layers:
        raise ValueError(f"cannot find the output layer of {type(policy).__name__}")
    with torch.no_grad():
        for layer in layers:
            layer.weight.zero_()
            layer.bias.zero_()
