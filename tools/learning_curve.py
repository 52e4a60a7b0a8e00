"""The learning curve of a training run from its TensorBoard scalars, for docs/training.md.

Several run folders are drawn one after the other (a run and its fine-tuning runs), each offset by the steps
before it, with a dashed line where the next one starts.

Run: .venv/bin/python tools/learning_curve.py RUN_FOLDER [RUN_FOLDER ...] [--out docs/img/learning_curve.png]
"""

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator  # noqa: E402


def scalars(run: Path) -> dict[str, list[tuple[int, float]]]:
    out: dict[str, list[tuple[int, float]]] = {}
    for events in sorted(run.glob("tb/**/events.out.tfevents.*")):
        acc = EventAccumulator(str(events))
        acc.Reload()
        for tag in acc.Tags()["scalars"]:
            out.setdefault(tag, []).extend((e.step, e.value) for e in acc.Scalars(tag))
    return {k: sorted(v) for k, v in out.items()}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, default=Path("docs/img/learning_curve.png"))
    args = ap.parse_args()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    offset = 0
    for i, run in enumerate(args.runs):
        data = scalars(run)
        config = json.loads((run / "config.json").read_text())
        label = f"σ_p = {config.get('position_scale', 0.001) * 1e3:g} mm" + (" (fine-tuning)" if i else "")
        if "rollout/ep_rew_mean" in data:
            steps, values = zip(*data["rollout/ep_rew_mean"], strict=True)
            axes[0].plot([offset + s for s in steps], values, label=label)
        history = json.loads((run / "eval.json").read_text()) if (run / "eval.json").is_file() else []
        if history:
            axes[1].semilogy([offset + h["steps"] for h in history], [h["mean_pos_rms_mm"] for h in history],
                             marker="o", label=label)
        if i:
            for ax in axes:
                ax.axvline(offset, color="gray", ls="--", lw=0.8)
        offset += json.loads((run / "summary.json").read_text())["steps"]
    axes[0].set(xlabel="env steps (10 ms)", ylabel="mean episode reward", title="training episodes (3 s windows)")
    axes[1].set(xlabel="env steps (10 ms)", ylabel="RMS ‖e_p‖ [mm]", title="held-out whole paths (mean)")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
