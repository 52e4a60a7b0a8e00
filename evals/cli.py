"""``scara-eval`` (and ``python -m evals``): run baselines, IK algorithms and policies over scenarios.

With no arguments: every baseline and every IK algorithm on the ``report`` scenario; prints the tables, writes
``metrics.json``, ``metrics.csv``, ``report.md`` and figures to a new folder. The folder is assembled under a
temporary name and renamed at the end, so an interrupted run leaves no half-written results.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import baselines
from baselines.clik import ALGORITHMS
from evals.runner import Job, mean_over_seeds, run_jobs, summarise
from evals.scenarios import SCENARIOS, jobs_for

#: Trained policies shipped in the repository, listed beside the baselines when present (and SB3 is installed).
SHIPPED_POLICIES = {"residual-id": Path(__file__).resolve().parents[1] / "policies" / "residual-id"}


def shipped_policies() -> dict[str, Path]:
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:  # pragma: no cover - without the [train] extra
        return {}
    return {name: p for name, p in SHIPPED_POLICIES.items() if (p / "model.zip").is_file()}


CONTROLLER_COLUMNS = (
    ("name", "controller", "{}"), ("pos_rms_mm", "RMS ‖e‖ mm", "{:.4f}"), ("pos_max_mm", "max ‖e‖ mm", "{:.4f}"),
    ("steady_state_mm", "steady mm", "{:.2e}"), ("ori_rms_mrad", "RMS φ mrad", "{:.4f}"),
    ("tau_peak_theta1", "peak τ1", "{:.1f}"), ("tau_peak_theta2", "peak τ2", "{:.1f}"),
    ("tau_peak_d3", "peak f3", "{:.1f}"), ("tau_peak_theta4", "peak τ4", "{:.2f}"),
    ("saturation_fraction", "sat %", "{:.1%}"), ("chattering_per_s", "TV τ /s", "{:.0f}"),
    ("compute_mean_us", "µs/step", "{:.1f}"), ("compute_p99_us", "p99 µs", "{:.1f}"),
)
IK_COLUMNS = (
    ("name", "IK algorithm", "{}"), ("task", "task", "{}"), ("pos_max_mm_during", "max ‖e‖ mm (path)", "{:.2e}"),
    ("pos_rms_mm_during", "RMS mm (path)", "{:.2e}"), ("ori_max_mrad_during", "max φ mrad (path)", "{:.2e}"),
    ("pos_max_mm_after", "max mm (after)", "{:.2e}"), ("pos_final_mm", "final mm", "{:.1e}"),
)


def _fmt(fmt: str, value: Any) -> str:
    if isinstance(value, float) and math.isnan(value):
        return "—"
    try:
        return fmt.format(value)
    except (ValueError, TypeError):
        return str(value)


def table(rows: list[dict], columns=CONTROLLER_COLUMNS, markdown: bool = True) -> str:
    head = [c[1] for c in columns]
    body = [[_fmt(c[2], r.get(c[0], math.nan)) for c in columns] for r in rows]
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(b) + " |" for b in body]
        return "\n".join(lines)
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True))]
    lines += ["  ".join(v.ljust(w) for v, w in zip(b, widths, strict=True)) for b in body]
    return "\n".join(lines)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="scara-eval", description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default="all", help="comma list or 'all'/'none' "
                    f"({', '.join(baselines.names() + list(SHIPPED_POLICIES))})")
    ap.add_argument("--ik", default="all", help=f"comma list or 'all'/'none' ({', '.join(ALGORITHMS)})")
    ap.add_argument("--scenarios", default="report", help=f"comma list or 'all' ({', '.join(SCENARIOS)})")
    ap.add_argument("--policy", action="append", default=[], help="a trained policy (SB3 .zip or a training run "
                    "folder); repeatable")
    ap.add_argument("--seeds", type=int, default=None, help="seeds per multi-seed scenario (default: the scenario's)")
    ap.add_argument("--out", default=None, help="output folder (default: results/eval-<time>); must not exist")
    ap.add_argument("--force", action="store_true", help="overwrite an existing output folder")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="parallel worker processes")
    ap.add_argument("--no-figures", dest="figures", action="store_false", help="skip the PNG figures")
    ap.add_argument("--video", action="store_true", help="also record an MP4 of each controller on the report path")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap.parse_args(argv)


def _select(value: str, valid: list[str], what: str) -> list[str]:
    if value == "all":
        return list(valid)
    if value in ("none", ""):
        return []
    names = [v.strip() for v in value.split(",") if v.strip()]
    bad = [n for n in names if n not in valid]
    if bad:
        raise SystemExit(f"scara-eval: unknown {what} {', '.join(map(repr, bad))}; valid: {', '.join(valid)}")
    return names


def build_jobs(args: argparse.Namespace) -> list[Job]:
    shipped = shipped_policies()
    controllers = _select(args.controllers, baselines.names() + list(shipped), "controller")
    policies = [str(shipped[c]) for c in controllers if c in shipped] + list(args.policy)
    controllers = [c for c in controllers if c not in shipped]
    iks = _select(args.ik, list(ALGORITHMS), "IK algorithm")
    scenarios = _select(args.scenarios, list(SCENARIOS), "scenario")
    for p in args.policy:
        if not Path(p).exists():
            raise SystemExit(f"scara-eval: policy file {p!r} does not exist")
    jobs = [Job("ik", name, keep_log=True) for name in iks]
    for scenario in scenarios:
        for run in jobs_for(scenario, args.seeds):
            keep = scenario == "report"
            for name in controllers:
                jobs.append(Job("controller", name, scenario, run["seed"], run["env"], run["mode"], run["payload"],
                                keep_log=keep))
            for p in policies:
                jobs.append(Job("policy", p, scenario, run["seed"], run["env"], "policy", run["payload"],
                                keep_log=keep))
    if not jobs:
        raise SystemExit("scara-eval: nothing to run (no controller, IK algorithm or policy selected)")
    return jobs


def write_results(folder: Path, summary: dict, logs: dict, args: argparse.Namespace, elapsed: float) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "metrics.json", "w") as f:
        json.dump({"scenarios": summary["scenarios"], "ik": summary["ik"], "elapsed_s": elapsed,
                   "args": vars(args)}, f, indent=1, default=float)
    rows = [dict(m, kind="controller") for ms in summary["scenarios"].values() for m in ms]
    rows += [dict(m, kind="ik", scenario="report") for m in summary["ik"]]
    keys = sorted({k for r in rows for k in r if not isinstance(r[k], list)})
    with open(folder / "metrics.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    md = ["# scara-eval report", "", f"Wall time {elapsed:.1f} s, {args.workers} worker(s).", ""]
    for scenario, ms in summary["scenarios"].items():
        md += [f"## Scenario `{scenario}`", "", SCENARIOS[scenario]["description"] + ".", ""]
        if SCENARIOS[scenario].get("payloads"):
            md += [table(sorted(ms, key=lambda m: (m["name"], m["payload_mass"])),
                         (("payload_mass", "payload kg", "{:g}"),) + CONTROLLER_COLUMNS), ""]
        else:
            md += [table(mean_over_seeds(ms) if SCENARIOS[scenario]["seeds"] > 1 else ms), ""]
    if summary["ik"]:
        md += ["## IK algorithms (report's path, 50 s)", "", table(summary["ik"], IK_COLUMNS), ""]
    if args.figures:
        md += ["## Figures", ""] + [f"![{p.stem}]({p.name})" for p in sorted(folder.glob("*.png"))]
    (folder / "report.md").write_text("\n".join(md) + "\n")


def make_figures(folder: Path, summary: dict, logs: dict) -> None:
    from evals import plots

    report_logs = {name: log for (scenario, name), log in logs.items() if scenario == "report" and "tau" in log}
    for name, log in report_logs.items():
        plots.controller_figure(name, log, folder / f"controller_{name}.png")
    if report_logs:
        plots.error_comparison(report_logs, folder / "compare_error.png")
    if "sweep" in summary["scenarios"]:
        plots.payload_sweep(summary["scenarios"]["sweep"], folder / "compare_payload_sweep.png")
    plots.manipulability_ellipsoids(folder / "manipulability.png")


def make_videos(folder: Path, controllers: list[str]) -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    import gymnasium as gym
    import numpy as np

    from scara_gym.rendering import record_episode

    zero = np.zeros(4, dtype=np.float32)

    for name in controllers:
        ctrl = baselines.make(name)
        env = gym.make("Scara-Track-v0", inner_controller=ctrl, control_dt=0.04, render_mode="rgb_array",
                       width=640, height=480)
        record_episode(env, lambda obs, info: zero, folder / f"video_{name}.mp4", fps=25, max_frames=2000)
        env.close()


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.workers < 1:
        raise SystemExit("scara-eval: --workers must be >= 1")
    out = Path(args.out) if args.out else Path("results") / time.strftime("eval-%Y%m%d-%H%M%S")
    if out.exists() and not args.force:
        print(f"scara-eval: output folder {out} exists (use --force to overwrite, or --out another)", file=sys.stderr)
        return 1
    jobs = build_jobs(args)
    t0 = time.perf_counter()
    results, logs = [], {}
    bar = None
    if not args.quiet:
        try:
            from tqdm import tqdm

            bar = tqdm(total=len(jobs), desc="scara-eval", unit="run", file=sys.stderr)
        except ImportError:  # pragma: no cover
            bar = None
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent if out.parent.exists() else None))
    try:
        for r in run_jobs(jobs, args.workers, progress=bar.update if bar else None):
            results.append(r)
            if r["log"] is not None:
                logs[(r["job"].scenario, r["job"].label)] = r["log"]
        if bar:
            bar.close()
        summary = summarise(results)
        elapsed = time.perf_counter() - t0
        if args.figures:
            make_figures(tmp, summary, logs)
        if args.video:
            make_videos(tmp, [c for c in _select(args.controllers, baselines.names() + list(shipped_policies()),
                                                 "controller") if c in baselines.names()])
        write_results(tmp, summary, logs, args, elapsed)
        out.parent.mkdir(parents=True, exist_ok=True)
        if out.exists():
            shutil.rmtree(out)
        tmp.chmod(0o755)  # mkdtemp makes it private; the results are an ordinary folder
        tmp.replace(out)
    except KeyboardInterrupt:
        shutil.rmtree(tmp, ignore_errors=True)
        print("scara-eval: interrupted; no results written", file=sys.stderr)
        return 130
    except ValueError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        print(f"scara-eval: {exc}", file=sys.stderr)
        return 1
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    for scenario, ms in summary["scenarios"].items():
        print(f"\n== {scenario}: {SCENARIOS[scenario]['description']}")
        rows = mean_over_seeds(ms) if SCENARIOS[scenario]["seeds"] > 1 and not SCENARIOS[scenario].get("payloads") \
            else ms
        cols = CONTROLLER_COLUMNS if not SCENARIOS[scenario].get("payloads") else \
            (("payload_mass", "payload kg", "{:g}"),) + CONTROLLER_COLUMNS
        print(table(rows, cols, markdown=False))
    if summary["ik"]:
        print("\n== IK algorithms on the report's path (50 s)")
        print(table(summary["ik"], IK_COLUMNS, markdown=False))
    print(f"\nresults in {out}/ ({elapsed:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
