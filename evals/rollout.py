"""One rollout function for every policy: a baseline controller, a trained model, or any callable.

The rollout logs arrays (time, joint state, tool pose, reference, error, torque, compute time per control step,
clipping, saturation); :mod:`evals.metrics` computes every figure from those arrays only, so training logs and the
evaluation can never disagree.

- A :class:`baselines.Controller` runs as the env's inner controller at every physics step (exact float64 torques;
  the action is a zero residual). Its compute time per control step is the sum of its calls in that step.
- Anything with ``predict(obs, deterministic=True)`` (a stable-baselines3 model) or a callable
  ``policy(obs, info) -> action`` runs as the env's policy; its compute time is that of the call.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

import scara_gym  # noqa: F401  (registers the env)
from scara_gym.task import Task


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
    termination: str
    reward: np.ndarray = field(default_factory=lambda: np.zeros(0))


class _TimedController:
    """Wraps an inner controller and accumulates the wall time of its calls."""

    def __init__(self, controller) -> None:
        self.controller = controller
        self.elapsed = 0.0

    def reset(self, task: Task) -> None:
        self.controller.reset(task)

    def __call__(self, t, q, qd):
        t0 = time.perf_counter()
        u = self.controller(t, q, qd)
        self.elapsed += time.perf_counter() - t0
        return u


def _as_policy(policy) -> Callable[[np.ndarray, dict], np.ndarray]:
    if hasattr(policy, "predict"):
        return lambda obs, info: policy.predict(obs, deterministic=True)[0]
    if callable(policy):
        return policy
    raise ValueError(f"policy must be a baselines.Controller, an object with predict(), or a callable "
                     f"policy(obs, info) -> action; got {type(policy).__name__}")


def is_controller(policy) -> bool:
    return all(hasattr(policy, a) for a in ("reset", "torque", "policy"))


def rollout(policy, seed: int = 0, name: str | None = None, env: gym.Env | None = None,
            reset_options: dict | None = None, mode: str = "inner", **env_kwargs) -> RolloutLog:
    """Run one whole episode of ``policy`` on ``Scara-Track-v0`` (made with ``env_kwargs``) and log it.

    A controller runs as the inner controller (``mode="inner"``) or as the policy at ``control_dt``
    (``mode="policy"``: reset with the env's task, actions τ/τ_max in float32).
    """
    if mode not in ("inner", "policy"):
        raise ValueError(f"mode must be 'inner' or 'policy', got {mode!r}")
    timer = None
    controller_policy = None
    if is_controller(policy) and mode == "policy":
        controller_policy = policy
        label = name or policy.name
        policy = policy.policy
    if is_controller(policy):
        if env is not None:
            raise ValueError("a Controller runs inside the env it builds: pass env_kwargs, not env")
        timer = _TimedController(policy)
        env = gym.make("Scara-Track-v0", inner_controller=timer, **env_kwargs)
        act = None
        label = name or getattr(policy, "name", "controller")
    else:
        act = _as_policy(policy)
        env = env if env is not None else gym.make("Scara-Track-v0", **env_kwargs)
        if controller_policy is None:
            label = name or getattr(policy, "__name__", type(policy).__name__)
    u = env.unwrapped
    obs, info = env.reset(seed=seed, options=reset_options)
    if controller_policy is not None:
        controller_policy.reset(u.task)
    zero = np.zeros(4, dtype=np.float32)
    rows = [info]
    times = [np.nan]
    rewards = [0.0]
    while True:
        if act is None:
            timer.elapsed = 0.0
            obs, r, term, trunc, info = env.step(zero)
            times.append(timer.elapsed)
        else:
            t0 = time.perf_counter()
            a = act(obs, info)
            times.append(time.perf_counter() - t0)
            obs, r, term, trunc, info = env.step(a)
        rows.append(info)
        rewards.append(r)
        if term or trunc:
            break

    def stack(key):
        return np.array([row[key] for row in rows])

    tau = stack("tau")
    tau[0] = 0.0  # the reset applied nothing
    log = RolloutLog(
        name=label, t=stack("t"), q=stack("q_true"), qd=stack("qd_true"), x=stack("x"), x_ref=stack("x_ref"),
        error=stack("error"), tau=tau, compute_time=np.array(times), clipped=stack("clipped"),
        saturated=stack("saturated"), effort_limits=u.params.effort.copy(),
        path_duration=u.task.trajectory.duration, knot_times=u.task.trajectory.knot_times.copy(),
        control_dt=u.control_dt, physics_dt=u.task.physics_dt,
        payload_mass=float(info["payload_mass"]), diverged=bool(info["diverged"]),
        termination=str(info["termination"]), reward=np.array(rewards),
    )
    env.close()
    return log
