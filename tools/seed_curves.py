"""The learning curves of a method's training seeds: at each evaluation step, the IQM over seeds × the evaluation's
runs (the report path and the held-out paths, on the run's drive) with its 95 % stratified-bootstrap interval
(rliable, scara_evals.statistics), for docs/training.md#on-the-real-drives.

Run: .venv/bin/python tools/seed_curves.py [SEED_FOLDER ...] [--out docs/img/drive_learning_curve.png]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from scara_evals.statistics import interval_estimates  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SEEDS = [ROOT / "scara_policies" / "residual-drive-seeds" / f"seed-{k}" for k in range(5)]


def curves(folders: list[Path]) -> list[dict]:
    """Per evaluation step: the IQM [CI] over seeds × evaluation runs of the RMS ‖e_p‖ [mm] (steps every seed has)."""
    evals = [json.loads((f / "eval.json").read_text()) for f in folders]
    steps = sorted(set.intersection(*({e["steps"] for e in ev} for ev in evals)))
    out = []
    for step in steps:
        rows = [next(e for e in ev if e["steps"] == step) for ev in evals]
        names = [k for k, v in rows[0].items() if isinstance(v, dict)]
        grid = np.array([[r[k]["pos_rms_mm"] for k in names] for r in rows])  # seeds × runs
        out.append({"steps": step, **interval_estimates(grid)})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("seeds", nargs="*", type=Path, default=SEEDS)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "img" / "drive_learning_curve.png")
    ap.add_argument("--title", default="residual-drive on the industrial drive: the training's evaluation")
    args = ap.parse_args()
    points = curves(args.seeds)
    steps = [p["steps"] for p in points]
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    ax.fill_between(steps, [p["iqm_ci_low"] for p in points], [p["iqm_ci_high"] for p in points], alpha=0.25,
                    color="tab:purple", label="95 % interval (seeds × paths)")
    runs = f"{len(args.seeds)} seed{'s' * (len(args.seeds) > 1)}"
    ax.plot(steps, [p["iqm"] for p in points], "-o", color="tab:purple", label=f"IQM, {runs}")
    ax.axhline(points[0]["iqm"], color="tab:green", ls="--", label="step 0 (a residual's: its base)")
    ax.set_yscale("log")
    ax.set(xlabel="env steps (10 ms)", ylabel="link-side RMS ‖e_p‖ [mm]",
           title=args.title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    (args.out.with_suffix(".json")).write_text(json.dumps(points, indent=1) + "\n")
    print(f"wrote {args.out} and {args.out.with_suffix('.json')}")


if __name__ == "__main__":
    main()
