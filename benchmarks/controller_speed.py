"""Cost of each baseline controller per call (µs), and the closed-loop rate of env + inverse dynamics against raw
mj_step/s of the same model, measured in the same run.

Closed loop: (a) inverse dynamics as the env's inner controller at 1 kHz with the policy at 10 ms (the residual-RL
set-up), counted in physics steps/s, with the env's compiled step (the default) and its Python step
(SCARA_GYM_PYTHON_STEP=1); (b) inverse dynamics as a Gymnasium policy at control_dt = 1 ms.

Run: .venv/bin/python benchmarks/controller_speed.py
"""

import copy
import os
import time
import timeit

import gymnasium as gym
import mujoco
import numpy as np

import baselines
import scara_gym  # noqa: F401
from baselines import clik


def per_call_us(ctrl, task, n=5000) -> float:
    ctrl.reset(task)
    q, qd = np.array(ctrl._q_d[1000]), np.array(ctrl._qd_d[1000])
    t = 1.0
    return min(timeit.repeat(lambda: ctrl(t, q, qd), number=n, repeat=3)) / n * 1e6


def closed_loop_inner(seconds: float = 10.0, python_step: bool = False) -> float:
    if python_step:
        os.environ["SCARA_GYM_PYTHON_STEP"] = "1"
    try:
        env = gym.make("Scara-Track-v0", inner_controller=baselines.make("inverse_dynamics"), control_dt=0.01)
    finally:
        os.environ.pop("SCARA_GYM_PYTHON_STEP", None)
    env.reset(seed=0)
    zero = np.zeros(4, dtype=np.float32)
    n = int(seconds / 0.01)
    t0 = time.perf_counter()
    for _ in range(n):
        env.step(zero)
    return n * 10 / (time.perf_counter() - t0)


def closed_loop_policy(seconds: float = 10.0) -> float:
    env = gym.make("Scara-Track-v0")
    ctrl = baselines.make("inverse_dynamics")
    obs, info = env.reset(seed=0)
    ctrl.reset(env.unwrapped.task)
    n = int(seconds / 0.001)
    t0 = time.perf_counter()
    for _ in range(n):
        obs, _, _, _, info = env.step(ctrl.policy(obs, info))
    return n / (time.perf_counter() - t0)


def raw_rate(seconds: float = 10.0) -> float:
    env = gym.make("Scara-Track-v0", inner_controller=baselines.make("inverse_dynamics"), control_dt=0.01)
    env.reset(seed=0)
    for _ in range(int(seconds / 0.01)):  # record a realistic trajectory of states, then replay it raw
        env.step(np.zeros(4, dtype=np.float32))
    u = env.unwrapped
    model, data = u.model, u.data
    start = copy.copy(data)
    n = int(seconds / 0.001)
    mujoco.mj_copyData(data, model, start)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, data)
    return n / (time.perf_counter() - t0)


def main() -> None:
    env = gym.make("Scara-Track-v0")
    env.reset(seed=0)
    task = env.unwrapped.task
    clik.cached_reference("clik2", task.trajectory, task.params, task.duration)  # not part of a call
    print(f"{'controller':<22}{'µs/call':>10}")
    for name in baselines.names():
        print(f"{name:<22}{per_call_us(baselines.make(name), task):>10.1f}")
    raw = raw_rate()
    inner = closed_loop_inner()
    inner_py = closed_loop_inner(python_step=True)
    pol = closed_loop_policy()
    print(f"\nraw mj_step/s                                   {raw:>10,.0f}")
    print(f"env + inverse dynamics inner (1 kHz), steps/s   {inner:>10,.0f}   ratio {inner / raw:.2f}")
    print(f"  the same with the Python step, steps/s        {inner_py:>10,.0f}   ratio {inner_py / raw:.2f}")
    print(f"env + inverse dynamics policy (1 kHz), steps/s  {pol:>10,.0f}   ratio {pol / raw:.2f}")
    print("(target: closed-loop >= 1/6 of raw mj_step/s)")


if __name__ == "__main__":
    main()
