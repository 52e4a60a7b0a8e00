"""One rollout function for every policy: a baseline controller, a trained model, or any callable.

The rollout logs arrays (time, joint state, tool pose, reference, error, torque, compute time per control step,
clipping, saturation, and the internal state a controller exposes through ``log_state()``); :mod:`scara_evals.metrics`
computes every figure from those arrays only, so training logs and the evaluation can never disagree.

- A :class:`scara_baselines.Controller` runs as the env's inner controller at every physics step (exact float64 torques;
  the action is a zero residual), over several runs at once (:func:`rollout_batch`, one arm per run of the vector
  env) or one run in the single env (:func:`rollout`: the cheaper for one arm, the same log). Its compute time per
  control step is the sum of its calls in that step, divided by the arms.
- Anything with ``predict(obs, deterministic=True)`` (a stable-baselines3 model) or a callable
  ``policy(obs, info) -> action`` runs as the env's policy; its compute time is that of the call.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

import scara_gym  # noqa: F401  (registers the env)
from scara_gym.params import ScaraParams
from scara_gym.tracking import REFERENCE_SLICES


@dataclass
class RolloutLog:
    """Arrays of one episode, one row per control step (row 0: the state after reset)."""

    name: str
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    x: np.ndarray
    x_ref: np.ndarray
    error: np.ndarray  #: x_d − x, φ wrapped
    tau: np.ndarray  #: torque applied during the step that ended at this row (row 0: zeros)
    compute_time: np.ndarray  #: seconds spent in the policy/controller for the step (row 0: nan)
    clipped: np.ndarray
    saturated: np.ndarray  #: physics steps of the control step at which a torque hit its limit
    effort_limits: np.ndarray
    path_duration: float
    knot_times: np.ndarray
    control_dt: float
    physics_dt: float
    payload_mass: float
    diverged: bool
    termination: str  #: why the episode ended early (scara_gym.tracking.TERMINATIONS); "" when it ran to its end
    #: the episode's full length had it not terminated: its control steps × control_dt [s]
    episode_duration: float = math.nan
    reward: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: the controller's ``log_state()`` per row, name → (T, k) (row 0: after reset); empty if it exposes nothing
    internal: dict[str, np.ndarray] = field(default_factory=dict)
    #: per row: is the payload on the tool (``info["carrying"]``; always, but under ``pick_place``)
    carrying: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    #: (pick, place) times of path time [s] of a ``pick_place`` episode, else None
    carry_times: tuple[float, float] | None = None
    #: the joint positions the controllers measured (``info["q"]``: the encoders' motor-side reading under a
    #: drive, else the true ones but for measurement noise) (T, 4); empty if not logged
    q_measured: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    #: the reference's joint velocities q̇_d (T, 4); empty if not logged
    qd_ref: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    #: the simulated robot (its geometry gives the measured tool pose k(q_measured)); None if not logged
    params: ScaraParams | None = None
    #: the episode's drawn drive (:func:`drive_record`), None for ideal drives
    drive: dict | None = None


def _as_policy(policy) -> Callable[[np.ndarray, dict], np.ndarray]:
    if hasattr(policy, "predict"):
        return lambda obs, info: policy.predict(obs, deterministic=True)[0]
    if callable(policy):
        return policy
    raise ValueError(f"policy must be a scara_baselines.Controller, an object with predict(), or a callable "
                     f"policy(obs, info) -> action; got {type(policy).__name__}")


def is_controller(policy) -> bool:
    return all(hasattr(policy, a) for a in ("reset", "torque", "policy")) and getattr(policy, "batched", False)


#: info keys a log keeps, per row (``qd_ref``: q̇_d of ``info["reference"]``)
_LOGGED = ("t", "q", "q_true", "qd_true", "x", "x_ref", "error", "tau", "clipped", "saturated", "carrying", "qd_ref")
_QD_REF = REFERENCE_SLICES["qd_ref"]


def _entry(info: dict, key: str) -> np.ndarray:
    """One logged entry of ``info`` (one arm's or N arms')."""
    return info["reference"][..., _QD_REF].copy() if key == "qd_ref" else info[key]


def _columns(rows: list[dict]) -> dict[str, np.ndarray]:
    """The logged entries of a single env's infos, one array per key (rows stacked)."""
    out = {k: np.array([row[k] for row in rows]) for k in _LOGGED if k != "qd_ref"}
    out["qd_ref"] = np.array([row["reference"] for row in rows])[:, _QD_REF]
    return out


