"""Why the identified computed torque + integral leaves the path on the worn drives
(docs/measurements/worn_base_ablation.md).

Two tables on the random worn scenario's paths and payloads (``random_worn``, reset seeds 0 … n − 1), the controller
made as ``scara-eval`` makes it (its model identified on the worn preset, the worn datasheet's gains) but
without its vibration guard (the fixed gains these tables measure):

- *effects*: the robot is ``worn`` with one group of its effects set back to ``industrial``'s (the controller is the
  same: identified on ``worn``), so a group whose removal ends the early ends is one the base is marginal against;
- *gain rule*: the robot is ``worn`` and the datasheet's loop delay T_d is scaled or extended (lower gains), so the
  trade between early ends and error is measured rather than argued;
- *velocity gain* (``--velocity``, this table alone): on ``random_worn``, ``random_industrial_wide`` and
  ``random_industrial``, K_D scaled while K_P and K_I keep the rule's (s + ω)³ values: the gain the two-mass
  resonance sees, apart from the stiffness the path needs.

``python tools/worn_ablation.py [--seeds 20] [--workers 2] [--velocity]``: prints the tables as Markdown.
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
#: the factors on the rule's K_D = 3ω of the velocity table (K_P = 3ω², K_I = ω³ kept)
VELOCITY_SCALES = (1.0, 0.5, 0.3)
VELOCITY_SCENARIOS = ("random_worn", "random_industrial_wide", "random_industrial")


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
    m = metrics(rollout(scara_baselines.make(NAME, **gains, vibration_guard=False), seed=seed, **env))
    return float(m["pos_rms_mm"]), bool(m["ended_early"])


def rule_omega(gains: dict) -> np.ndarray:
    """ω (4,) [rad/s] the datasheet's rule gives the identified law (its model without payload, the catalogue's rotors):
    what ``computed_torque_integral_identified`` places its (s + ω)³ on, read from the law itself after a reset."""
    import scara_baselines
    from scara_gym.mjcf import PHYSICS_DT
    from scara_gym.params import ScaraParams
    from scara_gym.task import Task
    from scara_gym.trajectory import report_trajectory

    law = scara_baselines.make(NAME, **gains)
    law.reset(Task(trajectory=report_trajectory(), params=ScaraParams(), dt=PHYSICS_DT, physics_dt=PHYSICS_DT,
                   duration=1.0))
    return np.asarray(law._poles(), dtype=float)


def run_velocity(job: tuple[str, float, int]) -> tuple[float, bool]:
    """(link-side RMS mm, ended early) of one run of the velocity table."""
    import scara_baselines
    from scara_evals.learned import gains_for
    from scara_evals.metrics import metrics
    from scara_evals.rollout import rollout
    from scara_evals.scenarios import SCENARIOS

    scenario, scale, seed = job
    env = dict(SCENARIOS[scenario].env)
    gains = gains_for(NAME, env)
    w = rule_omega(gains)
    law = scara_baselines.make(NAME, **gains, kp=tuple(3.0 * w**2), kd=tuple(scale * 3.0 * w), ki=tuple(w**3),
                               vibration_guard=False)
    m = metrics(rollout(law, seed=seed, **env))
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
    ap.add_argument("--velocity", action="store_true", help="the velocity-gain table alone")
    args = ap.parse_args()
    seeds = range(args.seeds)
    if args.velocity:
        return _velocity(seeds, args.workers)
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


def _velocity(seeds: range, workers: int) -> int:
    jobs = [(sc, k, s) for sc in VELOCITY_SCENARIOS for k in VELOCITY_SCALES for s in seeds]
    with ProcessPoolExecutor(workers) as pool:
        results = dict(zip(jobs, pool.map(run_velocity, jobs), strict=True))
    print("| scenario | K_D (K_P, K_I as the rule's) | runs ended early | median RMS mm (all runs) | median RMS mm "
          "(whole runs) |\n| --- | --- | --- | --- | --- |")
    for sc in VELOCITY_SCENARIOS:
        for k in VELOCITY_SCALES:
            print(_row(f"{sc} | {k:g} × 3ω", [results[(sc, k, s)] for s in seeds]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
