"""``Scara-Residual-v0``: the residual-RL task as a Gymnasium id — ``Scara-Track-v0`` with a baseline controller
inside at every 1 ms physics step, a policy adding a residual torque every ``control_dt``, and the residual
features as its observation.

- **Base**: ``base`` names a controller of :mod:`scara_baselines` (default ``"inverse_dynamics"``, the nominal model:
  no payload knowledge), made fresh per env.
- **Action**: a ∈ [−1, 1]⁴ adds a · ρ · τ_max, ρ = ``residual_scale`` (default :data:`RESIDUAL_SCALE`).
- **Observation**: :class:`~scara_policies.features.Features` of the track env's observation (millimetre errors
  O(1), the episode's error integral and, with ``history=H``, the last H periods' errors; reset with the episode),
  float32, size :data:`~scara_policies.features.N_FEATURES` (+ 12·H).
- **Reward**: the track env's terms with the residual task's settings (:data:`TASK_DEFAULTS`).

Every other ``Scara-Track-v0`` kwarg (payload, paths, noise, window, rendering) passes through unchanged.
``scara_gym`` registers the id with this module as its entry point; it imports nothing of it.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

import scara_baselines
from scara_gym.env import ScaraTrackEnv
from scara_policies.features import CONTROL_DT, Features, check_history

BASE_CONTROLLER = "inverse_dynamics"  #: the inner controller the residual is added to
NO_BASE = "none"  #: a training run's base for plain RL: torques directly on Scara-Track-v0
RESIDUAL_SCALE = (0.02, 0.02, 0.2, 0.02)  #: ρ: fraction of each effort limit the residual may add
POSITION_SCALE = 0.001  #: m, σ_p of the position term w_p·exp(−‖e_p‖/σ_p)
#: the residual task's settings of the track env (the training reward; the policy period)
TASK_DEFAULTS: dict[str, Any] = {
    "control_dt": CONTROL_DT, "residual_scale": RESIDUAL_SCALE, "position_scale": POSITION_SCALE,
    "orientation_scale": 0.01, "reward_weights": {"position": 1.0, "orientation": 0.2, "effort": 0.02},
}


class ResidualFeatures(gym.ObservationWrapper):
    """The residual env's observation: :class:`Features` of the base observation (their integral reset with the
    episode)."""

    def __init__(self, env: gym.Env, history: int = 0) -> None:
        super().__init__(env)
        self.features = Features(env.unwrapped.control_dt, history=history)  # type: ignore[attr-defined]  # a Scara env
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.features.size,), np.float32)

    def reset(self, **kwargs):
        self.features.reset()
        obs, info = self.env.reset(**kwargs)
        return self.features(obs, step=False), info

    def observation(self, observation):
        return self.features(observation)


def make(base: str = BASE_CONTROLLER, history: int = 0, base_kwargs: dict[str, Any] | None = None,
         **kwargs: Any) -> gym.Env:
    """The residual env on the controller ``base`` (a name of :func:`scara_baselines.known`, made with
    ``base_kwargs``: a learned base's ``identified=`` and ``datasheet=``), its features with ``history`` past
    periods; ``kwargs``: any ``Scara-Track-v0`` kwarg but ``inner_controller``, over :data:`TASK_DEFAULTS`."""
    return ResidualFeatures(ScaraTrackEnv(**track_kwargs(base, history, base_kwargs, **kwargs)), history)


def track_kwargs(base: str = BASE_CONTROLLER, history: int = 0, base_kwargs: dict[str, Any] | None = None,
                 **kwargs: Any) -> dict[str, Any]:
    """The ``Scara-Track-v0`` kwargs of the residual env :func:`make` builds (its base made fresh as the
    ``inner_controller``, over :data:`TASK_DEFAULTS`), checked: the single env and a vector env of N arms
    (``scara_training.vec_env``) are made from them."""
    if not isinstance(base, str) or base not in scara_baselines.known():
        raise ValueError(f"base must be one of {', '.join(scara_baselines.known())}, got {base!r}")
    check_history(history)
    if "inner_controller" in kwargs:
        raise ValueError("inner_controller is not a Scara-Residual-v0 kwarg: name the controller with base=")
    return {**TASK_DEFAULTS, **kwargs, "inner_controller": scara_baselines.make(base, **(base_kwargs or {}))}
