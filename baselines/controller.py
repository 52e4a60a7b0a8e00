"""The controller interface shared by every baseline.

A controller is reset with the task (the reference path, the *nominal* model it may use, the period at which it
is called) and is then a pure function of its state and of (t, q, q̇):

- as the env's inner controller: ``tau = controller(t, q, qd)`` at every physics step
  (``gym.make("Scara-Track-v0", inner_controller=controller)``; the env calls ``reset``);
- as a Gymnasium policy: ``action = controller.policy(obs, info)`` with ``controller.reset(env.unwrapped.task)``
  after each ``env.reset`` (``evals`` does this); the action is τ / τ_max, clipped to [−1, 1].

Controllers with an internal state (integrators, parameter estimates) advance it by ``task.dt`` per call.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from baselines.clik import DT as CLIK_DT
from baselines.clik import cached_reference
from scara_gym.params import ScaraParams
from scara_gym.task import Task


def diag4(value, name: str) -> tuple[float, float, float, float]:
    """A gain given as one number or four, as a tuple of four positive floats."""
    arr = np.broadcast_to(np.asarray(value, dtype=float), (4,)) if np.ndim(value) == 0 else np.asarray(value, float)
    if arr.shape != (4,) or not np.isfinite(arr).all() or (arr < 0).any():
        raise ValueError(f"{name} must be one non-negative number or four, got {value!r}")
    return tuple(float(v) for v in arr)  # type: ignore[return-value]


@dataclass
class Controller:
    """Base class: subclasses set ``name`` and implement :meth:`torque` (and :meth:`_reset_state` if stateful)."""

    name = "controller"
    #: joint reference of joint-space controllers: the report's "clik2" (2nd-order CLIK) or "closed_form"
    reference: str = "clik2"

    def reset(self, task: Task) -> None:
        if not isinstance(task, Task):
            raise ValueError(f"task must be a scara_gym.Task, got {type(task).__name__}")
        self.task = task
        self.params: ScaraParams = task.params
        self.dt = task.dt
        self._effort = task.params.effort
        self._ref = cached_reference(self.reference, task.trajectory, task.params, task.duration)
        self._q_d = self._ref.q.tolist()
        self._qd_d = self._ref.qd.tolist()
        self._qdd_d = self._ref.qdd.tolist()
        self._ref_dt = CLIK_DT
        self._last = len(self._q_d) - 1
        self._reset_state()

    def _reset_state(self) -> None:
        """Reset integrators and estimates (stateless controllers have none)."""

    def _index(self, t: float) -> int:
        k = int(round(t / self._ref_dt))
        return 0 if k < 0 else (k if k < self._last else self._last)

    def torque(self, t: float, q: list[float], qd: list[float]) -> list[float]:
        raise NotImplementedError

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Joint torques/forces τ (4,) at time t [s] for the state (q, q̇) (the env's inner-controller call)."""
        return np.array(self.torque(t, q.tolist(), qd.tolist()))

    def policy(self, obs: np.ndarray, info: dict) -> np.ndarray:
        """The Gymnasium action for this step: τ / τ_max from the measured state in ``info``."""
        tau = np.array(self.torque(info["t"], info["q"].tolist(), info["qd"].tolist()))
        return np.clip(tau / self._effort, -1.0, 1.0).astype(np.float32)

    def gains(self) -> dict:
        """The controller's gains and options (its dataclass fields)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}
