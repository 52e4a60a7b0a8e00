"""The learning curves of a method's training seeds on each drive preset: every model its runs evaluated (kept in
RUN/evaluated/step-N/ by `keep_evaluated`) evaluated again on the training's own evaluation runs (the report path
and the held-out paths, whole) on the ``ideal``, ``industrial`` and ``worn`` drives, its learned base identified on
each; per drive and step the IQM over seeds × runs with its 95 % stratified-bootstrap interval (rliable,
scara_evals.statistics). The residual runs at its full authority (g = 1: no commissioning): the curve is what
training made. For docs/training.md#on-the-real-drives.

Run: .venv/bin/python tools/drive_curves.py RUN [RUN ...] [--workers 2]   (`make drive-curves`)
Writes docs/img/drive_curves.png and docs/drive_curves.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DRIVES = ("ideal", "industrial", "worn")
OUT = ROOT / "docs" / "drive_curves.json"
FIGURE = ROOT / "docs" / "img" / "drive_curves.png"


def kept_steps(run: Path) -> dict[int, Path]:
    """Step → the folder of the model evaluated at it (ValueError if the run kept none)."""
    folders = sorted((run / "evaluated").glob("step-*")) if (run / "evaluated").is_dir() else []
    if not folders:
        raise ValueError(f"{run} kept no evaluated models (train it with keep_evaluated = true)")
    return {int(f.name.removeprefix("step-")): f for f in folders}


def evaluate_on(run: Path, drive: str) -> dict[int, list[float]]:
    """Step → the RMS ‖e_p‖ [mm] of each evaluation run of the run's model of that step on ``drive``."""
    from scara_policies import load
    from scara_training.config import TrainConfig
    from scara_training.train import evaluate_policy

    config = dataclasses.replace(TrainConfig.from_run(run / "config.json"), drive=drive, drive_range=None)
    out = {}
    for step, folder in kept_steps(run).items():
        res = evaluate_policy(load(folder), config)
        out[step] = [v["pos_rms_mm"] for v in res.values() if isinstance(v, dict)]
    return out


def curves(runs: list[Path], workers: int) -> dict[str, list[dict]]:
    """Drive → per step (every run has) the IQM [CI] over seeds × evaluation runs."""
    from scara_evals.statistics import interval_estimates

    jobs = [(run, drive) for drive in DRIVES for run in runs]
    with ProcessPoolExecutor(workers) as pool:
        done = list(pool.map(evaluate_on, *zip(*jobs, strict=True)))
    result: dict[str, list[dict]] = {}
    for drive in DRIVES:
        per_run = [d for (r, dr), d in zip(jobs, done, strict=True) if dr == drive]
        steps = sorted(set.intersection(*(set(d) for d in per_run)))
        result[drive] = [{"steps": s, **interval_estimates(np.array([d[s] for d in per_run]))} for s in steps]
    return result


def draw(result: dict[str, list[dict]], seeds: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"ideal": "tab:green", "industrial": "tab:purple", "worn": "tab:red"}
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    for drive, points in result.items():
        steps = [p["steps"] for p in points]
        ax.fill_between(steps, [p["iqm_ci_low"] for p in points], [p["iqm_ci_high"] for p in points], alpha=0.2,
                        color=colours[drive])
        ax.plot(steps, [p["iqm"] for p in points], "-o", color=colours[drive], label=f"{drive} (step 0: its base)")
    ax.set_yscale("log")
    ax.set(xlabel="env steps (10 ms)", ylabel="link-side RMS ‖e_p‖ [mm]",
           title=f"residual-drive, {seeds} seeds, on each drive: IQM and 95 % interval")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args()
    for run in args.runs:
        kept_steps(run)  # every run checked before any work
    result = curves(args.runs, args.workers)
    tmp = OUT.with_suffix(".json.tmp")
    tmp.write_text(json.dumps({"runs": [r.name for r in args.runs], "drives": result}, indent=1) + "\n")
    os.replace(tmp, OUT)  # never a half-written record
    draw(result, len(args.runs), FIGURE)
    print(f"wrote {OUT.relative_to(ROOT)} and {FIGURE.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
