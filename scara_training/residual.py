"""The residual-RL training set-up on ``Scara-Residual-v0`` (:mod:`scara_policies.residual_env`: the env, its
features, reward and period).

- **Inner controller**: ``scara_baselines.make("inverse_dynamics")`` with the nominal model (no payload knowledge), at
  every 1 ms physics step.
- **Policy rate**: ``control_dt`` = 10 ms; the action a ∈ [−1, 1]⁴ adds the residual a · ρ · τ_max with
  ρ = :data:`RESIDUAL_SCALE` = (0.02, 0.02, 0.2, 0.02): ±2 N m, ±1 N m, ±60 N, ±0.2 N m — room for the quill to
  carry a 6 kg payload the model does not know, little room to disturb the rest.
- **Features** (:class:`scara_policies.features.Features`): the env observation re-scaled so that millimetre errors
  are O(1), plus the integral of the operational-space error over the episode, so that a memoryless network can
  express integral action. The integral is part of the policy (reset with the episode), not of the env.
- **Zero start**: the actor's last layer is zero-initialised, so the untrained deterministic policy outputs a = 0
  and the residual env *is* the inverse-dynamics controller.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

import scara_gym
import scara_policies
from scara_policies.features import CONTROL_DT, FEATURE_SCALES, INTEGRAL_CLIP, INTEGRAL_SCALE, N_FEATURES, Features
from scara_policies.policy import make_env_kwargs
from scara_policies.residual_env import (
    BASE_CONTROLLER,
    NO_BASE,
    POSITION_SCALE,
    RESIDUAL_SCALE,
    TASK_DEFAULTS,
    ResidualFeatures,
)

__all__ = ["CONTROL_DT", "FEATURE_SCALES", "INTEGRAL_CLIP", "INTEGRAL_SCALE", "N_FEATURES", "POSITION_SCALE",
           "RESIDUAL_SCALE", "Features", "PathPool", "ResidualFeatures", "ResidualPolicy", "REWARD", "TrainingPaths",
           "env_kwargs", "env_spec", "make_env", "zero_last_layer"]

#: the training reward's settings
REWARD = {k: TASK_DEFAULTS[k] for k in ("position_scale", "orientation_scale", "reward_weights")}


def env_spec(**overrides: Any) -> dict[str, Any]:
    """The residual env as JSON data (the inner controller by name): what a policy file records."""
    return {**scara_policies.residual_env(CONTROL_DT, **REWARD), **overrides}


def env_kwargs(**overrides: Any) -> dict[str, Any]:
    """Scara-Track-v0 kwargs of the residual env (the inner controller is made fresh per env)."""
    return make_env_kwargs(env_spec(**overrides))


def make_env(base: str = BASE_CONTROLLER, **overrides: Any) -> gym.Env:
    """The training env: ``Scara-Residual-v0`` on ``base`` with ``overrides`` (features included), or for
    ``base="none"`` ``Scara-Track-v0`` with the same reward and period, acting on torques directly."""
    if base == NO_BASE:
        plain = {k: v for k, v in TASK_DEFAULTS.items() if k != "residual_scale"}
        return gym.make(scara_gym.ENV_ID, **{**plain, **overrides})
    return gym.make(scara_gym.RESIDUAL_ENV_ID, base=base, **overrides)


class TrainingPaths(gym.Wrapper):
    """Episodes on windows of a fixed pool of random paths (and the report's), with payloads drawn per episode.

    A pool (not a new path every episode) keeps the 2nd-order CLIK reference of each path cached.
    """

    def __init__(self, env: gym.Env, paths: list, report_weight: float = 0.25, payload_range=(0.0, 6.0),
                 zero_payload_fraction: float = 0.25) -> None:
        super().__init__(env)
        from scara_gym.trajectory import report_trajectory

        self.paths = list(paths)
        self.report = report_trajectory()
        self.report_weight = report_weight
        self.payload_range = tuple(payload_range)
        self.zero_payload_fraction = zero_payload_fraction

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self.env.reset(seed=seed)  # seeds the env's RNG, which then picks paths
        rng = self.env.unwrapped.np_random
        traj = self.report if rng.random() < self.report_weight else self.paths[int(rng.integers(len(self.paths)))]
        # a quarter of the episodes carry no payload: where the model is exact, the residual must learn to stay out
        payload = 0.0 if rng.random() < self.zero_payload_fraction else float(rng.uniform(*self.payload_range))
        return self.env.reset(options={"trajectory": traj, "payload_mass": payload, **(options or {})})


class ResidualPolicy(scara_policies.ResidualPolicy):
    """A trained SB3 model as a ``policy(obs, info)`` on the residual env's *base* observation (for ``scara_evals``)."""

    def __init__(self, model, control_dt: float = CONTROL_DT, name: str = "residual-id") -> None:
        super().__init__(scara_policies.predict_actor(model), Features(control_dt), name=name)
        self.model = model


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


class PathPool(TrainingPaths):
    """:class:`TrainingPaths` on ``n_paths`` random paths drawn with ``path_seed`` (scara-train's training set, as a
    wrapper an RL Zoo hyper-parameter file names: ``env_wrapper: [scara_training.residual.PathPool: {...}]``)."""

    def __init__(self, env: gym.Env, n_paths: int = 32, path_seed: int = 1000, **kwargs: Any) -> None:
        import numpy as np

        from scara_gym.trajectory import random_path

        if not isinstance(n_paths, int) or n_paths < 1:
            raise ValueError(f"n_paths must be an integer >= 1, got {n_paths!r}")
        rng = np.random.default_rng(path_seed)
        super().__init__(env, [random_path(rng) for _ in range(n_paths)], **kwargs)