def rollout(policy, seed: int = 0, name: str | None = None, env: gym.Env | None = None,
            reset_options: dict | None = None, mode: str = "inner", **env_kwargs) -> RolloutLog:
    """Run one whole episode of ``policy`` on ``Scara-Track-v0`` (made with ``env_kwargs``) and log it.

    A controller runs as the inner controller (``mode="inner"``: in the single env, the N = 1 form of
    :func:`rollout_batch`, whose log it equals but for the reward's last bit — ``math.exp`` against numpy's) or as
    the policy at ``control_dt`` (``mode="policy"``: reset with the env's task, actions τ/τ_max in float32, through
    :func:`rollout_batch` with one arm).
    """
    if mode not in ("inner", "policy"):
        raise ValueError(f"mode must be 'inner' or 'policy', got {mode!r}")
    if is_controller(policy):
        if env is not None:
            raise ValueError("a Controller runs inside the env it builds: pass env_kwargs, not env")
        if mode == "policy":
            return rollout_batch(policy, [seed], name, [reset_options or {}], mode, **env_kwargs)[0]
        return _inner_rollout(policy, seed, name or getattr(policy, "name", "controller"), reset_options, env_kwargs)
    act = _as_policy(policy)
    env = env if env is not None else gym.make("Scara-Track-v0", **env_kwargs)
    label = name or getattr(policy, "__name__", type(policy).__name__)
    return _episode(env, act, label, seed, reset_options)


def _inner_rollout(controller, seed: int, name: str, reset_options: dict | None, env_kwargs: dict) -> RolloutLog:
    """One arm of ``controller`` as the single env's inner controller, timed and its ``log_state()`` sampled as in
    :func:`rollout_batch` (a Group of one)."""
    from scara_baselines.controller import Group

    group = Group([controller], [[0]])
    env = gym.make("Scara-Track-v0", inner_controller=group, **env_kwargs)
    zero = np.zeros(4, dtype=np.float32)
    return _episode(env, lambda obs, info: zero, name, seed, reset_options, group)


def _episode(env: gym.Env, act, label: str, seed: int, reset_options: dict | None, group=None) -> RolloutLog:
    """Step ``env`` through one whole episode with ``act(obs, info)`` → action, and log it. The compute time of a
    step is that of ``act``, or with ``group`` (the env's inner controller) its controllers' time inside the step;
    their ``log_state()`` is sampled at every step."""
    obs, info = env.reset(seed=seed, options=reset_options)
    internal = _Internal(group) if group is not None else None
    rows, times, rewards = [info], [np.nan], [0.0]
    while True:
        if group is not None:
            group.elapsed[:] = 0.0
        t0 = time.perf_counter()
        a = act(obs, info)
        elapsed = time.perf_counter() - t0
        obs, r, term, trunc, info = env.step(a)
        times.append(elapsed if group is None else float(group.elapsed.sum()))
        rows.append(info)
        rewards.append(float(r))
        if internal is not None:
            internal.sample()
        if term or trunc:
            break
    log = _log(label, _columns(rows), info, env.unwrapped,
               env.unwrapped.episode, np.array(times), np.array(rewards),  # type: ignore[attr-defined]  # a Scara env
               internal.per_arm(1)[0] if internal is not None else None)
    env.close()
    return log


