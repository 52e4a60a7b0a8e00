"""What the compiled kernels cost a process: compiling them all once (a copy of the packages with no cache), and a
fresh process once the cache exists — importing numba, importing scara_gym and scara_baselines, and the first
steps of the single env with each baseline inside (loading its kernels) — against the same process's wall before
the kernels (the imports of numpy, mujoco and gymnasium alone).

Run: .venv/bin/python benchmarks/compile_cost.py
"""

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("scara_gym", "scara_baselines", "scara_policies", "scara_evals", "scara_training")
PROBE = """
import time
t0 = time.perf_counter()
import numpy, mujoco, gymnasium
t1 = time.perf_counter()
import numba
t2 = time.perf_counter()
import scara_gym, scara_baselines
t3 = time.perf_counter()
env = gymnasium.make("Scara-Track-v0")
env.reset(seed=0); env.step(numpy.zeros(4, numpy.float32))
for name in scara_baselines.names():
    e = gymnasium.make("Scara-Track-v0", inner_controller=scara_baselines.make(name), window=0.01)
    e.reset(seed=0); e.step(numpy.zeros(4, numpy.float32))
t4 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2, t4 - t3)
"""


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for name in PACKAGES:
            shutil.copytree(ROOT / name, Path(tmp) / name, ignore=shutil.ignore_patterns("__pycache__"))
        env = {"PYTHONPATH": tmp, "PATH": "/usr/bin:/bin", "MUJOCO_GL": "egl"}
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "scara_evals.warm"], cwd=tmp, env=env, check=True,
                       stderr=subprocess.DEVNULL)
        print(f"compiling every kernel (python -m scara_evals.warm, no cache): {time.perf_counter() - t0:.1f} s")
        runs = [subprocess.run([sys.executable, "-c", PROBE], cwd=tmp, env=env, check=True, capture_output=True,
                               text=True).stdout.split() for _ in range(5)]
    base, numba_s, ours, first = (min(float(r[i]) for r in runs) for i in range(4))
    print(f"a fresh process with the cache, fastest of 5: numpy+mujoco+gymnasium {base:.2f} s, numba {numba_s:.2f} s, "
          f"scara_gym+scara_baselines {ours:.2f} s, first steps of the env and the 8 baselines {first:.2f} s")
    print(f"what the compiled form adds to a fresh process: {numba_s + ours + first:.2f} s (target <= 3 s, "
          "including the package's own imports and the episodes' set-up)")


if __name__ == "__main__":
    main()
