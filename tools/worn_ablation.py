"""Why the identified computed torque + integral leaves the path on the worn drives
(docs/measurements/worn_base_ablation.md).

Two tables on the random worn scenario's paths and payloads (``random_worn``, reset seeds 0 … n − 1), the controller
made as ``scara-eval`` makes it (its model identified on the worn preset, the worn datasheet's gains):

- *effects*: the robot is ``worn`` with one group of its effects set back to ``industrial``'s (the controller is the
  same: identified on ``worn``), so a group whose removal ends the early ends is one the base is marginal against;
- *gain rule*: the robot is ``worn`` and the datasheet's loop delay T_d is scaled or extended (lower gains), so the
  trade between early ends and error is measured rather than argued.

``python tools/worn_ablation.py [--seeds 20] [--workers 2]``: prints both tables as Markdown.
"""

from __future__ import annotations

import argparse
import dataclasses
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from scara_gym import drive as drives

NAME = "computed_torque_integral_identified"
#: the worn preset's effects in groups: each group's fields are set back to the industrial preset's together
GROUPS: dict[str, tuple[str, ...]] = {
    "friction": ("coulomb", "static", "stribeck_velocity", "viscous_scale", "friction_drift"),
    "stiffness": ("stiffness", "hardening", "elastic_damping_ratio"),
    "current lag": ("current_lag",),
    "gain error": ("gain_error", "gain_error_range"),
    "cogging": ("cogging",),
    "encoders and velocity filter": ("encoder_bits", "velocity_filter_hz"),
    "delays": ("observation_delay", "action_delay"),
}
#: (scale, extra [s]) of the datasheet's loop delay: T_d' = scale · T_d + extra
RULES = ((1.0, 0.0), (1.0, 1.0 / (2 * np.pi * 300.0)), (1.5, 0.0), (2.0, 0.0))


def robot(group: str | None) -> drives.Drive:
    """``worn``, or ``worn`` with ``group``'s fields from ``industrial``."""
    if group is None:
        return drives.WORN
    return dataclasses.replace(drives.WORN, **{k: getattr(drives.INDUSTRIAL, k) for k in GROUPS[group]})


def run(job: tuple[str | None, tuple[float, float], int]) -> tuple[float, bool]:
    """(link-side RMS mm, ended early) of one run."""
    import scara_baselines
    from scara_evals.learned import gains_for
    from scara_evals.metrics import metrics
    from scara_evals.rollout import rollout
    from scara_evals.scenarios import SCENARIOS

    group, (scale, extra), seed = job
    env = dict(SCENARIOS["random_worn"].env)
    gains = gains_for(NAME, env)
    gains["datasheet"] = dataclasses.replace(gains["datasheet"],
                                             loop_delay=scale * gains["datasheet"].loop_delay + extra)
    env["drive"] = robot(group)
    m = metrics(rollout(scara_baselines.make(NAME, **gains), seed=seed, **env))
    return float(m["pos_rms_mm"]), bool(m["ended_early"])


def _row(label: str, results: list[tuple[float, bool]]) -> str:
    rms = np.array([r for r, _ in results])
    ended = sum(e for _, e in results)
    done = rms[[not e for _, e in results]]
    whole = f"{np.median(done):.2f}" if len(done) else "—"
    return f"| {label} | {ended}/{len(results)} | {np.median(rms):.2f} | {whole} |"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    seeds = range(args.seeds)
    effects: list[str | None] = [None, *GROUPS]
    jobs = [(g, RULES[0], s) for g in effects for s in seeds] + [(None, r, s) for r in RULES[1:] for s in seeds]
    with ProcessPoolExecutor(args.workers) as pool:
        results = dict(zip(jobs, pool.map(run, jobs), strict=True))
    head = ("| {} | runs ended early | median RMS mm (all runs) | median RMS mm (whole runs) |\n"
            "| --- | --- | --- | --- |")
    print(head.format("robot (controller identified on worn)"))
    for g in effects:
        print(_row("worn" if g is None else f"worn, {g} as industrial's", [results[(g, RULES[0], s)] for s in seeds]))
    print()
    print(head.format("datasheet loop delay T_d (worn robot)"))
    for scale, extra in RULES:
        label = f"{scale:g} T_d" + (f" + {1e3 * extra:.2f} ms" if extra else "")
        print(_row(label, [results[(None, (scale, extra), s)] for s in seeds]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
