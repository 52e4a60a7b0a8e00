"""Cost of the closed-form model per call (µs), beside MuJoCo's own evaluation of the same quantities.

Run: .venv/bin/python benchmarks/model_speed.py
"""

import timeit

import mujoco
import numpy as np

from scara_gym import dynamics as dyn
from scara_gym import kinematics as kin
from scara_gym.mjcf import load_model
from scara_gym.params import ScaraParams


def per_call_us(fn, number: int = 20000) -> float:
    return min(timeit.repeat(fn, number=number, repeat=5)) / number * 1e6


def main() -> None:
    p = ScaraParams()
    q, qd, qdd = np.array([0.3, -1.2, 0.6, 0.4]), np.array([0.5, -0.3, 0.1, 0.7]), np.array([1.0, 2.0, -1.0, 0.5])
    model = load_model(p)
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = q, qd
    M = np.zeros((4, 4))

    def numpy_inverse_dynamics():  # the same law written with small numpy arrays, for comparison
        return dyn.inertia(q, p) @ qdd + dyn.coriolis(q, qd, p) @ qd + dyn.friction(qd, p) + dyn.gravity(q, p)

    def mujoco_bias():
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, M)
        return M @ qdd + data.qfrc_bias - data.qfrc_passive

    rows = [
        ("kinematics.forward", lambda: kin.forward(q, p)),
        ("kinematics.jacobian", lambda: kin.jacobian(q, p)),
        ("kinematics.jacobian_dot", lambda: kin.jacobian_dot(q, qd, p)),
        ("kinematics.inverse", lambda: kin.inverse(kin.forward(q, p), p)),
        ("dynamics.inertia", lambda: dyn.inertia(q, p)),
        ("dynamics.inverse_dynamics (plain floats)", lambda: dyn.inverse_dynamics(q, qd, qdd, p)),
        ("B q̈ + C q̇ + F q̇ + g as numpy products", numpy_inverse_dynamics),
        ("dynamics.forward_dynamics", lambda: dyn.forward_dynamics(q, qd, qdd, p)),
        ("dynamics.regressor", lambda: dyn.regressor(q, qd, qd, qdd, p)),
        ("MuJoCo mj_forward + mj_fullM (same τ)", mujoco_bias),
        ("MuJoCo mj_step (raw)", lambda: mujoco.mj_step(model, data)),
    ]
    width = max(len(r[0]) for r in rows)
    print(f"{'call':<{width}}  µs/call")
    results = {}
    for name, fn in rows:
        results[name] = per_call_us(fn)
        print(f"{name:<{width}}  {results[name]:7.2f}")
    ratio = results["B q̈ + C q̇ + F q̇ + g as numpy products"] / results["dynamics.inverse_dynamics (plain floats)"]
    print(f"\nplain-float inverse dynamics is {ratio:.1f}x cheaper than the numpy-array form")


if __name__ == "__main__":
    main()
