"""Report-style figures of the report's path for docs/trajectory.md (Figs. 4.2, 4.3, 4.4).

Run: .venv/bin/python tools/trajectory_figures.py   (writes docs/img/trajectory_*.png)
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from scara_gym.trajectory import report_trajectory  # noqa: E402

OUT = Path(__file__).resolve().parents[1] / "docs" / "img"


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    traj = report_trajectory()
    t = np.arange(0.0, traj.duration + 1e-9, 0.005)
    x, xd, xdd = traj.sample(t)

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*x[:, :3].T, lw=1.6, label="planned path")
    pts = traj.points
    via = np.array(traj.via_indices)
    stop = np.array(traj.stop_indices)
    ax.scatter(*pts[stop, :3].T, c="k", s=18, label="stop points")
    ax.scatter(*pts[via, :3].T, c="tab:red", marker="^", s=24, label="via points")
    for i, p in enumerate(pts[:-1]):
        ax.text(p[0], p[1], p[2] + 0.02, str(i + 1), fontsize=7)
    ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title="Trajectory in the operational space (Fig. 4.2)")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT / "trajectory_3d.png", dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for data, ax, label in ((x, axes[0], "position [m]"), (xd, axes[1], "velocity [m/s]"),
                            (xdd, axes[2], "acceleration [m/s²]")):
        for i, name in enumerate("xyz"):
            ax.plot(t, data[:, i], lw=1.0, label=name)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(ncol=3, fontsize=8)
    axes[0].set_title("Timing law: position, velocity, acceleration (Fig. 4.3)")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(OUT / "trajectory_timing.png", dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(3, 1, figsize=(9, 6), sharex=True)
    for data, ax, label in ((x, axes[0], "φ [rad]"), (xd, axes[1], "φ̇ [rad/s]"), (xdd, axes[2], "φ̈ [rad/s²]")):
        ax.plot(t, data[:, 3], lw=1.0, color="tab:purple")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_title("Timing law of the orientation (Fig. 4.4)")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(OUT / "trajectory_orientation.png", dpi=110)
    plt.close(fig)
    print(f"wrote {OUT}/trajectory_{{3d,timing,orientation}}.png")


if __name__ == "__main__":
    main()
