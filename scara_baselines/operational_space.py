"""Operational-space inverse dynamics control with integral action (report Sect. 6.2.1).

u = B̂(q) y + n̂(q, q̇),  y = J_A⁻¹(q) (ẍ_d + K_D ẋ̃ + K_P x̃ + K_I ∫x̃ dt − J̇_A(q, q̇) q̇),  x̃ = x_d − k(q)
(φ component wrapped), with the nominal B̂, n̂: the integral recovers the steady-state error of the unknown
payload. No joint reference: the controller reads x_d, ẋ_d, ẍ_d of the path directly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scara_baselines.clik import DT as REF_DT
from scara_baselines.controller import Controller, diag4, integrate
from scara_gym import dynamics, kinematics
from scara_gym.task import Task
from scara_gym.tracking import error

_PATH_TABLES: dict[tuple, tuple[object, np.ndarray]] = {}


def path_table(task: Task) -> np.ndarray:
    """[x_d, ẋ_d, ẍ_d] (n, 12) of the task's path on the 1 ms grid over its duration (one table per path)."""
    n = int(round(task.duration / REF_DT)) + 1
    key = (task.trajectory.key, n)
    hit = _PATH_TABLES.get(key)
    if hit is None:
        if len(_PATH_TABLES) > 16:
            _PATH_TABLES.clear()
        hit = _PATH_TABLES[key] = (task.trajectory, np.hstack(task.trajectory.sample(REF_DT * np.arange(n))))
    return hit[1]


@dataclass
class OperationalSpaceInverseDynamics(Controller):
    name = "os_inverse_dynamics"
    kp: tuple = (1000.0, 1000.0, 8000.0, 200.0)
    ki: tuple = (500.0, 500.0, 1000.0, 100.0)
    kd: tuple = (100.0, 100.0, 300.0, 50.0)

    def _reference_table(self, task: Task) -> np.ndarray:
        return path_table(task)

    def _allocate(self, n: int) -> None:
        self._kp, self._ki, self._kd = (tuple(diag4(g, name).tolist()) for g, name in
                                        ((self.kp, "kp"), (self.ki, "ki"), (self.kd, "kd")))
        self.integral = np.zeros((n, 4))

    def _reset_arms(self, arms: np.ndarray) -> None:
        self.integral[arms] = 0.0

    def law(self, arm, q, qd, ref, xp):
        p, k = self.params, self._model(arm)
        e = error(ref, kinematics.pose_terms(q, p, xp.sin, xp.cos))
        integ = integrate(self.integral, arm, e, self.dt)
        xdot = kinematics.jacobian_qd_terms(q, qd, p, xp.sin, xp.cos)
        jdqd = kinematics.jacobian_dot_qd_terms(q, qd, p, xp.sin, xp.cos)
        kp, ki, kd = self._kp, self._ki, self._kd
        r = [ref[8 + j] + kd[j] * (ref[4 + j] - xdot[j]) + kp[j] * e[j] + ki[j] * integ[j] - jdqd[j]
             for j in range(4)]
        y = kinematics.solve_jacobian_terms(q, r, p, xp.sin, xp.cos)
        return dynamics.inverse_dynamics_terms(q[1], qd, y, k, xp.sin, xp.cos)
