"""The training set-up around ``Scara-Residual-v0`` (:mod:`scara_policies.residual_env`: the env, its features,
reward and period): the training env on a base controller (``scara-train --base``; the shipped method's is the
adaptive controller), its episodes on a pool of random paths with payloads drawn per episode, and the zero start.

- **Zero start**: the actor's last layer is zero-initialised, so the untrained deterministic policy outputs a = 0
  and the residual env *is* its base controller.
- ``base="none"``: plain RL, ``Scara-Track-v0`` with the residual task's reward and period, torques directly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

import scara_gym
from scara_gym.episode import draw_payload
from scara_gym.trajectory import Trajectory, random_path, report_trajectory
from scara_policies.residual_env import BASE_CONTROLLER, NO_BASE, TASK_DEFAULTS, track_kwargs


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


@dataclass(frozen=True)
class TrainingPool:
    """The training episodes' draws: a window's path from a fixed pool of random paths (and the report's, in
    ``report_weight`` of the episodes), and a payload (:func:`scara_gym.episode.draw_payload`: none in
    ``zero_payload_fraction`` of them). A pool (not a new path every episode) lets the envs' reference caches keep
    each path's tables. The one implementation of these draws: :class:`TrainingPaths` (one env) and
    :class:`scara_training.vec_env.ScaraVecEnv` (N arms) both draw through :meth:`draw`."""

    paths: tuple[Trajectory, ...]
    report_weight: float = 0.25
    payload_range: tuple[float, float] = (0.0, 6.0)
    zero_payload_fraction: float = 0.25
    report: Trajectory | None = None  #: the report's path (None: scara_gym.trajectory.report_trajectory())

    def __post_init__(self) -> None:
        object.__setattr__(self, "paths", tuple(self.paths))
        object.__setattr__(self, "payload_range", tuple(self.payload_range))
        if self.report is None:
            object.__setattr__(self, "report", report_trajectory())

    @classmethod
    def seeded(cls, n_paths: int = 32, path_seed: int = 1000, **kwargs: Any) -> TrainingPool:
        """The pool of ``n_paths`` random paths drawn with ``path_seed`` (scara-train's training set)."""
        if not isinstance(n_paths, int) or isinstance(n_paths, bool) or n_paths < 1:
            raise ValueError(f"n_paths must be an integer >= 1, got {n_paths!r}")
        rng = np.random.default_rng(path_seed)
        return cls(tuple(random_path(rng) for _ in range(n_paths)), **kwargs)

    def draw(self, rng: np.random.Generator) -> dict[str, Any]:
        """An episode's reset options (``trajectory``, ``payload_mass``) drawn from ``rng``, the env's generator."""
        report = self.report if rng.random() < self.report_weight else None
        traj = report if report is not None else self.paths[int(rng.integers(len(self.paths)))]
        # a quarter of the episodes carry no payload: where the model is exact, the residual must learn to stay out
        payload = draw_payload(rng, self.payload_range, self.zero_payload_fraction)
        return {"trajectory": traj, "payload_mass": payload}


class TrainingPaths(gym.Wrapper):
    """Episodes on windows of a fixed pool of random paths (and the report's), with payloads drawn per episode
    (:class:`TrainingPool`'s draws from the env's generator)."""

    def __init__(self, env: gym.Env, paths: list | TrainingPool, report_weight: float = 0.25, payload_range=(0.0, 6.0),
                 zero_payload_fraction: float = 0.25) -> None:
        super().__init__(env)
        self.pool = paths if isinstance(paths, TrainingPool) else \
            TrainingPool(tuple(paths), report_weight, tuple(payload_range), zero_payload_fraction)

    @property
    def paths(self) -> list[Trajectory]:
        return list(self.pool.paths)

    @property
    def payload_range(self) -> tuple[float, float]:
        return self.pool.payload_range

    @property
    def zero_payload_fraction(self) -> float:
        return self.pool.zero_payload_fraction

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self.env.reset(seed=seed)  # seeds the env's RNG, which then picks paths
        drawn = self.pool.draw(self.env.unwrapped.np_random)
        return self.env.reset(options={**drawn, **(options or {})})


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
        super().__init__(env, TrainingPool.seeded(n_paths, path_seed, **kwargs))
