"""Wall time of the payload sweep with --workers 1 against --workers 2, measured in the same run.

Run: .venv/bin/python benchmarks/eval_workers.py [--controllers inverse_dynamics,robust,adaptive]
"""

import argparse
import contextlib
import io
import tempfile
import time

from evals import cli


def wall(workers: int, controllers: str) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            code = cli.main(["--scenarios", "sweep", "--controllers", controllers, "--ik", "none", "--no-figures",
                             "--quiet", "--workers", str(workers), "--out", f"{tmp}/out"])
        assert code == 0
        return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--controllers", default="inverse_dynamics,robust,adaptive")
    args = ap.parse_args()
    one = wall(1, args.controllers)
    two = wall(2, args.controllers)
    print(f"payload sweep (7 payloads x {len(args.controllers.split(','))} controllers)")
    print(f"--workers 1: {one:6.1f} s")
    print(f"--workers 2: {two:6.1f} s   speed-up {one / two:.2f}x")


if __name__ == "__main__":
    main()
