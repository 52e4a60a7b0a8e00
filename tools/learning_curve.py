"""The learning curve of a training run from its TensorBoard scalars, for docs/training.md.

Run: .venv/bin/python tools/learning_curve.py RUN_FOLDER [docs/img/learning_curve.png]
"""

import sys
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
    run = Path(sys.argv[1])
    target = Path(sys.argv[2]) if len(sys.argv) > 2 else Path("docs/img/learning_curve.png")
    data = scalars(run)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    if "rollout/ep_rew_mean" in data:
        axes[0].plot(*zip(*data["rollout/ep_rew_mean"], strict=True))
    axes[0].set(xlabel="env steps (10 ms)", ylabel="mean episode reward", title="training episodes (3 s windows)")
    if "eval/mean_pos_rms_mm" in data:
        axes[1].semilogy(*zip(*data["eval/mean_pos_rms_mm"], strict=True), marker="o")
    axes[1].set(xlabel="env steps (10 ms)", ylabel="RMS ‖e_p‖ [mm]", title="held-out whole paths (mean)")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(target, dpi=100)
    print(f"wrote {target}")


if __name__ == "__main__":
    main()
