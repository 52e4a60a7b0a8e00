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

``Scara-ResidualTrain-v0`` (:func:`make_training`) is the task ``scara-train`` trains on by default: the residual env
with :data:`TRAINING_TASK` (the adaptive base, a history of 4, 3 s windows, a 3 ms torque delay, the training
reward's σ_p) and :class:`PathPool` (windows of a seeded pool of random paths and the report's, payloads drawn per
episode). ``scara_training.config.TrainConfig``'s defaults are these numbers.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

import scara_baselines
from scara_gym.env import ScaraTrackEnv
from scara_gym.episode import draw_payload
from scara_gym.trajectory import Trajectory, random_path, report_trajectory
from scara_gym.validation import positive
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


def track_kwargs(base: str = BASE_CONTROLLER, history: int = 0, base_kwargs: dict[str, Any] | None = None,
                 **kwargs: Any) -> dict[str, Any]:
    """The ``Scara-Track-v0`` kwargs of the residual env :func:`make` builds (its base made fresh as the
    ``inner_controller``, over :data:`TASK_DEFAULTS`), checked: the single env and a vector env of N arms
    (:func:`make_vector`, ``scara_training.vec_env``) are made from them."""
    if not isinstance(base, str) or base not in scara_baselines.known():
        raise ValueError(f"base must be one of {', '.join(scara_baselines.known())}, got {base!r}")
    check_history(history)
    if "inner_controller" in kwargs:
        raise ValueError("inner_controller is not a Scara-Residual-v0 kwarg: name the controller with base=")
    return {**TASK_DEFAULTS, **kwargs, "inner_controller": scara_baselines.make(base, **(base_kwargs or {}))}


def make(base: str = BASE_CONTROLLER, history: int = 0, base_kwargs: dict[str, Any] | None = None,
         **kwargs: Any) -> gym.Env:
    """The residual env on the controller ``base`` (a name of :func:`scara_baselines.known`, made with
    ``base_kwargs``: a learned base's ``identified=`` and ``datasheet=``), its features with ``history`` past
    periods; ``kwargs``: any ``Scara-Track-v0`` kwarg but ``inner_controller``, over :data:`TASK_DEFAULTS`."""
    return ResidualFeatures(ScaraTrackEnv(**track_kwargs(base, history, base_kwargs, **kwargs)), history)


def make_vector(num_envs: int, base: str = BASE_CONTROLLER, history: int = 0, nthread: int | None = None,
                autoreset_mode: str = "next_step", base_kwargs: dict[str, Any] | None = None,
                **kwargs: Any) -> ResidualFeaturesVector:
    """``Scara-Residual-v0``'s ``vector_entry_point``: ``num_envs`` arms of the native vector env of
    ``Scara-Track-v0`` (:class:`scara_gym.vector_env.ScaraTrackVectorEnv`) with the batched ``base`` inside and each
    arm's features; arm i equals :func:`make` reset with seed s + i."""
    from scara_gym.vector_env import ScaraTrackVectorEnv

    venv = ScaraTrackVectorEnv(num_envs, nthread, autoreset_mode, **track_kwargs(base, history, base_kwargs, **kwargs))
    return ResidualFeaturesVector(venv, history)


