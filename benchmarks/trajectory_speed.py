"""How fast the report's path is sampled: batched (what the env precomputes at reset) and per scalar call.

Run: .venv/bin/python benchmarks/trajectory_speed.py
"""

import time
import timeit

import numpy as np

from scara_gym.trajectory import random_path, report_trajectory


def main() -> None:
    traj = report_trajectory()
    t = np.arange(0.0, traj.duration + 5.0, 0.001)  # 1 kHz over the path and a 5 s hold
    batch = min(timeit.repeat(lambda: traj.sample(t), number=3, repeat=3)) / 3
    joint = min(timeit.repeat(lambda: traj.sample_joint(t), number=2, repeat=3)) / 2
    scalar = min(timeit.repeat(lambda: traj.sample(12.3456), number=500, repeat=3)) / 500
    t0 = time.perf_counter()
    rng = np.random.default_rng(0)
    for _ in range(10):
        random_path(rng)
    rand = (time.perf_counter() - t0) / 10
    print(f"batched sample, {len(t)} times at 1 kHz : {batch * 1e3:7.1f} ms  ({batch / len(t) * 1e6:.2f} µs/sample)")
    print(f"batched joint reference (IK)            : {joint * 1e3:7.1f} ms  ({joint / len(t) * 1e6:.2f} µs/sample)")
    print(f"scalar sample(t)                        : {scalar * 1e6:7.1f} µs/call")
    print(f"random_path (with feasibility checks)   : {rand * 1e3:7.1f} ms/path")


if __name__ == "__main__":
    main()