def rollout_batch(controllers, seeds: list[int], names: list[str] | str | None = None,
                  options: list[dict] | None = None, mode: str = "inner", **env_kwargs) -> list[RolloutLog]:
    """One whole episode per seed, all arms in one vector env; a log per arm.

    ``controllers`` is one batched controller for every arm, or one per arm (the same object may drive several
    arms: it is reset with their tasks together). ``options`` holds each arm's reset options (e.g. its payload).
    The compute time of a step is each controller's time in it divided by its number of arms.
    """
    from scara_baselines.controller import Group
    from scara_gym.vector_env import ScaraTrackVectorEnv

    if mode not in ("inner", "policy"):
        raise ValueError(f"mode must be 'inner' or 'policy', got {mode!r}")
    n = len(seeds)
    per_arm = list(controllers) if isinstance(controllers, list | tuple) else [controllers] * n
    if len(per_arm) != n:
        raise ValueError(f"controllers must be one controller or one per seed ({n}), got {len(per_arm)}")
    distinct = list({id(c): c for c in per_arm}.values())
    group = Group(distinct, [[i for i, c in enumerate(per_arm) if c is d] for d in distinct])
    share, owner = np.zeros(n), np.zeros(n, dtype=np.int64)
    for j, ids in enumerate(group.arms):
        share[ids], owner[ids] = 1.0 / len(ids), j
    env = ScaraTrackVectorEnv(n, autoreset_mode="disabled", inner_controller=group if mode == "inner" else None,
                              **env_kwargs)
    zero = np.zeros((n, 4), dtype=np.float32)

    def act(obs: np.ndarray, info: dict) -> np.ndarray:
        group.elapsed[:] = 0.0
        return group.policy(obs, info) if mode == "policy" else zero

    def timed() -> np.ndarray:
        return group.elapsed[owner] * share

    def reset() -> None:
        if mode == "policy":
            group.reset([ep.task for ep in env.episodes])

    return _batch_episodes(env, act, timed, seeds, names, options, per_arm, reset, lambda: _Internal(group))


def rollout_policies(policies: list, seeds: list[int], names: list[str] | str | None = None,
                     options: list[dict] | None = None, **env_kwargs) -> list[RolloutLog]:
    """One whole episode per seed of ``policies[i]`` (one ``policy(obs, info)`` object per arm: each keeps its own
    episode state) on arm i of one vector env of ``env_kwargs`` (a residual policy's base inside, as its
    ``env_kwargs()`` give it); a log per arm, each the one :func:`rollout` writes of that policy in the single env.
    The compute time of a step is the policy's call."""
    from scara_gym.vector_env import ScaraTrackVectorEnv

    n = len(seeds)
    if len(policies) != n:
        raise ValueError(f"policies must hold one policy per seed ({n}), got {len(policies)}")
    acts = [_as_policy(p) for p in policies]
    env = ScaraTrackVectorEnv(n, autoreset_mode="disabled", **env_kwargs)
    elapsed = np.zeros(n)

    def act(obs: np.ndarray, info: dict) -> np.ndarray:
        out = np.zeros((n, 4), dtype=np.float32)
        for i, a in enumerate(acts):
            arm = {k: v[i] for k, v in info.items()}
            t0 = time.perf_counter()
            out[i] = a(obs[i], arm)
            elapsed[i] = time.perf_counter() - t0
        return out

    return _batch_episodes(env, act, elapsed.copy, seeds, names, options, policies, lambda: None, None)


def _batch_episodes(env, act, timed, seeds, names, options, labelled, reset, internal_of) -> list[RolloutLog]:
    """Step the vector ``env`` of len(seeds) arms until every arm's episode ended, ``act(obs, info)`` → actions,
    ``timed()`` → each arm's compute time of the step, ``reset()`` after the env's reset, ``internal_of()`` (after
    it) → the sampler of the controllers' logged state, or None; a log per arm (its label from ``names`` or the
    object of ``labelled`` that drove it)."""
    n = len(seeds)
    obs, info = env.reset(seed=list(seeds), options=_per_arm(options, n))
    reset()
    history = {k: [_entry(info, k)] for k in _LOGGED}
    internal = internal_of() if internal_of is not None else None
    times, rewards, last = [np.full(n, np.nan)], [np.zeros(n)], np.full(n, -1)
    finals: list[dict] = [None] * n  # type: ignore[list-item]  # each set when its arm ends: the loop runs until all have
    while (last < 0).any():
        action = act(obs, info)
        obs, r, term, trunc, info = env.step(action)
        for k in _LOGGED:
            history[k].append(_entry(info, k))
        if internal is not None:
            internal.sample()
        times.append(timed())
        rewards.append(r)
        for i in np.flatnonzero((term | trunc) & (last < 0)).tolist():
            last[i] = len(times) - 1
            finals[i] = {"payload_mass": info["payload_mass"][i], "diverged": info["diverged"][i],
                         "termination": info["termination"][i]}
    stacked = {k: np.stack(v, axis=1) for k, v in history.items()}
    times_a, rewards_a = np.stack(times, axis=1), np.stack(rewards, axis=1)
    labels = names if isinstance(names, list | tuple) else [names] * n
    states: list[dict[str, np.ndarray] | None] = list(internal.per_arm(n)) if internal is not None else [None] * n
    logs = [_log(labels[i] or getattr(labelled[i], "name", None) or getattr(labelled[i], "__name__", "controller"),
                 {k: v[i, :last[i] + 1] for k, v in stacked.items()}, finals[i], env.arm, env.episodes[i],
                 times_a[i, :last[i] + 1], rewards_a[i, :last[i] + 1],
                 _cut(states[i], last[i] + 1)) for i in range(n)]
    env.close()
    return logs


