"""What a controller is told about the task, and the interface of a controller the env can run inside itself.

``scara_gym`` knows no controller: the env accepts any object with the :class:`InnerController` interface
(the baselines implement it), resets it with a :class:`Task` and calls it at every physics step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from scara_gym.params import ScaraParams
from scara_gym.trajectory import Trajectory


@dataclass(frozen=True)
class Task:
    """The tracking task as a controller may know it.

    ``params`` is the *nominal* model the controller is allowed to use (by default the bare robot: the payload is
    unknown to it), not the simulated one. Times in seconds.
    """

    trajectory: Trajectory
    params: ScaraParams
    dt: float  #: period at which the controller is called [s]
    physics_dt: float  #: MuJoCo step [s]
    duration: float  #: path duration plus the hold after it [s]
    start_time: float = 0.0  #: time of the episode's first state on the path [s]

    @property
    def n_steps(self) -> int:
        """Controller calls in the episode."""
        return int(round((self.duration - self.start_time) / self.dt))


@runtime_checkable
class InnerController(Protocol):
    """A torque law run by the env at every physics step, underneath the agent's action.

    ``reset(task)`` is called at every env reset (with ``task.dt`` = the physics step); ``__call__(t, q, qd)``
    gets the time [s] and the exact joint state and returns the joint torques/forces (4,) [N m, N m, N, N m].
    The env adds the agent's (residual) action and clips to the effort limits. A controller with
    ``batched = True`` (the baselines) is instead reset with a list of tasks and called with (N,) times and (N, 4)
    states, N = 1 in the single env.
    """

    def reset(self, task: Task) -> None: ...

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray: ...
