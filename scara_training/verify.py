"""Measure a trained residual policy against its base controller alone (the claims of docs/training.md).

1. the report scenario (3 kg payload unknown): RMS position error and torque saturation, residual vs base;
2. no payload: the residual's RMS error;
3. held-out random paths (a seed no training run uses) with payloads drawn in [1, 5] kg: residual vs base per path.

verify.json holds each comparison's metrics under ``residual`` and under the base's name (``inverse_dynamics``,
``adaptive``, ...), which ``base`` names too.

Run: .venv/bin/python -m scara_training.verify FOLDER [--paths 20]   (writes FOLDER/verify.json)

FOLDER is a policy folder (``policy.json`` + ``policy.safetensors``: a run folder, ``scara_policies/residual-id``); the
policy is the numpy forward pass ``scara_policies.load`` reads, the one ``scara-eval`` runs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

import scara_baselines
import scara_policies
from scara_evals.metrics import metrics
from scara_evals.rollout import rollout

HELD_OUT_SEED = 9000  #: the random paths and payloads of the verification; training uses 1000 and 5000


def base_of(policy: scara_policies.ResidualPolicy) -> str:
    """The name of the policy's base controller; ValueError for a policy that has none (plain RL)."""
    base = policy.env.get("inner_controller")
    if not isinstance(base, str):
        raise ValueError(f"{policy.__name__} acts on torques directly (no base controller): nothing to compare it with")
    if base in scara_baselines.LEARNED:
        raise ValueError(f"{policy.__name__}'s base {base} learns on a drive's robot, which this check (the ideal "
                         "robot, the nominal model) does not have: evaluate it with scara-eval on a drive scenario")
    return base


def compare(policy: scara_policies.ResidualPolicy, payload: float, trajectory=None) -> dict:
    """The residual policy and its base controller alone on one path and payload: their tracking metrics (the
    base's under its name)."""
    opts = {"trajectory": trajectory} if trajectory is not None else None
    kw, name = policy.env_kwargs(), base_of(policy)
    res = metrics(rollout(policy, seed=0, reset_options=opts, **kw, payload_mass=payload))
    base = metrics(rollout(scara_baselines.make(name), seed=0, reset_options=opts, control_dt=kw["control_dt"],
                           payload_mass=payload))
    keys = ("pos_rms_mm", "pos_max_mm", "steady_state_mm", "saturation_fraction")
    return {"payload_mass": payload, "residual": {k: res[k] for k in keys}, name: {k: base[k] for k in keys}}


def main(argv: list[str] | None = None) -> int:
    """``python -m scara_training.verify FOLDER``: exit code 0, or 1 with a one-line message."""
    ap = argparse.ArgumentParser(prog="python -m scara_training.verify")
    ap.add_argument("run", help="a policy folder (policy.json + policy.safetensors)")
    ap.add_argument("--paths", type=int, default=20)
    args = ap.parse_args(argv)
    from scara_gym.trajectory import random_path

    try:
        policy = scara_policies.load(args.run)
        name = base_of(policy)
    except ValueError as exc:
        print(f"python -m scara_training.verify: {exc}", file=sys.stderr)
        return 1
    out: dict[str, Any] = {"base": name, "report": compare(policy, 3.0), "no_payload": compare(policy, 0.0),
                           "held_out": []}
    rng = np.random.default_rng(HELD_OUT_SEED)
    for _ in range(args.paths):
        traj = random_path(rng)
        out["held_out"].append(compare(policy, float(rng.uniform(1.0, 5.0)), traj))
    r, b = out["report"]["residual"], out["report"][name]
    wins = sum(h["residual"]["pos_rms_mm"] < h[name]["pos_rms_mm"] for h in out["held_out"])
    ratios = [h["residual"]["pos_rms_mm"] / h[name]["pos_rms_mm"] for h in out["held_out"]]
    out["summary"] = {
        "report_rms_ratio": r["pos_rms_mm"] / b["pos_rms_mm"],
        "report_saturation": [r["saturation_fraction"], b["saturation_fraction"]],
        "no_payload_rms_mm": out["no_payload"]["residual"]["pos_rms_mm"],
        "held_out_wins": f"{wins}/{len(out['held_out'])}",
        "held_out_rms_ratio_worst": max(ratios) if ratios else float("nan"),
        "held_out_rms_ratio_median": float(np.median(ratios)) if ratios else float("nan"),
    }
    (Path(args.run) / "verify.json").write_text(json.dumps(out, indent=1))
    s = out["summary"]
    print(f"report (3 kg unknown): RMS {r['pos_rms_mm']:.4f} mm vs {name} {b['pos_rms_mm']:.4f} mm "
          f"(ratio {s['report_rms_ratio']:.3f}, target <= 0.2); saturation {r['saturation_fraction']:.2%} vs "
          f"{b['saturation_fraction']:.2%}")
    print(f"no payload: RMS {s['no_payload_rms_mm']:.4f} mm (target < 0.1; {name} "
          f"{out['no_payload'][name]['pos_rms_mm']:.4f} mm)")
    print(f"held-out random paths, payload in [1, 5] kg: residual better on {s['held_out_wins']}; RMS ratio median "
          f"{s['held_out_rms_ratio_median']:.3f}, worst {s['held_out_rms_ratio_worst']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
