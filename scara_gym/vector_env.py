"""N arms of ``Scara-Track-v0`` in one process: the env's ``vector_entry_point``.

``gym.make_vec("Scara-Track-v0", num_envs=N, vectorization_mode="vector_entry_point", **kwargs)`` takes every
kwarg of the single env, with the same meaning and checks (it builds one :class:`ScaraTrackEnv` for them, which
also renders arm 0). The arms are stepped by ``mujoco.batch.Batch`` (MuJoCo's batched simulation: state rows that
persist between calls, per-simulation model fields for the payload and friction, its own thread pool) — the
physics loop runs in MuJoCo's compiled code; the task (:mod:`scara_gym.tracking`), the actuation and a batched
inner controller run over (N, …) arrays in between.

- **Seeds**: ``reset(seed=s)`` seeds arm i with s + i (Gymnasium's ``SyncVectorEnv`` convention), so arm i's
  episode equals the single env's after ``reset(seed=s + i)``; a list gives each arm its seed.
- **Per-arm options**: a reset option given as a list of N values sets each arm's (``payload_mass=[…]``,
  ``trajectory=[…]``); ``reset_mask`` (N,) bool resets only those arms.
- **Autoreset**: ``autoreset_mode="next_step"`` (Gymnasium's default): the step after an arm's episode ended
  resets it, ignores its action and returns its first observation with reward 0. ``"same_step"``: the step in
  which an arm's episode ends resets it and returns its new first observation and reset info, that step's reward
  and flags, and the last observation and info in ``info["final_obs"]`` / ``info["final_info"]`` (Gymnasium
  1.x's layout, as ``SyncVectorEnv`` builds them). ``"disabled"``: an arm that ended stays still until
  ``reset(options={"reset_mask": …})``.
- **Info**: every key of :data:`scara_gym.tracking.INFO_KEYS` as an (N, …) array, with Gymnasium's ``_key`` masks.
- **Disturbances** (:mod:`scara_gym.disturbances`) are per arm: each arm's payload picks and places, its drive
  (delay FIFO, noise stream), its randomised masses, inertias, armature and damping (per-simulation model fields)
  and its force pulse (its own ``xfrc_applied`` row).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from scara_gym import actuation, episode
from scara_gym.env import ScaraTrackEnv, _batched
from scara_gym.plant import Plant
from scara_gym.tracking import (
    DRIVE_INFO_KEYS,
    INFO_KEYS,
    RECORD_SLICES,
    REWARD_EFFORT,
    REWARD_ORIENTATION,
    REWARD_POSITION,
    observe,
)
from scara_gym.tracking import info as tracking_info
from scara_gym.validation import is_seed

_TAU = RECORD_SLICES["tau"]

MAX_ARMS = 65_536
_AUTORESET = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP,
              "disabled": AutoresetMode.DISABLED}


def default_threads(num_envs: int) -> int:
    """MuJoCo threads for N arms: the caller's alone below 8 arms, else every CPU (0) — what measures fastest
    here (benchmarks/env_speed.py)."""
    return 1 if num_envs < 8 else 0


class ScaraTrackVectorEnv(VectorEnv):
    """N SCARA arms tracking paths; see the module docstring and ``docs/env.md``."""

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, nthread: int | None = None, autoreset_mode: str = "next_step",
                 **kwargs: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or not 1 <= num_envs <= MAX_ARMS:
            raise ValueError(f"num_envs must be a whole number in [1, {MAX_ARMS}], got {num_envs!r}")
        if autoreset_mode not in _AUTORESET and autoreset_mode not in _AUTORESET.values():
            raise ValueError(f"autoreset_mode must be one of {list(_AUTORESET)}, got {autoreset_mode!r}")
        if kwargs.get("render_mode") in ("human", "rgb_array_list"):
            raise ValueError(f"render_mode={kwargs['render_mode']!r} is not supported by the vector env; use "
                             "'rgb_array' (arm 0)")
        if kwargs.get("inner_controller") is not None and not _batched(kwargs["inner_controller"]):
            raise ValueError("the vector env needs a batched inner controller (batched = True, called with (N,) "
                             "times and (N, 4) states), e.g. a scara_baselines.Controller")
        self.arm = ScaraTrackEnv(**kwargs)  # every kwarg checked once; the settings of all arms; renders arm 0
        self.num_envs = int(num_envs)
        self.nthread = default_threads(self.num_envs) if nthread is None else _threads(nthread)
        self.autoreset_mode = _AUTORESET.get(autoreset_mode, autoreset_mode)
        self.metadata = dict(self.metadata, autoreset_mode=self.autoreset_mode,
                             render_fps=self.arm.metadata["render_fps"])
        self.render_mode = self.arm.render_mode
        self.single_observation_space = self.arm.observation_space
        self.single_action_space = self.arm.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.plant = Plant(self.arm.params, self.arm.disturbances, self.num_envs, self.nthread, drive=self.arm.drive)
        n = self.num_envs
        self._rngs: list[np.random.Generator | None] = [None] * n
        # every arm's episode is drawn at its reset, before anything reads it
        self.episodes: list[episode.Episode] = [None] * n  # type: ignore[list-item]
        self._k = np.zeros(n, dtype=np.int64)
        self._n_steps = np.zeros(n, dtype=np.int64)
        self._clip_count = np.zeros(n, dtype=np.int64)
        self._tau = np.zeros((n, 4))
        self._ended = np.ones(n, dtype=bool)
        self._last_code = np.zeros(n, dtype=np.int64)  # each arm's last termination code
        self._measured = np.zeros((n, 8))  # each arm's last measured (q, q̇), with measurement noise
        self._started = False
        keys = [k for k, _ in INFO_KEYS] + (list(DRIVE_INFO_KEYS) if self.arm.drive is not None else [])
        self._masks = {"_" + k: np.ones(n, dtype=bool) for k in keys}
        self._references = episode.ReferenceCache(size=max(8, min(n, 64)))

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return self.arm.control_dt

    @property
    def inner_controller(self):
        return self.arm.inner_controller

    @property
    def arm_np_random(self) -> tuple[np.random.Generator | None, ...]:
        """Each arm's generator (None before its first reset), from which its episodes are drawn: what the single
        env's ``np_random`` is to arm i, so that reset options drawn from it (a training pool's path and payload)
        are drawn as a wrapper of the single env draws them."""
        return tuple(self._rngs)

    # ---- reset ----
    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        if options is not None and not isinstance(options, dict):
            raise ValueError(f"options must be a dict of reset options or None, got {type(options).__name__}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        ids = np.arange(self.num_envs) if mask is None else np.flatnonzero(_mask(mask, self.num_envs))
        if not self._started and len(ids) < self.num_envs:
            raise ValueError("the first reset must reset every arm: options['reset_mask'] only after it")
        per_arm = self._arm_options(options)
        seeds = _seeds(seed, self.num_envs)
        for i in ids.tolist():
            if seeds[i] is not None or self._rngs[i] is None:
                self._rngs[i], _ = gym.utils.seeding.np_random(seeds[i])
        self._reset_arms(ids, per_arm)
        self._started = True
        self._fresh = np.zeros(self.num_envs, bool)
        self._fresh[ids] = True
        return self._observe(None, np.zeros(self.num_envs, np.int64), np.zeros(self.num_envs, np.int64),
                             np.zeros(self.num_envs, np.int64))

    def _arm_options(self, options: dict[str, Any]) -> list[dict[str, Any]]:
        """Reset options per arm (a list of N values is one per arm), each checked before anything changes."""
        n = self.num_envs
        out: list[dict[str, Any]] = [{} for _ in range(n)]
        for key, value in options.items():
            if isinstance(value, list | tuple) and key in episode.RESET_OPTIONS:
                if len(value) != n:
                    raise ValueError(f"options[{key!r}] must hold one value per arm ({n}), got {len(value)}")
                for i in range(n):
                    out[i][key] = value[i]
            else:
                for i in range(n):
                    out[i][key] = value
        return [episode.check_options(o, self.arm.settings) for o in out]

    def _reset_arms(self, ids: np.ndarray, options: list[dict[str, Any]]) -> None:
        if len(ids) == 0:
            return
        self._ended[ids] = True  # a reset that fails leaves these arms needing a reset
        for i in ids.tolist():
            self.episodes[i] = episode.draw(self.arm.settings, self._rngs[i], options[i], self._references)
        self.plant.reset(ids, [self.episodes[i] for i in ids.tolist()])
        inner = self.inner_controller
        if inner is not None:
            tasks = [self.episodes[i].controller_task for i in ids.tolist()]
            full = not self._started or len(ids) == self.num_envs
            inner.reset(tasks, arms=None if full else ids)
        self._k[ids] = 0
        self._clip_count[ids] = 0
        self._tau[ids] = 0.0
        self._n_steps[ids] = [self.episodes[i].n_steps for i in ids.tolist()]
        self._per_arm = self._episode_arrays()
        self._ended[ids] = False
        if 0 in ids:
            self.arm.episode, self.arm.task = self.episodes[0], self.episodes[0].task
            self.arm._trace = [] if self.render_mode is not None else None

    def _episode_arrays(self) -> dict[str, Any]:
        """What the episodes give every step: start times, payloads, friction factors, one shared reference."""
        eps = self.episodes
        tables = [ep.reference for ep in eps]
        out = {"start": np.array([ep.start_time for ep in eps]), "payload": np.array([ep.payload_mass for ep in eps]),
               "friction": np.array([ep.friction_scale for ep in eps]), "tables": tables,
               "shared": tables[0] if all(t is tables[0] for t in tables) else None}
        drawn = [ep.drive for ep in eps if ep.drive is not None]
        if len(drawn) == len(eps):  # under a drive: its draws, reported at every step
            out["drive_friction"] = np.array([d.friction_factor for d in drawn])
            out["drive_gain_error"] = np.stack([d.gain_error for d in drawn])
        return out

    def _reference_rows(self) -> np.ndarray:
        shared = self._per_arm["shared"]
        if shared is not None:
            return shared[self._k]
        return np.stack([tab[k] for tab, k in zip(self._per_arm["tables"], self._k.tolist(), strict=True)])

    # ---- step ----
    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        a, tau, clipped, at_limit = actuation.clip(actions, self.num_envs, self.arm.params.effort)
        ended = self._ended.any()
        resetting = self._ended.copy() if ended and self.autoreset_mode == AutoresetMode.NEXT_STEP else \
            np.zeros_like(self._ended)
        active = ~self._ended
        if ended:
            a[~active] = 0.0
            clipped[~active] = 0
        self._clip_count += clipped
        failed = np.zeros(self.num_envs, np.int64)
        if self.inner_controller is None:
            saturated = self._step_open(tau, active, at_limit)
        else:
            saturated = self._step_inner(a, active, failed)
        self._k += active
        self._fresh = resetting
        if ended and resetting.any():
            self._reset_arms(np.flatnonzero(resetting), [{} for _ in range(self.num_envs)])
        obs, reward, terminated, truncated, info = self._outcome(a, clipped, saturated, failed, active)
        self._ended |= terminated | truncated
        if self.autoreset_mode == AutoresetMode.SAME_STEP and self._ended.any():
            obs, info = self._reset_in_step(obs, info)
        return obs, reward, terminated, truncated, info

    def _reset_in_step(self, obs: np.ndarray, info: dict[str, Any]) -> tuple[np.ndarray, dict[str, Any]]:
        """``"same_step"`` autoreset: the arms that ended reset now; their new first observation and reset info
        replace the step's, which go to ``info["final_obs"]`` (an object array, None for the other arms) and
        ``info["final_info"]`` (the step's info keys, zero for the other arms), each with its ``_`` mask."""
        ended = self._ended.copy()
        ids = np.flatnonzero(ended)
        final_obs = np.full(self.num_envs, None, dtype=object)
        for i in ids.tolist():
            final_obs[i] = obs[i].copy()
        final_info = _rows_of(info, ended)
        trace = self.arm._trace
        drawn = 0 if trace is None or ended[0] else len(trace)  # arm 0's trace has this step's point already
        self._reset_arms(ids, [{} for _ in range(self.num_envs)])
        self._fresh = ended
        zeros = np.zeros(self.num_envs, np.int64)
        new_obs, new_info = self._observe(None, zeros, zeros, zeros)
        if trace is not None and drawn:
            del trace[drawn:]
        obs = np.where(ended[:, None], new_obs, obs)
        info = {k: v if k.startswith("_") else _merge(ended, new_info[k], v) for k, v in info.items()}
        self._fresh = np.zeros(self.num_envs, bool)
        return obs, {**info, "final_obs": final_obs, "_final_obs": ended.copy(), "final_info": final_info,
                     "_final_info": ended.copy()}

    def _step_open(self, tau: np.ndarray, active: np.ndarray, at_limit: np.ndarray) -> np.ndarray:
        applied = self.plant.hold(tau, self.arm.substeps, None if active.all() else active)
        self._tau[active] = applied[active]
        return self.arm.substeps * (active & at_limit)

    def _step_inner(self, a: np.ndarray, active: np.ndarray, failed: np.ndarray) -> np.ndarray:
        t0 = self._per_arm["start"] + self._k * self.dt
        return self.plant.run_law(self.inner_controller, a * self.arm.residual, self.arm.residual_bound, t0,
                                  self.arm.substeps, None if active.all() else active, failed, self._tau)

    # ---- observe ----
    def _observe(self, a, clipped, saturated, failed):
        """(obs, info) of every arm at its current state."""
        obs, _, _, _, info = self._outcome(a, clipped, saturated, failed, np.zeros(self.num_envs, bool))
        return obs, info

    def _outcome(self, a, clipped, saturated, failed, stepped: np.ndarray):
        arm, fresh = self.arm, self._fresh
        warned = self.plant.warned()
        draw = stepped | fresh  # an arm standing still after its end keeps its last measurement
        noise = self._noise(draw) if arm.noisy else None
        out = observe(arm.tracking, self.plant.q_true, self.plant.qd_true, self._reference_rows(), a, failed,
                      self._tau, warned, stepped, noise, arm._stds, draw, self._measured, self.plant.seen)
        s, clip_count = out.scalars, self._clip_count.copy()
        reward = s[:, REWARD_POSITION] + s[:, REWARD_ORIENTATION] + s[:, REWARD_EFFORT]
        if not stepped.all():  # arms that were reset or stand still: nothing applied, nothing earned
            still = ~stepped & ~fresh  # ended and not reset ("disabled" autoreset): they keep their last outcome
            out.code[:] = np.where(still, self._last_code, out.code)
            kept = still & (out.code != 0)  # their observation clipped as when they ended
            if kept.any():
                out.obs[kept] = np.clip(out.obs[kept], *arm.tracking.bounds)
            reward = np.where(stepped, reward, 0.0)
            s[~(stepped | fresh), REWARD_POSITION:REWARD_EFFORT] = 0.0
            s[~stepped, REWARD_EFFORT] = 0.0
            out.buffer[~stepped, _TAU] = 0.0
            clipped, saturated = np.where(stepped, clipped, 0), np.where(stepped, saturated, 0)
        self._last_code = out.code
        obs = out.obs
        per_arm = self._per_arm
        info = tracking_info(out, per_arm["start"] + self._k * self.dt, (clipped, clip_count, saturated),
                             (per_arm["payload"].copy(), per_arm["friction"].copy(), self.plant.carrying.copy()))
        if self.plant.train is not None:
            info["drive_friction"] = per_arm["drive_friction"].copy()
            info["drive_gain_error"] = per_arm["drive_gain_error"].copy()
        terminated = (out.code != 0) & stepped
        truncated = ~terminated & stepped & (self._k >= self._n_steps)
        self._trace_arm0(info["x"])
        return obs, reward, terminated, truncated, {**info, **self._masks}

    def _noise(self, draw: np.ndarray) -> np.ndarray:
        """Standard normal draws (N, 8) of the arms that ``draw`` (each from its own generator, as the single env
        draws them; the other rows are not read)."""
        noise = np.zeros((self.num_envs, 8))
        for i in np.flatnonzero(draw).tolist():
            noise[i] = self._rngs[i].normal(0.0, 1.0, 8)  # type: ignore[union-attr]  # every arm's is seeded at reset
        return noise

    # ---- rendering ----
    def _trace_arm0(self, x: np.ndarray) -> None:
        arm = self.arm
        if arm._trace is not None and self._k[0] % arm._trace_every == 0:
            arm._trace.append(x[0, :3].copy())

    def render(self) -> np.ndarray | None:  # type: ignore[override]  # arm 0's image, not a tuple of the N arms
        """An RGB image of arm 0 (``render_mode="rgb_array"``), its path and its trace."""
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None")
            return None
        self.plant.copy_arm(0, self.arm.data)
        return self.arm._render_rgb()

    def close(self, **kwargs: Any) -> None:
        self.arm.close()

def _merge(rows: np.ndarray, new: np.ndarray, old: np.ndarray) -> np.ndarray:
    """``new`` in the arms ``rows`` (N,) bool, ``old`` in the others (a fresh array)."""
    out = old.copy()
    out[rows] = new[rows]
    return out


def _rows_of(info: dict[str, Any], rows: np.ndarray) -> dict[str, Any]:
    """``info`` kept in the arms ``rows`` only, as Gymnasium's ``VectorEnv._add_info`` builds a ``final_info``: each
    key's rows elsewhere zero (None for an object array), each mask ``_key`` = ``rows``."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if key.startswith("_"):
            continue
        kept = np.full_like(value, None) if value.dtype == object else np.zeros_like(value)
        kept[rows] = value[rows]
        out[key], out["_" + key] = kept, rows.copy()
    return out


def _threads(value) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise ValueError(f"nthread must be a whole number >= 0 (0: every CPU), got {value!r}")
    return int(value)


def _seeds(seed, n: int) -> list[int | None]:
    """Per-arm seeds: None, s (arm i gets s + i) or one non-negative int (or None) per arm; checked up front."""
    if seed is None:
        return [None] * n
    if is_seed(seed):
        return [int(seed) + i for i in range(n)]
    if isinstance(seed, str | bytes) or not hasattr(seed, "__len__"):
        raise ValueError(f"seed must be None, a non-negative int or one per arm ({n}), got {seed!r}")
    seeds = list(seed)
    if len(seeds) != n or not all(s is None or is_seed(s) for s in seeds):
        raise ValueError(f"seed must be None, a non-negative int or one seed per arm ({n}), got {seed!r}")
    return [None if s is None else int(s) for s in seeds]


def _mask(mask, n: int) -> np.ndarray:
    arr = np.asarray(mask)
    if arr.shape != (n,) or arr.dtype != bool:
        raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},), got {mask!r}")
    return arr
