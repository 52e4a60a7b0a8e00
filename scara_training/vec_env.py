"""stable-baselines3's ``VecEnv`` over the native vector env (``scara_gym.vector_env.ScaraTrackVectorEnv``): N arms
of the training env stepped in one process, with SB3's conventions and the training's episodes.

- **SB3's DummyVecEnv semantics**: ``step_wait`` resets an arm whose episode ended and returns its new episode's
  first observation, the last one in ``infos[i]["terminal_observation"]``; ``infos[i]["TimeLimit.truncated"]`` is
  ``truncated and not terminated`` at every step; rewards are float32, dones bool. ``seed(s)`` seeds arm i with
  s + i at the next ``reset()`` (as DummyVecEnv seeds env i), after which resets draw on from each arm's generator.
- **The training's episodes**: every episode (first and auto-reset alike) takes its path and payload from a
  :class:`~scara_training.residual.TrainingPool`, drawn from the arm's own generator as
  :class:`~scara_training.residual.TrainingPaths` draws them from the single env's; the window, drive
  (``drive_range``) and the rest are the vector env's per-arm draws. So arm i seeded s + i equals
  ``DummyVecEnv`` env i of ``TrainingPaths(make_env(...))`` seeded s + i, bit for bit (tests/test_vec_env.py).
- **Plain RL** (``base="none"``): the track env's observation. **A residual base**: the base made as the vector
  env's batched ``inner_controller`` and one :class:`~scara_policies.features.Features` per arm (the residual env's
  wrapper's own class: the same numbers).
- ``info_keys``: the vector env's info keys copied into each arm's info dict (None: all of them, as the single env
  gives them; ``()``: none, the fastest, what ``scara-train --vector-env`` uses: SB3 reads only the two keys above).

``get_attr`` reads a setting every arm shares (from the vector env's settings env, ``venv.arm``) or the arm's
``episode``; ``set_attr`` and ``env_method`` are refused (the arms share one plant whose settings are fixed when it is
made); no arm is wrapped (``env_is_wrapped`` is False: wrap the whole in ``VecMonitor`` for episode statistics).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

import scara_gym
from scara_gym.vector_env import ScaraTrackVectorEnv
from scara_policies.features import Features
from scara_policies.residual_env import NO_BASE
from scara_training.residual import TrainingPool, env_settings

#: per-arm attributes ``get_attr`` reads from the vector env (one value per arm); others are the shared settings'
PER_ARM_ATTRS = ("episode",)


class ScaraVecEnv(VecEnv):
    """N arms of the training env as one SB3 ``VecEnv``; see the module docstring. ``track_kwargs``: the
    ``Scara-Track-v0`` kwargs of every arm (an ``inner_controller`` batched); ``history``: the residual features'
    history (None: the track env's observation as it is)."""

    def __init__(self, num_envs: int, pool: TrainingPool, history: int | None = None,
                 info_keys: Iterable[str] | None = None, nthread: int | None = None, **track_kwargs: Any) -> None:
        if not isinstance(pool, TrainingPool):
            raise ValueError(f"pool must be a TrainingPool, got {type(pool).__name__}")
        self.venv = gym.make_vec(scara_gym.ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point",
                                 autoreset_mode="disabled", nthread=nthread, **track_kwargs)
        arms = self.venv.unwrapped
        if not isinstance(arms, ScaraTrackVectorEnv):
            raise TypeError(f"{scara_gym.ENV_ID}'s vector entry point is not ScaraTrackVectorEnv: {type(arms)}")
        self.arms: ScaraTrackVectorEnv = arms
        self.pool = pool
        self.features = None if history is None else \
            [Features(self.arms.dt, history=history) for _ in range(num_envs)]
        single = self.venv.single_observation_space
        if self.features is not None:
            single = gym.spaces.Box(-np.inf, np.inf, (self.features[0].size,), np.float32)
        self.info_keys = None if info_keys is None else tuple(info_keys)
        super().__init__(num_envs, single, self.venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._started = False

    @classmethod
    def make(cls, num_envs: int, pool: TrainingPool, base: str = NO_BASE, info_keys: Iterable[str] | None = None,
             nthread: int | None = None, **overrides: Any) -> ScaraVecEnv:
        """N arms of the training env :func:`scara_training.residual.make_env` builds with ``base`` and
        ``overrides`` (the same kwargs, made into a vector env's)."""
        kwargs, history = env_settings(base, **overrides)
        return cls(num_envs, pool, history=history, info_keys=info_keys, nthread=nthread, **kwargs)

    # ---- reset and step ----
    def reset(self):
        """Every arm's new episode (seeded with the seeds of :meth:`seed`, if it was called since the last reset)."""
        seeds = list(self._seeds)
        if any(s is not None for s in seeds) or not self._started:
            self.venv.reset(seed=seeds if any(s is not None for s in seeds) else None)  # seeds each arm's generator
        self._started = True
        obs, info = self._new_episodes(np.ones(self.num_envs, dtype=bool))
        self.reset_infos = self._arm_infos(info, range(self.num_envs))
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if not self._started or self._actions is None:
            raise RuntimeError("call reset() and step_async() before step_wait()")
        raw, reward, terminated, truncated, info = self.venv.step(self._actions)
        self._actions = None
        obs = self._features(raw, range(self.num_envs), step=True)
        dones = terminated | truncated
        infos = self._arm_infos(info, range(self.num_envs))
        for i, d in enumerate(infos):
            d["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        if dones.any():
            ended = np.flatnonzero(dones)
            for i in ended.tolist():
                infos[i]["terminal_observation"] = obs[i].copy()
            new, reset_info = self._new_episodes(dones)
            obs[ended] = new[ended]
            for i, d in zip(ended.tolist(), self._arm_infos(reset_info, ended.tolist()), strict=True):
                self.reset_infos[i] = d
        return obs, reward.astype(np.float32), dones, infos

    def _new_episodes(self, mask: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the arms of ``mask`` on episodes of the pool (their path and payload drawn from each arm's
        generator, as :class:`TrainingPaths` draws them); every arm's observation (features reset for the new)."""
        ids = np.flatnonzero(mask).tolist()
        trajectories: list[Any] = [None] * self.num_envs
        payloads: list[Any] = [None] * self.num_envs
        rngs = self.arms.arm_np_random
        for i in ids:
            drawn = self.pool.draw(rngs[i])  # type: ignore[arg-type]  # made by the vector env's first reset
            trajectories[i], payloads[i] = drawn["trajectory"], drawn["payload_mass"]
        options: dict[str, Any] = {"trajectory": trajectories, "payload_mass": payloads}
        if not mask.all():
            options["reset_mask"] = mask
        raw, info = self.venv.reset(options=options)
        if self.features is not None:
            for i in ids:
                self.features[i].reset()
        return self._features(raw, ids, step=False), info

    def _features(self, raw: np.ndarray, ids: Iterable[int], step: bool) -> np.ndarray:
        """The observation of every arm: ``raw`` itself, or the features of the arms ``ids`` (the others' rows are
        left zero: they are not read)."""
        if self.features is None:
            return np.array(raw, dtype=np.float32)
        out = np.zeros((self.num_envs, self.features[0].size), dtype=np.float32)
        for i in ids:
            out[i] = self.features[i](raw[i], step=step)
        return out

    def _arm_infos(self, info: dict[str, Any], ids: Iterable[int]) -> list[dict[str, Any]]:
        """The info dicts of the arms ``ids``: the vector env's (N, …) arrays' rows of the kept keys."""
        keys = [k for k in info if not k.startswith("_")] if self.info_keys is None else \
            [k for k in self.info_keys if k in info]
        return [{k: _item(info[k][i]) for k in keys} for i in ids]

    # ---- the rest of SB3's VecEnv ----
    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """One value per arm of ``indices``: a setting every arm shares (the settings env's attribute), or the arm's
        ``episode``."""
        ids = self._get_indices(indices)
        if attr_name in PER_ARM_ATTRS:
            return [self.arms.episodes[i] for i in ids]
        value = getattr(self.arms.arm, attr_name)
        return [value for _ in ids]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise NotImplementedError(f"set_attr({attr_name!r}): the arms of a native vector env share one plant whose "
                                  "settings are fixed when it is made; make a new ScaraVecEnv")

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        raise NotImplementedError(f"env_method({method_name!r}): the arms of a native vector env are not envs of "
                                  "their own; use the vector env (ScaraVecEnv.venv)")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        """Arm 0's image (``render_mode="rgb_array"``), the other arms none."""
        image = self.arms.render() if self.render_mode == "rgb_array" else None
        return [image] + [None] * (self.num_envs - 1)


def _item(value: Any) -> Any:
    """A row of an info array as the single env gives it: a copy of an array, a Python scalar of a numpy one."""
    return value.copy() if isinstance(value, np.ndarray) else value.item() if isinstance(value, np.generic) else value