def _cut(state: dict[str, np.ndarray] | None, rows: int) -> dict[str, np.ndarray] | None:
    return None if state is None else {k: v[:rows] for k, v in state.items()}


class _Internal:
    """The ``log_state()`` of a Group's controllers, sampled once per control step; only the controllers that
    expose something (asked once, after reset) are sampled, so the others cost nothing."""

    def __init__(self, group) -> None:
        self.sources = [(c, group.arms[j]) for j, c in enumerate(group.controllers) if _log_state(c)]
        self.rows: list[list[dict[str, np.ndarray]]] = [[] for _ in self.sources]
        self.sample()

    def sample(self) -> None:
        for (c, _), rows in zip(self.sources, self.rows, strict=True):
            rows.append({k: np.array(v) for k, v in _log_state(c).items()})  # a copy: v may be the live state

    def per_arm(self, n: int) -> list[dict[str, np.ndarray]]:
        """Arm i's (T, k) arrays, one per name its controller exposes."""
        out: list[dict[str, np.ndarray]] = [{} for _ in range(n)]
        for (_, arms), rows in zip(self.sources, self.rows, strict=True):
            stacked = {k: np.stack([row[k] for row in rows], axis=1) for k in rows[0]}  # (arms, T, k)
            for local, i in enumerate(arms.tolist()):
                out[i] = {k: v[local] for k, v in stacked.items()}
        return out


def _log_state(controller) -> dict[str, np.ndarray]:
    log_state = getattr(controller, "log_state", None)
    return log_state() if log_state is not None else {}


def _per_arm(options: list[dict] | None, n: int) -> dict | None:
    """Per-arm reset options as the vector env takes them (a list of N values per key)."""
    if not options:
        return None
    if len(options) != n:
        raise ValueError(f"options must hold one dict per seed ({n}), got {len(options)}")
    keys = sorted({k for o in options for k in o})
    return {k: [o.get(k) for o in options] for k in keys} or None


def _log(label: str, rows: dict[str, np.ndarray], final: dict, env, ep, times: np.ndarray,
         rewards: np.ndarray, internal: dict[str, np.ndarray] | None = None) -> RolloutLog:
    tau = rows["tau"].copy()
    tau[0] = 0.0  # the reset applied nothing
    return RolloutLog(
        name=label, t=rows["t"], q=rows["q_true"], qd=rows["qd_true"], x=rows["x"], x_ref=rows["x_ref"],
        error=rows["error"], tau=tau, compute_time=times, clipped=rows["clipped"], saturated=rows["saturated"],
        effort_limits=env.params.effort.copy(), path_duration=ep.trajectory.duration,
        knot_times=ep.trajectory.knot_times.copy(), control_dt=env.control_dt, physics_dt=ep.task.physics_dt,
        payload_mass=float(final["payload_mass"]), diverged=bool(final["diverged"]),
        termination=str(final["termination"]), episode_duration=ep.n_steps * env.control_dt, reward=rewards,
        internal=internal or {}, carrying=rows["carrying"].astype(bool),
        carry_times=None if ep.carry is None else (ep.carry[0] * ep.task.physics_dt, ep.carry[1] * ep.task.physics_dt),
        q_measured=rows["q"], qd_ref=rows["qd_ref"], params=env.params, drive=drive_record(ep.drive),
    )


def drive_record(drawn) -> dict | None:
    """An episode's drawn drive as plain data: the friction factor and the total gain errors ε drawn for it, and
    every field of its ``Drive`` (under ``"drive"``)."""
    if drawn is None:
        return None
    return {"friction_factor": drawn.friction_factor, "gain_error": drawn.gain_error.tolist(),
            "drive": dataclasses.asdict(drawn.drive)}
