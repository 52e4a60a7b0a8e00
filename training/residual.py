"""The residual-RL formulation: ``Scara-Track-v0`` with the inverse-dynamics baseline inside, and the policy's
features.

- **Inner controller**: ``baselines.make("inverse_dynamics")`` with the nominal model (no payload knowledge), at
  every 1 ms physics step.
- **Policy rate**: ``control_dt`` = 10 ms; the action a ∈ [−1, 1]⁴ adds the residual a · ρ · τ_max with
  ρ = :data:`RESIDUAL_SCALE` = (0.02, 0.02, 0.2, 0.02): ±2 N m, ±1 N m, ±60 N, ±0.2 N m — room for the quill to
  carry a 6 kg payload the model does not know, little room to disturb the rest.
- **Features** (:class:`Features`): the env observation re-scaled so that millimetre errors are O(1), plus the
  integral of the operational-space error over the episode, so that a memoryless network can express integral
  action. The integral is part of the policy (reset with the episode), not of the env.
- **Zero start**: the actor's last layer is zero-initialised, so the untrained deterministic policy outputs a = 0
  and the residual env *is* the inverse-dynamics controller.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

import baselines
import scara_gym  # noqa: F401  (registers the env)
from scara_gym.tracking import OBSERVATION_SLICES

CONTROL_DT = 0.01  #: s, the policy's period
POSITION_SCALE = 0.001  #: m, σ_p of the training reward's position term w_p·exp(−‖e_p‖/σ_p)
RESIDUAL_SCALE = (0.02, 0.02, 0.2, 0.02)  #: fraction of each effort limit the residual may add
INTEGRAL_SCALE = 1e3  #: the error integral is fed in mm·s
INTEGRAL_CLIP = 20.0


#: (part, scale) of the features, in order; then the error integral (4) in mm·s (rad·ms for φ).
FEATURE_SCALES: tuple[tuple[str, float], ...] = (
    ("q", 1.0), ("qd", 1.0), ("xd_ref", 1.0), ("xdd_ref", 1.0), ("qdd_ref", 0.2), ("phase", 1.0), ("error", 1e3),
)
N_FEATURES = sum(OBSERVATION_SLICES[n].stop - OBSERVATION_SLICES[n].start for n, _ in FEATURE_SCALES) + 8


class Features:
    """obs → policy features (float32); stateful: the error integral, reset at each episode start."""

    def __init__(self, control_dt: float = CONTROL_DT) -> None:
        self.control_dt = control_dt
        self.reset()

    def reset(self) -> None:
        self.integral = np.zeros(4)

    def __call__(self, obs: np.ndarray, step: bool = True) -> np.ndarray:
        err = obs[OBSERVATION_SLICES["error"]].astype(np.float64)
        if step:
            self.integral = self.integral + err * self.control_dt
        q_err = obs[OBSERVATION_SLICES["q_ref"]] - obs[OBSERVATION_SLICES["q"]]
        parts = [obs[OBSERVATION_SLICES[n]] * s for n, s in FEATURE_SCALES]
        parts.append(1e3 * q_err)
        parts.append(np.clip(INTEGRAL_SCALE * self.integral, -INTEGRAL_CLIP, INTEGRAL_CLIP))
        return np.concatenate(parts).astype(np.float32)


class ResidualFeatures(gym.ObservationWrapper):
    """The training env's observation: :class:`Features` of the base observation."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.features = Features(env.unwrapped.control_dt)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (N_FEATURES,), np.float32)

    def reset(self, **kwargs):
        self.features.reset()
        obs, info = self.env.reset(**kwargs)
        return self.features(obs, step=False), info

    def observation(self, observation):
        return self.features(observation)


def env_kwargs(**overrides: Any) -> dict[str, Any]:
    """Scara-Track-v0 kwargs of the residual env (the inner controller is made fresh per env)."""
    kw: dict[str, Any] = {
        "inner_controller": baselines.make("inverse_dynamics"), "control_dt": CONTROL_DT,
        "residual_scale": RESIDUAL_SCALE, "position_scale": POSITION_SCALE, "orientation_scale": 0.01,
        "reward_weights": {"position": 1.0, "orientation": 0.2, "effort": 0.02},
    }
    kw.update(overrides)
    return kw


def make_env(**overrides: Any) -> gym.Env:
    """The residual training/evaluation env (features included)."""
    return ResidualFeatures(gym.make("Scara-Track-v0", **env_kwargs(**overrides)))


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


class ResidualPolicy:
    """A trained SB3 model as a ``policy(obs, info)`` on the residual env's *base* observation (for ``evals``)."""

    def __init__(self, model, control_dt: float = CONTROL_DT, name: str = "residual-id") -> None:
        self.model = model
        self.features = Features(control_dt)
        self.__name__ = name
        self._last_t = None

    def __call__(self, obs: np.ndarray, info: dict) -> np.ndarray:
        t = info["t"]
        new_episode = self._last_t is None or t <= self._last_t
        if new_episode:
            self.features.reset()
        self._last_t = t
        feats = self.features(obs, step=not new_episode)
        action, _ = self.model.predict(feats, deterministic=True)
        return action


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
