"""Wall time of ``scara-eval`` runs (the default evaluation and the payload sweep, one worker, no figures; and
``make-eval``: ``scara-eval`` exactly as ``make eval`` runs it, figures and default workers, on a fresh clone of
HEAD, so with no compiled bytecode) with this checkout and, side by side in the same run, with an earlier commit
(``--against REV``: checked out into a temporary git worktree that this script creates, builds in place — its C
extension, or its numba kernels' cache, as its install does — and removes again).

Run: .venv/bin/python benchmarks/eval_speed.py [--against 6ac0478] [--runs default,sweep,make-eval]
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUNS = {
    "default": [],  # every baseline and IK algorithm (and the shipped policies) on the report scenario
    "sweep": ["--scenarios", "sweep", "--ik", "none", "--controllers", "pd_gravity,inverse_dynamics,robust,"
              "robust_eps0.001,adaptive,os_inverse_dynamics"],
    "make-eval": None,  # `make eval`'s own command: the defaults, figures included, default workers
}


def wall(source: Path, args: list[str] | None, workers: int) -> float:
    """Seconds for ``python -m scara_evals`` of the code in ``source`` (a fresh process, as a user runs it);
    ``args`` None: the defaults with figures (``make eval``), on a fresh clone of ``source``."""
    with tempfile.TemporaryDirectory() as tmp:
        if args is None:  # (--workers does not apply: the defaults are the point)
            subprocess.run(["git", "clone", "-q", str(source), f"{tmp}/clone"], check=True)
            source = _built(Path(tmp) / "clone")
        env = dict(os.environ, PYTHONPATH=str(source))
        extra = ["--quiet"] if args is None else [*args, "--no-figures", "--quiet", "--workers", str(workers)]
        module = "scara_evals" if (source / "scara_evals").is_dir() else "evals"  # (its name before c631572)
        cmd = [sys.executable, "-m", module, *extra, "--out", f"{tmp}/out"]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=source, env=env, stdout=subprocess.DEVNULL)
        return time.perf_counter() - t0


def checkout(rev: str, where: Path) -> Path:
    """A worktree of ``rev`` under ``where``, with its optional C extension built in place."""
    path = where / f"scara-gym-{rev}"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(path), rev], check=True)
    return _built(path)


def _built(path: Path) -> Path:
    """``path`` with its compiled code built in place, as its install does: the first version's C extension, or the
    numba kernels' cache (``make``'s ``python -m scara_evals.warm``), the build's seconds printed on stderr."""
    t0 = time.perf_counter()
    if (path / "setup.py").is_file():
        subprocess.run([sys.executable, "setup.py", "-q", "build_ext", "--inplace"], cwd=path, check=True,
                       stdout=subprocess.DEVNULL)
    elif (path / "scara_evals" / "warm.py").is_file():
        subprocess.run([sys.executable, "-m", "scara_evals.warm"], cwd=path, check=True, stderr=subprocess.DEVNULL,
                       env=dict(os.environ, PYTHONPATH=str(path)))
    print(f"(built {path.name} in {time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--against", help="an earlier commit to time side by side")
    ap.add_argument("--runs", default="default,sweep")
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args()
    where = Path(tempfile.mkdtemp(prefix="scara-eval-speed-"))
    old = None
    try:
        old = checkout(args.against, where) if args.against else None
        print(f"{'run':<10}{'this checkout s':>16}" + (f"{args.against + ' s':>16}{'speed-up':>10}" if old else ""))
        for name in args.runs.split(","):
            new_s = wall(ROOT, RUNS[name], args.workers)
            line = f"{name:<10}{new_s:>16.1f}"
            if old is not None:
                old_s = wall(old, RUNS[name], args.workers)
                line += f"{old_s:>16.1f}{old_s / new_s:>10.2f}"
            print(line, flush=True)
    finally:
        if old is not None:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)], check=False)
        shutil.rmtree(where, ignore_errors=True)


if __name__ == "__main__":
    main()
