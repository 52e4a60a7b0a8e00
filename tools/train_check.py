"""Does a fresh `make train` land where the shipped seeds do? The run's IQM of the link-side RMS [mm] on the
benchmark's held-out industrial paths (``random_industrial``, 20 paths, unknown 1-5 kg payloads, each its own drive
draw; commissioned as the benchmark is) against the range of the five shipped seeds' IQMs on the same runs
(docs/learned_metrics.json, `make benchmark-learned`). Not the same bits: the same quality.

Run: .venv/bin/python tools/train_check.py [RUN] [--json FILE]   (or `make train-check`; RUN: runs/residual-drive)
Exit status 0 if the run's IQM lies in the seeds' range, 1 if not.
"""

import argparse
import json
import re
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENARIO, PATHS, METHOD = "random_industrial", 20, "residual-drive"
METRICS = ROOT / "docs" / "learned_metrics.json"


def iqm(values) -> float:
    """The interquartile mean of ``values``: the benchmark's own (scara_evals.statistics, rliable's IQM)."""
    from scara_evals.statistics import aggregates

    return float(aggregates(np.asarray(values, dtype=float)[:, None])[0])


def shipped_iqms(metrics: Path = METRICS) -> dict[int, float]:
    """Seed → its IQM over the scenario's paths, from the benchmark's metrics."""
    rows = json.loads(metrics.read_text())["scenarios"][SCENARIO]
    seeds: dict[int, list[float]] = {}
    for r in rows:
        m = re.fullmatch(rf"{re.escape(METHOD)}\[(\d+)\]", r["name"])
        if m:
            seeds.setdefault(int(m.group(1)), []).append(r["pos_rms_mm"])
    if not seeds or any(len(v) != PATHS for v in seeds.values()):
        raise ValueError(f"{metrics}: expected {PATHS} {SCENARIO} runs per {METHOD} seed, got "
                         f"{ {k: len(v) for k, v in seeds.items()} }")
    return {k: iqm(v) for k, v in sorted(seeds.items())}


def run_iqm(run: Path) -> float:
    """The run's IQM on the scenario's paths (scara-eval into a folder this tool makes and removes)."""
    from scara_evals import cli

    folder = Path(tempfile.mkdtemp(prefix="scara-train-check-"))
    try:
        out = folder / "eval"
        code = cli.main(["--scenarios", SCENARIO, "--seeds", str(PATHS), "--ik", "none", "--no-figures", "--quiet",
                         "--controllers", "none", "--policy", str(run), "--commission", "--out", str(out),
                         "--workers", "2"])
        if code:
            raise SystemExit(code)
        rows = json.loads((out / "metrics.json").read_text())["scenarios"][SCENARIO]
    finally:
        shutil.rmtree(folder)  # the folder this tool made, nothing else
    return iqm([r["pos_rms_mm"] for r in rows])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", nargs="?", default="runs/residual-drive", help="a training run folder (policy.json)")
    ap.add_argument("--json", default=None, help="also write the result to this file")
    args = ap.parse_args(argv)
    run = Path(args.run)
    if not (run / "policy.json").is_file():
        print(f"train_check: {run} has no policy.json (run `make train` first)", file=sys.stderr)
        return 2
    seeds = shipped_iqms()
    value = run_iqm(run)
    low, high = min(seeds.values()), max(seeds.values())
    within = low <= value <= high
    record = {"run": str(run), "scenario": SCENARIO, "paths": PATHS, "iqm_mm": value,
              "shipped_iqm_mm": {str(k): v for k, v in seeds.items()}, "within": within}
    print(f"{run}: IQM {value:.4f} mm on {PATHS} held-out {SCENARIO} paths; the shipped seeds' "
          f"{low:.4f}-{high:.4f} mm: {'within' if within else 'OUTSIDE'} their range")
    if args.json:
        tmp = Path(args.json).with_suffix(".tmp")
        tmp.write_text(json.dumps(record, indent=1) + "\n")
        tmp.replace(args.json)  # never a half-written record
    return 0 if within else 1


if __name__ == "__main__":
    raise SystemExit(main())