class ResidualFeaturesVector(gym.vector.VectorWrapper):
    """The features of N arms (one :class:`Features` each, reset with its arm's episode) over a native vector env of
    ``Scara-Track-v0``, under each of its autoreset modes (under ``"same_step"`` ``info["final_obs"]`` holds features
    too)."""

    def __init__(self, env, history: int = 0) -> None:
        super().__init__(env)
        n = env.num_envs
        self.features = [Features(env.dt, history=history) for _ in range(n)]
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (self.features[0].size,), np.float32)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, n)
        self._ended = np.zeros(n, dtype=bool)  # arms whose episode ended in the last step
        self._last = np.zeros((n, self.features[0].size), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        mask = (options or {}).get("reset_mask")
        ids = range(self.num_envs) if mask is None else np.flatnonzero(mask).tolist()
        for i in ids:
            self.features[i].reset()
            self._last[i] = self.features[i](obs[i], step=False)
            self._ended[i] = False
        return self._last.copy(), info

    def step(self, actions):
        obs, reward, terminated, truncated, info = self.env.step(actions)
        mode, ended = self.env.autoreset_mode, terminated | truncated
        if mode == gym.vector.AutoresetMode.SAME_STEP and ended.any():
            info = {**info, "final_obs": info["final_obs"].copy()}
        out = np.empty_like(self._last)
        for i, f in enumerate(self.features):
            if self._ended[i]:  # reset in this step ("next_step"), or standing still ("disabled")
                if mode == gym.vector.AutoresetMode.NEXT_STEP:
                    f.reset()
                    out[i] = f(obs[i], step=False)
                else:
                    out[i] = self._last[i]
            elif ended[i] and mode == gym.vector.AutoresetMode.SAME_STEP:
                info["final_obs"][i] = f(info["final_obs"][i])
                f.reset()
                out[i] = f(obs[i], step=False)
            else:
                out[i] = f(obs[i])
        if mode == gym.vector.AutoresetMode.NEXT_STEP:
            self._ended = ended
        elif mode == gym.vector.AutoresetMode.DISABLED:
            self._ended |= ended
        self._last = out
        return out.copy(), reward, terminated, truncated, info


#: the training task's settings of the residual env (``scara-train``'s defaults; :func:`make_training`)
TRAINING_TASK: dict[str, Any] = {"base": "adaptive", "history": 4, "window": 3.0, "position_scale": 0.0002,
                                 "torque_delay": 0.003}
#: the training episodes' paths and payloads (:class:`PathPool`'s defaults)
TRAINING_POOL: dict[str, Any] = {"n_paths": 32, "path_seed": 1000, "payload_range": (0.0, 6.0),
                                 "zero_payload_fraction": 0.25, "report_weight": 0.25}


@dataclass(frozen=True)
class TrainingPool:
    """The training episodes' draws: a window's path from a fixed pool of random paths (and the report's, in
    ``report_weight`` of the episodes), and a payload [kg] (:func:`scara_gym.episode.draw_payload`: uniform in
    ``payload_range``, none in ``zero_payload_fraction`` of them). A pool (not a new path every episode) lets the
    envs' reference caches keep each path's tables. The one implementation of these draws: :class:`TrainingPaths`
    (one env) and ``scara_training.vec_env.ScaraVecEnv`` (N arms) both draw through :meth:`draw`."""

    paths: tuple[Trajectory, ...]
    report_weight: float = TRAINING_POOL["report_weight"]
    payload_range: tuple[float, float] = TRAINING_POOL["payload_range"]
    zero_payload_fraction: float = TRAINING_POOL["zero_payload_fraction"]
    report: Trajectory | None = None  #: the report's path (None: scara_gym.trajectory.report_trajectory())

    def __post_init__(self) -> None:
        if not self.paths:
            raise ValueError("paths must hold at least one path")
        weight, payloads, fraction = _draws(self.report_weight, self.payload_range, self.zero_payload_fraction)
        for name, value in (("paths", tuple(self.paths)), ("report_weight", weight), ("payload_range", payloads),
                            ("zero_payload_fraction", fraction)):
            object.__setattr__(self, name, value)
        if self.report is None:
            object.__setattr__(self, "report", report_trajectory())

    @classmethod
    def seeded(cls, n_paths: int = TRAINING_POOL["n_paths"], path_seed: int = TRAINING_POOL["path_seed"],
               **kwargs: Any) -> TrainingPool:
        """The pool of ``n_paths`` random paths drawn with ``path_seed`` (scara-train's training set)."""
        if isinstance(n_paths, bool) or not isinstance(n_paths, int) or n_paths < 1:
            raise ValueError(f"n_paths must be an integer >= 1, got {n_paths!r}")
        if isinstance(path_seed, bool) or not isinstance(path_seed, int) or path_seed < 0:
            raise ValueError(f"path_seed must be an integer >= 0, got {path_seed!r}")
        _draws(**kwargs)  # checked before the paths are drawn (≈ 0.25 s each)
        return cls(training_paths(n_paths, path_seed), **kwargs)

    def draw(self, rng: np.random.Generator) -> dict[str, Any]:
        """An episode's reset options (``trajectory``, ``payload_mass``) drawn from ``rng``, the env's generator."""
        traj = self.report if rng.random() < self.report_weight else self.paths[int(rng.integers(len(self.paths)))]
        # a quarter of the episodes carry no payload: where the model is exact, the residual must learn to stay out
        payload = draw_payload(rng, self.payload_range, self.zero_payload_fraction)
        return {"trajectory": traj, "payload_mass": payload}


class TrainingPaths(gym.Wrapper):
    """Episodes on windows of a fixed pool of random paths (and the report's), with payloads drawn per episode:
    :class:`TrainingPool`'s draws from the env's generator (``paths``: a pool, or the paths of one with the draw
    settings given here)."""

    def __init__(self, env: gym.Env, paths: Sequence[Trajectory] | TrainingPool,
                 report_weight: float = TRAINING_POOL["report_weight"],
                 payload_range: tuple[float, float] = TRAINING_POOL["payload_range"],
                 zero_payload_fraction: float = TRAINING_POOL["zero_payload_fraction"]) -> None:
        super().__init__(env)
        self.pool = paths if isinstance(paths, TrainingPool) else \
            TrainingPool(tuple(paths), report_weight, payload_range, zero_payload_fraction)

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
        return self.env.reset(options={**self.pool.draw(self.env.unwrapped.np_random), **(options or {})})


class PathPool(TrainingPaths):
    """:class:`TrainingPaths` on ``n_paths`` random paths drawn with ``path_seed`` (scara-train's training set; an RL
    Zoo hyper-parameter file names it as ``env_wrapper: [scara_training.residual.PathPool: {...}]``)."""

    def __init__(self, env: gym.Env, n_paths: int = TRAINING_POOL["n_paths"],
                 path_seed: int = TRAINING_POOL["path_seed"], **kwargs: Any) -> None:
        super().__init__(env, TrainingPool.seeded(n_paths, path_seed, **kwargs))


@functools.lru_cache(maxsize=4)
def training_paths(n_paths: int, path_seed: int) -> tuple[Trajectory, ...]:
    """The training pool: ``n_paths`` random paths drawn in order from ``default_rng(path_seed)`` (kept for the
    process: a path is immutable, and envs that share it share its cached reference)."""
    rng = np.random.default_rng(path_seed)
    return tuple(random_path(rng) for _ in range(n_paths))


def make_training(n_paths: int = TRAINING_POOL["n_paths"], path_seed: int = TRAINING_POOL["path_seed"],
                  payload_range: tuple[float, float] = TRAINING_POOL["payload_range"],
                  zero_payload_fraction: float = TRAINING_POOL["zero_payload_fraction"],
                  report_weight: float = TRAINING_POOL["report_weight"], **kwargs: Any) -> gym.Env:
    """``Scara-ResidualTrain-v0``: :func:`make` with :data:`TRAINING_TASK` under ``kwargs``, in a :class:`PathPool`
    (``payload_range`` [kg] is the pool's: the training episodes' payloads)."""
    env = make(**{**TRAINING_TASK, **kwargs})
    return PathPool(env, n_paths, path_seed, payload_range=payload_range,
                    zero_payload_fraction=zero_payload_fraction, report_weight=report_weight)


def _draws(report_weight: float = TRAINING_POOL["report_weight"],
           payload_range: tuple[float, float] = TRAINING_POOL["payload_range"],
           zero_payload_fraction: float = TRAINING_POOL["zero_payload_fraction"]) -> tuple[float, tuple, float]:
    """A pool's draw settings checked: (report_weight, payload_range [kg], zero_payload_fraction)."""
    return (_fraction(report_weight, "report_weight"), _payloads(payload_range),
            _fraction(zero_payload_fraction, "zero_payload_fraction"))


def _fraction(value, name: str) -> float:
    number = positive(value, name, allow_zero=True)
    if number > 1.0:
        raise ValueError(f"{name} must be in [0, 1], got {value!r}")
    return number


def _payloads(value) -> tuple[float, float]:
    try:
        lo, hi = (positive(v, "payload_range", allow_zero=True) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"payload_range must be (low, high) [kg] with 0 <= low <= high, got {value!r}") from None
    if lo > hi:
        raise ValueError(f"payload_range must be (low, high) [kg] with 0 <= low <= high, got {value!r}")
    return lo, hi
