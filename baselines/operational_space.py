"""Operational-space inverse dynamics control with integral action (report Sect. 6.2.1).

u = B̂(q) y + n̂(q, q̇),  y = J_A⁻¹(q) (ẍ_d + K_D ẋ̃ + K_P x̃ + K_I ∫x̃ dt − J̇_A(q, q̇) q̇),  x̃ = x_d − k(q)
(φ component wrapped), with the nominal B̂, n̂: the integral recovers the steady-state error of the unknown
payload. No joint reference: the controller reads x_d, ẋ_d, ẍ_d of the path directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from baselines.clik import DT as REF_DT
from baselines.controller import Controller, diag4
from scara_gym import dynamics, kinematics
from scara_gym.task import Task


@dataclass
class OperationalSpaceInverseDynamics(Controller):
    name = "os_inverse_dynamics"
    kp: tuple = (1000.0, 1000.0, 8000.0, 200.0)
    ki: tuple = (500.0, 500.0, 1000.0, 100.0)
    kd: tuple = (100.0, 100.0, 300.0, 50.0)

    def reset(self, task: Task) -> None:
        super().reset(task)  # validation, nominal model, period (the joint reference is not used here)
        t = REF_DT * np.arange(len(self._q_d))
        x, xd, xdd = task.trajectory.sample(t)
        self._x_d, self._xd_d, self._xdd_d = x.tolist(), xd.tolist(), xdd.tolist()

    def _reset_state(self) -> None:
        self._kp, self._ki, self._kd = diag4(self.kp, "kp"), diag4(self.ki, "ki"), diag4(self.kd, "kd")
        self.integral = [0.0, 0.0, 0.0, 0.0]

    def torque(self, t, q, qd):
        k = self._index(t)
        xr, vr, ar = self._x_d[k], self._xd_d[k], self._xdd_d[k]
        p = self.params
        x = kinematics.forward_list(q, p)
        xdot = kinematics.jacobian_qd_list(q, qd, p)
        e = [xr[0] - x[0], xr[1] - x[1], xr[2] - x[2], math.remainder(xr[3] - x[3], 2.0 * math.pi)]
        integ = self.integral
        for i in range(4):
            integ[i] += e[i] * self.dt
        jdqd = kinematics.jacobian_dot_qd_list(q, qd, p)
        kp, ki, kd = self._kp, self._ki, self._kd
        r = [ar[i] + kd[i] * (vr[i] - xdot[i]) + kp[i] * e[i] + ki[i] * integ[i] - jdqd[i] for i in range(4)]
        y = kinematics.solve_jacobian_list(q, r, p)
        return dynamics.inverse_dynamics_list(q, qd, y, p)
