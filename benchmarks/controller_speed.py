"""Cost of each baseline controller per call and per arm (µs, for 1 and 64 arms in one call), and the closed-loop
rate of env + inverse dynamics against raw mj_step/s of the same model, measured in the same run.

Closed loop: (a) inverse dynamics as the single env's inner controller at 1 kHz with the policy at 10 ms (the
residual-RL set-up), counted in physics steps/s; (b) inverse dynamics as a Gymnasium policy at control_dt = 1 ms.
The vector env's closed loop (N arms, batched inverse dynamics inside) is in benchmarks/env_speed.py.

Run: .venv/bin/python benchmarks/controller_speed.py
"""

import copy
import time
import timeit

import gymnasium as gym
import mujoco
import numpy as np

import scara_baselines
import scara_gym  # noqa: F401
from scara_baselines import clik


def per_arm_us(ctrl, task, arms: int, n=2000) -> float:
    """µs per arm of one call for ``arms`` arms on the same task (states 1 s into the reference)."""
    ctrl.reset([task] * arms)
    row = ctrl._rows.tables[0][1000]
    q, qd, t = np.tile(row[0:4], (arms, 1)), np.tile(row[4:8], (arms, 1)), np.full(arms, 1.0)
    return min(timeit.repeat(lambda: ctrl(t, q, qd), number=n, repeat=3)) / n / arms * 1e6


def closed_loop_inner(seconds: float = 10.0) -> float:
    env = gym.make("Scara-Track-v0", inner_controller=scara_baselines.make("inverse_dynamics"), control_dt=0.01)
    env.reset(seed=0)
    zero = np.zeros(4, dtype=np.float32)
    n = int(seconds / 0.01)
    t0 = time.perf_counter()
    for _ in range(n):
        env.step(zero)
    return n * 10 / (time.perf_counter() - t0)


def closed_loop_policy(seconds: float = 10.0) -> float:
    env = gym.make("Scara-Track-v0")
    ctrl = scara_baselines.make("inverse_dynamics")
    obs, info = env.reset(seed=0)
    ctrl.reset(env.unwrapped.task)
    n = int(seconds / 0.001)
    t0 = time.perf_counter()
    for _ in range(n):
        obs, _, _, _, info = env.step(ctrl.policy(obs, info))
    return n / (time.perf_counter() - t0)


def raw_rate(seconds: float = 10.0) -> float:
    env = gym.make("Scara-Track-v0", inner_controller=scara_baselines.make("inverse_dynamics"), control_dt=0.01)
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
    print(f"{'controller':<22}{'µs/call, 1 arm':>16}{'µs/arm, 64 arms':>17}")
    for name in scara_baselines.names():
        one, many = per_arm_us(scara_baselines.make(name), task, 1), per_arm_us(scara_baselines.make(name), task, 64)
        print(f"{name:<22}{one:>16.1f}{many:>17.2f}")
    raw = raw_rate()
    inner = closed_loop_inner()
    pol = closed_loop_policy()
    print(f"\nraw mj_step/s                                   {raw:>10,.0f}")
    print(f"env + inverse dynamics inner (1 kHz), steps/s   {inner:>10,.0f}   ratio {inner / raw:.2f}")
    print(f"env + inverse dynamics policy (1 kHz), steps/s  {pol:>10,.0f}   ratio {pol / raw:.2f}")
    print("(target: closed-loop >= 1/6 of raw mj_step/s)")


if __name__ == "__main__":
    main()
