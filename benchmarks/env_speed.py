"""Env steps/s of Scara-Track-v0 (gym.make, control_dt = 1 ms, zero action) against raw mj_step/s of the same
model in the same run, and the same ratio for Gymnasium's Reacher-v5 (frame_skip=1) as the peer.

The env runs its compiled step (scara_gym/step_kernel.py) when it is built; the "Python step" row is the same env
with SCARA_GYM_PYTHON_STEP=1, for comparison (both give bit-identical episodes).

Raw stepping replays the same states as the env: it restarts from the env's initial state whenever the env's
episode ended, so both integrate the same motions (a falling quill reaching its joint limit costs more).

Run: .venv/bin/python benchmarks/env_speed.py [--steps N]
"""

import argparse
import copy
import os
import time

import gymnasium as gym
import mujoco
import numpy as np

import scara_gym  # noqa: F401  (registers Scara-Track-v0)
from scara_gym import step_kernel


def env_rate(env, n: int) -> tuple[float, list[int]]:
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    env.reset(seed=0)
    lengths, k = [], 0
    t0 = time.perf_counter()
    for _ in range(n):
        _, _, terminated, truncated, _ = env.step(action)
        k += 1
        if terminated or truncated:
            lengths.append(k)
            k = 0
            env.reset(seed=0)
    elapsed = time.perf_counter() - t0
    lengths.append(k)
    return n / elapsed, lengths


def raw_rate(env, lengths: list[int]) -> float:
    env.reset(seed=0)
    model, data = env.unwrapped.model, env.unwrapped.data
    start = copy.copy(data)
    steps = 0
    t0 = time.perf_counter()
    for length in lengths:
        mujoco.mj_copyData(data, model, start)
        for _ in range(length):
            mujoco.mj_step(model, data)
        steps += length
    return steps / (time.perf_counter() - t0)


def measure(env_id: str, n: int, python_step: bool = False, **kwargs) -> tuple[float, float]:
    if python_step:
        os.environ["SCARA_GYM_PYTHON_STEP"] = "1"
    try:
        env = gym.make(env_id, **kwargs)
    finally:
        os.environ.pop("SCARA_GYM_PYTHON_STEP", None)
    if env_id.startswith("Scara"):
        assert env.unwrapped.compiled_step != python_step or not step_kernel.available()
    env_rate(env, n // 10)  # warm-up (reference tables, caches)
    rate, lengths = env_rate(env, n)
    raw = raw_rate(env, lengths)
    env.close()
    return rate, raw


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=30000)
    args = parser.parse_args()
    step = "compiled step" if step_kernel.available() else "Python step: not compiled!"
    rows = [(f"Scara-Track-v0 ({step})", *measure("Scara-Track-v0", args.steps)),
            ("Scara-Track-v0 (Python step)", *measure("Scara-Track-v0", args.steps, python_step=True)),
            ("Reacher-v5 (frame_skip=1)", *measure("Reacher-v5", args.steps, frame_skip=1))]
    print(f"{'env':<40}{'env steps/s':>14}{'raw mj_step/s':>16}{'ratio':>8}")
    for name, rate, raw in rows:
        print(f"{name:<40}{rate:>14,.0f}{raw:>16,.0f}{rate / raw:>8.2f}")
    ratio_scara, ratio_reacher = rows[0][1] / rows[0][2], rows[2][1] / rows[2][2]
    print(f"\nScara-Track-v0 ratio / Reacher-v5 ratio = {ratio_scara / ratio_reacher:.2f}"
          f"  (target: ratio >= 0.33 and better than Reacher's)")


if __name__ == "__main__":
    main()
