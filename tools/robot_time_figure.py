"""Final link-side error against the robot time each learner used, per drive (docs/evals.md#learning-from-the-robot):
``python tools/robot_time_figure.py`` → docs/img/robot_time.png.

Reads docs/learned_metrics.json (``make benchmark-learned``: the report path's runs, mean over seeds),
docs/ilc_<drive>.json (``make ilc``: one seed, each trial a point) and docs/drive_metrics.json (the shipped residual
policy, trained in simulation on the ideal robot: its robot time is its training's simulated seconds). A method that
learns nothing sits at 0 s (drawn at the axis' left end).
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from scara_training.train import run_seconds  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "img" / "robot_time.png"
ZERO = 1.0  #: where 0 s is drawn on the log axis [s] (the second method without learning a little to its right)
CLASSICAL = {"computed_torque_integral": ("computed torque + integral (0 s)", "k", "o"),
             "computed_torque_integral_tuned": ("… tuned from the datasheet (0 s)", "tab:gray", "D"),
             "computed_torque_integral_identified": ("… identified + feed-forward", "tab:green", "^"),
             "adaptive_identified": ("adaptive, identified", "tab:olive", "v")}


def _load(name: str) -> dict | None:
    path = ROOT / "docs" / name
    return json.loads(path.read_text()) if path.is_file() else None


def _mean(rows: list[dict], name: str) -> tuple[float, float, bool] | None:
    runs = [m for m in rows if (m.get("method") or m["name"]) == name]
    if not runs:
        return None
    return (float(np.mean([m["pos_rms_mm"] for m in runs])), max(m.get("learning_robot_s", 0.0) for m in runs),
            any(m.get("termination") for m in runs))


def _residual_seconds() -> float:
    config = json.loads((ROOT / "scara_policies" / "residual-adaptive" / "config.json").read_text())
    return float(config["steps"]) * float(config["control_dt"])


#: the methods trained on the real drives: (metrics name, folder, label, colour, marker)
DRIVE_METHODS = (("residual-drive", ROOT / "scara_policies" / "residual-drive-seeds" / "seed-0",
                  "residual-drive: SAC on the identified CTI, industrial_train draws (5 seeds)", "tab:purple",
                  "P"),
                 ("plain-ppo", ROOT / "scara_policies" / "plain-ppo", "plain PPO on torques, 10⁶ steps", "tab:brown",
                  "X"))


def main() -> None:
    learned, drives = _load("learned_metrics.json"), _load("drive_metrics.json")
    fig, axes = plt.subplots(1, 2, figsize=(11, 6.0), sharey=True)
    for ax, drive in zip(axes, ("industrial", "worn"), strict=True):
        rows = (learned or {}).get("scenarios", {}).get(drive, []) + \
            (_load("plain_metrics.json") or {}).get("scenarios", {}).get(drive, [])
        for k, (name, (label, color, marker)) in enumerate(CLASSICAL.items()):
            found = _mean(rows, name)
            if found is not None:
                rms, seconds, ended = found
                ax.scatter([seconds if seconds > 0 else ZERO * 1.25**k], [rms], color=color, marker=marker,
                           zorder=3, label=label + " (some ended early)" * ended,
                           facecolors="none" if ended else color)
        trials = _load(f"ilc_{drive}.json")
        for variant, color, text in (("tool", "tab:blue", "ILC, tool measurement"),
                                     ("motor", "tab:red", "ILC, motor measurement"),
                                     ("tool_identified", "tab:green", "ILC, tool, on the identified model")):
            if trials and variant in trials:
                pts = trials[variant]["trials"]
                extra = 70.0 if variant.endswith("identified") else 0.0  # (its identification's robot time)
                ended = any(p["termination"] for p in pts)
                ax.plot([p["robot_time_s"] + extra for p in pts], [p["rms_mm"] for p in pts], "-o", ms=3,
                        color=color, mfc="none" if ended else color,
                        label=f"{text} (per trial{'; some ended early' if ended else ''})")
        for name, folder, label, color, marker in DRIVE_METHODS:
            found = _mean(rows, name)
            if found is not None and (folder / "config.json").is_file():
                ax.scatter([run_seconds(folder) + found[1]], [found[0]], color=color, marker=marker, zorder=3,
                           label=label + " (some ended early)" * found[2])  # (found[1]: its base's identification)
        residual = _mean((drives or {}).get("scenarios", {}).get(drive, []), "residual-adaptive")
        if residual is not None:
            ax.scatter([_residual_seconds()], [residual[0]], color="tab:purple", marker="s",
                       label="residual SAC (trained on the ideal robot, simulated s)"
                       + (" (ended early)" if residual[2] else ""))
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"{drive} drive, report path")
        ax.set_xlabel("robot time used to learn [s]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("link-side RMS tool error [mm]")
    handles, labels = axes[0].get_legend_handles_labels()
    more = [(h, t) for h, t in zip(*axes[1].get_legend_handles_labels(), strict=True) if t not in labels]
    fig.legend(handles + [h for h, _ in more], labels + [t for _, t in more], loc="lower center", ncol=2,
               fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.24, 1, 1))
    fig.savefig(OUT, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    main()
