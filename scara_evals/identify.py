"""``scara-identify``: excitation → estimate → validation on a drive; writes the model and its report.

    scara-identify --drive industrial --out results/identify-industrial

OUT/model.json is the identified model (``computed_torque_integral_identified``'s ``identified=``), OUT/report.json
its account (base parameters with intervals and the truth of the simulated robot, condition number, residuals,
held-out errors, robot time), OUT/identification.png the held-out torques against the prediction (with the plots
extra). Only these three files are written; an OUT that holds one of them needs ``--force``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

FILES = ("model.json", "report.json", "identification.png")


def truth_of(drive: str, friction: float) -> np.ndarray:
    """θ (22,) of the simulated robot without payload on a drive preset at the friction factor of its draw: π with
    the drive's viscous factor, its Coulomb friction, no offset (its Stribeck peak, elasticity, lag, gain error and
    cogging are outside the model)."""
    from scara_baselines.identification.regressor import COULOMB, VISCOUS_COLUMNS, truth
    from scara_gym import drive as drives
    from scara_gym.params import ScaraParams

    d = drives.resolve(None if drive == "ideal" else drive)
    theta = truth(ScaraParams().with_payload(0.0))
    theta[list(VISCOUS_COLUMNS)] *= np.asarray(d.viscous_scale) * friction
    theta[COULOMB:COULOMB + 4] = np.asarray(d.coulomb) * friction
    return theta


def drawn(env_kwargs: dict, seed: int) -> tuple[float, list[float]]:
    """The drive's draw of the identification run (its friction factor and gain errors): the truth beside the
    estimate, read from the env's info at reset (the identification itself never sees it)."""
    import gymnasium as gym

    env = gym.make("Scara-Track-v0", **env_kwargs)
    _, info = env.reset(seed=seed)
    env.close()
    return float(info.get("drive_friction", 1.0)), np.asarray(info.get("drive_gain_error", np.zeros(4))).tolist()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="scara-identify", description=__doc__.split("\n\n")[0])
    ap.add_argument("--drive", default="industrial", help="drive preset: ideal, industrial or worn")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--seed", type=int, default=0, help="the excitation's design and the drive's draw")
    ap.add_argument("--periods", type=int, default=6, help="periods of the 10 s excitation")
    ap.add_argument("--position-noise", type=float, default=0.0, help="measurement noise std on q [rad, m]")
    ap.add_argument("--force", action="store_true", help="overwrite this command's files in --out")
    args = ap.parse_args(argv)
    out = Path(args.out)
    try:
        from scara_gym.drive import PRESETS

        if args.drive not in PRESETS:
            raise ValueError(f"--drive must be one of {', '.join(PRESETS)}, got {args.drive!r}")
        if out.exists() and not out.is_dir():
            raise ValueError(f"--out {out} is a file")
        present = [f for f in FILES if (out / f).exists()]
        if present and not args.force:
            raise ValueError(f"--out {out} holds {', '.join(present)}: give --force to overwrite them")
        from scara_baselines.identification import identify
        from scara_evals.learned import datasheet_of, identify_kwargs

        kwargs = identify_kwargs(args.drive, args.position_noise)
        result = identify(kwargs, seed=args.seed, periods=args.periods, datasheet=datasheet_of(args.drive))
    except ValueError as exc:
        print(f"scara-identify: {exc}", file=sys.stderr)
        return 2
    friction, gain_error = drawn(kwargs, args.seed)
    report = result.report(truth_of(args.drive, friction))
    report.update(drive=args.drive, drive_friction=friction, drive_gain_error=gain_error)
    out.mkdir(parents=True, exist_ok=True)
    staged = out / f".scara-identify-{os.getpid()}"  # every file made first, then moved in: no mix of runs
    staged.mkdir()
    try:
        result.model.save(staged / "model.json")
        (staged / "report.json").write_text(json.dumps(report, indent=1))
        if result.held_out_torques is not None:
            _figure(result.held_out_torques, staged / "identification.png")
        for name in FILES:
            if (staged / name).exists():
                (staged / name).replace(out / name)
    finally:
        for left in staged.iterdir():
            left.unlink()
        staged.rmdir()
    print(f"condition number {result.estimate.condition:.3g}; held-out relative torque error per joint "
          f"{np.round(result.held_out_error, 4).tolist()}; robot time {result.robot_seconds:g} s; in {out}/")
    return 0


def _figure(torques: tuple[np.ndarray, np.ndarray], path: Path) -> None:
    """The held-out torques per joint, commanded against predicted (skipped without matplotlib)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    measured, predicted = torques
    fig, axes = plt.subplots(4, 1, figsize=(8, 7), sharex=True)
    for j, ax in enumerate(axes):
        ax.plot(measured[:, j], lw=0.8, label="commanded")
        ax.plot(predicted[:, j], lw=0.8, label="identified model")
        ax.set_ylabel(["τ1 N m", "τ2 N m", "f3 N", "τ4 N m"][j])
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("held-out sample (decimated)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
