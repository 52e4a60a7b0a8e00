"""The training set-up around ``Scara-Residual-v0`` (:mod:`scara_policies.residual_env`: the env, its features,
reward and period): the training env on a base controller (``scara-train --base``; the shipped method's is the
adaptive controller), its episodes on a pool of random paths with payloads drawn per episode, and the zero start.

- **Zero start**: the actor's last layer is zero-initialised, so the untrained deterministic policy outputs a = 0
  and the residual env *is* its base controller.
- ``base="none"``: plain RL, ``Scara-Track-v0`` with the residual task's reward and period, torques directly.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

import scara_gym
from scara_gym.episode import draw_payload
from scara_policies.residual_env import BASE_CONTROLLER, NO_BASE, TASK_DEFAULTS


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
        payload = draw_payload(rng, self.payload_range, self.zero_payload_fraction)
        return self.env.reset(options={"trajectory": traj, "payload_mass": payload, **(options or {})})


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
