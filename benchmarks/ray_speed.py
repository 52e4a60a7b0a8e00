"""Wall time on Ray against one machine's plain path, as ratios in one run: two seeds of a small training one after
another (``scara-train --seeds 0-1``) against the same two as tasks on a local Ray of 2 CPUs (``--ray``), the
payload sweep (``scara-eval --scenarios sweep``) with ``--workers 1`` against ``--ray``, and Ray's start-up (import,
``ray.init`` of a new local Ray, the first task's round trip). Each command runs in a fresh process, as a user runs
it; the Ray commands join a local Ray this script starts (so their times hold no start-up: that is the last row).
Prints a markdown table (docs/scale.md#speed).

Run: .venv/bin/python benchmarks/ray_speed.py [--steps 5000] [--controllers pd_gravity,inverse_dynamics] [--tiny]
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: a small training (a few minutes for two seeds here); --tiny: a check that the script works, in seconds
SMALL = ["--eval-every", "2500", "--checkpoint-every", "2500", "--quick-eval", "--n-train-paths", "4", "--no-progress"]
TINY = ["--learning-starts", "50", "--eval-every", "80", "--checkpoint-every", "80", "--quick-eval",
        "--n-train-paths", "1", "--window", "0.5", "--buffer-size", "1000", "--batch-size", "16", "--net", "8",
        "--no-progress"]
STARTUP = """
import time
t0 = time.perf_counter()
import ray
ray.init(address="local", num_cpus=2, include_dashboard=False)
ray.get(ray.remote(lambda: 0).remote())
print(time.perf_counter() - t0)
ray.shutdown()
"""


def wall(argv: list[str]) -> float:
    """Seconds of ``python argv`` in a fresh process of this checkout."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL="egl")
    t0 = time.perf_counter()
    subprocess.run([sys.executable, *argv], check=True, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def startup() -> float:
    """Seconds from ``import ray`` to a new local Ray's first task done, in a fresh process."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", STARTUP], check=True, env=env, capture_output=True, text=True)
    return float(out.stdout.split()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=5000, help="env steps of each seed's training")
    ap.add_argument("--controllers", default="pd_gravity,inverse_dynamics,robust,robust_eps0.001,adaptive,"
                    "os_inverse_dynamics", help="the sweep's controllers")
    ap.add_argument("--tiny", action="store_true", help="160-step trainings: checks that the script runs")
    args = ap.parse_args()
    train = ["-m", "scara_training", "--seeds", "0-1", "--steps", str(160 if args.tiny else args.steps),
             *(TINY if args.tiny else SMALL)]
    sweep = ["-m", "scara_evals", "--scenarios", "sweep", "--ik", "none", "--controllers", args.controllers,
             "--no-figures", "--quiet"]
    with tempfile.TemporaryDirectory(prefix="scara-ray-speed-") as tmp:
        start_s = startup()
        train_here = wall([*train, "--out", f"{tmp}/train-here"])
        sweep_here = wall([*sweep, "--workers", "1", "--out", f"{tmp}/sweep-here"])
        import ray

        address = ray.init(num_cpus=2, include_dashboard=False).address_info["address"]
        try:
            train_ray = wall([*train, "--ray", address, "--out", f"{tmp}/train-ray"])
            sweep_ray = wall([*sweep, "--ray", address, "--out", f"{tmp}/sweep-ray"])
        finally:
            ray.shutdown()
    steps = 160 if args.tiny else args.steps
    n = len(args.controllers.split(","))
    print(f"{time.strftime('%Y-%m-%d')}, {os.cpu_count()} CPUs; each a fresh process; Ray: a local Ray of 2 CPUs "
          "already running\n")
    print("| what | one machine | on Ray | speed-up |")
    print("| --- | --- | --- | --- |")
    print(f"| 2 seeds × {steps} steps (`scara-train --seeds 0-1`) | {train_here:.1f} s one after another | "
          f"{train_ray:.1f} s | {train_here / train_ray:.2f} × |")
    print(f"| payload sweep, {n} controllers (`scara-eval --scenarios sweep`) | {sweep_here:.1f} s (`--workers 1`) | "
          f"{sweep_ray:.1f} s | {sweep_here / sweep_ray:.2f} × |")
    print(f"| Ray's start-up (import, a new local `ray.init`, first task) | — | {start_s:.1f} s = "
          f"{start_s / train_ray:.2f} × the seeds' / {start_s / sweep_ray:.2f} × the sweep's time on Ray | |")


if __name__ == "__main__":
    main()
