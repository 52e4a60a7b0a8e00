"""Operational-space inverse dynamics control with integral action (report Sect. 6.2.1).

u = B̂(q) y + n̂(q, q̇),  y = J_A⁻¹(q) (ẍ_d + K_D ẋ̃ + K_P x̃ + K_I ∫x̃ dt − J̇_A(q, q̇) q̇),  x̃ = x_d − k(q)
(φ component wrapped), with the nominal B̂, n̂: the integral recovers the steady-state error of the unknown
payload. No joint reference: the controller reads x_d, ẋ_d, ẍ_d of the path directly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scara_baselines.controller import (
    ACCELERATION,
    POSITION,
    VELOCITY,
    Controller,
    diag4,
    integrate,
    minus,
    path_table,
    row4,
)
from scara_gym.compiled import jit
from scara_gym.dynamics import inverse_dynamics_of
from scara_gym.kinematics import jacobian_dot_qd, jacobian_qd, pose_of, solve_jacobian
from scara_gym.task import Task
from scara_gym.tracking import wrap


@jit
def _os_inverse_dynamics(q, qd, ref, kp, ki, kd, integral, bound, dt, geom, k, out):
    a1, a2, d0 = geom[0], geom[1], geom[2]
    for i in range(q.shape[0]):
        t1, t2 = q[i, 0], q[i, 1]
        w = row4(qd, i, 0)
        x = pose_of(t1, t2, q[i, 2], q[i, 3], a1, a2, d0)
        d = minus(ref, i, POSITION, x)
        e = (d[0], d[1], d[2], wrap(d[3]))
        integ = integrate(integral, i, e, dt, bound)
        xdot = jacobian_qd(t1, t2, w, a1, a2)
        jdqd = jacobian_dot_qd(t1, t2, w[0], w[1], a1, a2)
        a, v = row4(ref, i, ACCELERATION), row4(ref, i, VELOCITY)
        r = (a[0] + kd[0] * (v[0] - xdot[0]) + kp[0] * e[0] + ki[0] * integ[0] - jdqd[0],
             a[1] + kd[1] * (v[1] - xdot[1]) + kp[1] * e[1] + ki[1] * integ[1] - jdqd[1],
             a[2] + kd[2] * (v[2] - xdot[2]) + kp[2] * e[2] + ki[2] * integ[2] - jdqd[2],
             a[3] + kd[3] * (v[3] - xdot[3]) + kp[3] * e[3] + ki[3] * integ[3] - jdqd[3])
        y = solve_jacobian(t1, t2, r, a1, a2)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = inverse_dynamics_of(t2, w, y, k[i])


@dataclass
class OperationalSpaceInverseDynamics(Controller):
    """The law of the module docstring (report Sect. 6.2.1).

    Assumes: the nominal model (B̂, n̂) and the rigid kinematics k(q), J_A(q) of ``task.params``; the integral takes
    up a constant task-space error; a rigid robot with viscous friction only — no Coulomb friction, elastic joint,
    torque lag, gain error, cogging or delay (a drive's; scara_gym.drive) — and that the state it is given is the
    joints' true one.
    """

    name = "os_inverse_dynamics"
    kp: tuple = (1000.0, 1000.0, 8000.0, 200.0)
    ki: tuple = (500.0, 500.0, 1000.0, 100.0)
    kd: tuple = (100.0, 100.0, 300.0, 50.0)

    def _reference_table(self, task: Task) -> np.ndarray:
        return path_table(task)

    def _allocate(self, n: int) -> None:
        self._kp, self._ki, self._kd = (diag4(g, name) for g, name in
                                        ((self.kp, "kp"), (self.ki, "ki"), (self.kd, "kd")))
        self.integral = np.zeros((n, 4))
        self._unbounded = np.full((n, 4), np.inf)  # no anti-windup clamp

    def _reset_arms(self, arms: np.ndarray) -> None:
        self.integral[arms] = 0.0

    def law(self, q, qd, ref, out) -> None:
        p = self.params
        _os_inverse_dynamics(q, qd, ref, self._kp, self._ki, self._kd, self.integral, self._unbounded, self.dt,
                             np.array([p.a1, p.a2, p.d0]), self.model, out)
