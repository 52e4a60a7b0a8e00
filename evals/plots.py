"""Report-style figures (matplotlib, headless): per controller and comparisons."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from scara_gym.params import JOINT_NAMES  # noqa: E402

UNITS = ("N m", "N m", "N", "N m")


def controller_figure(name: str, log: dict, path: Path) -> Path:
    """One figure per controller: joint positions and velocities, operational variables against the reference,
    the 3D path against the reference, position and orientation error, and the four torques (report Figs. 6.x)."""
    t, q, qd, x, xr, e, tau = (log[k] for k in ("t", "q", "qd", "x", "x_ref", "error", "tau"))
    fig = plt.figure(figsize=(15, 10))
    gs = fig.add_gridspec(3, 4)
    ax = fig.add_subplot(gs[0, 0])
    for i, n in enumerate(JOINT_NAMES):
        ax.plot(t, q[:, i], lw=0.9, label=n)
    ax.set(title="joint positions", xlabel="t [s]")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(gs[0, 1])
    for i, n in enumerate(JOINT_NAMES):
        ax.plot(t, qd[:, i], lw=0.9, label=n)
    ax.set(title="joint velocities", xlabel="t [s]")
    ax = fig.add_subplot(gs[0, 2])
    for i, n in enumerate(("x", "y", "z", "φ")):
        line, = ax.plot(t, x[:, i], lw=0.9, label=n)
        ax.plot(t, xr[:, i], lw=0.8, ls="--", color=line.get_color())
    ax.set(title="operational variables (dashed: reference)", xlabel="t [s]")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(gs[0, 3], projection="3d")
    ax.plot(*xr[:, :3].T, lw=1.0, ls="--", color="k", label="reference")
    ax.plot(*x[:, :3].T, lw=1.0, color="tab:red", label="tool")
    ax.set(title="3D path", xlabel="x", ylabel="y", zlabel="z")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(gs[1, 0:2])
    for i, n in enumerate(("x", "y", "z")):
        ax.plot(t, 1e3 * e[:, i], lw=0.9, label=f"e_{n}")
    ax.set(title="position error [mm]", xlabel="t [s]")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(gs[1, 2:4])
    ax.plot(t, 1e3 * e[:, 3], lw=0.9, color="tab:purple")
    ax.set(title="orientation error [mrad]", xlabel="t [s]")
    for i in range(4):
        ax = fig.add_subplot(gs[2, i])
        ax.plot(t[1:], tau[1:, i], lw=0.8)
        ax.set(title=f"τ{i + 1} [{UNITS[i]}]", xlabel="t [s]")
    for a in fig.axes:
        a.tick_params(labelsize=7)
    fig.suptitle(name)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _save_log_plot(fig, ax, path: Path) -> Path:
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def error_comparison(logs: dict[str, dict], path: Path) -> Path:
    """‖e_p‖ over time for every controller (log scale)."""
    fig, ax = plt.subplots(figsize=(10, 5))
    for name, log in logs.items():
        ep = np.linalg.norm(log["error"][:, :3], axis=1)
        ax.semilogy(log["t"], np.maximum(ep * 1e3, 1e-9), lw=0.9, label=name)
    ax.set(xlabel="t [s]", ylabel="‖x_d − x‖ [mm]", title="position error, report scenario (3 kg payload unknown)")
    return _save_log_plot(fig, ax, path)


def payload_sweep(rows: list[dict], path: Path) -> Path:
    """RMS position error against the payload mass, one line per controller."""
    fig, ax = plt.subplots(figsize=(8, 5))
    names = sorted({r["name"] for r in rows})
    for name in names:
        pts = sorted((r["payload_mass"], r["pos_rms_mm"]) for r in rows if r["name"] == name)
        ax.semilogy(*zip(*pts, strict=True), marker="o", label=name)
    ax.set(xlabel="payload [kg] (unknown to the controllers)", ylabel="RMS ‖e_p‖ [mm]", title="payload sweep")
    return _save_log_plot(fig, ax, path)


def manipulability_ellipsoids(path: Path) -> Path:
    """Velocity and force manipulability ellipses of the report's six configurations, with w1…w6 (Figs. 3.2–3.7)."""
    from scara_gym.kinematics import forward
    from scara_gym.manipulability import REPORT_CONFIGURATIONS, force_ellipsoid, measure, velocity_ellipsoid
    from scara_gym.params import ScaraParams

    p = ScaraParams()
    fig, axes = plt.subplots(2, 3, figsize=(13, 8))
    s = np.linspace(0, 2 * np.pi, 200)
    circle = np.vstack([np.cos(s), np.sin(s)])
    for k, (ax, q) in enumerate(zip(axes.ravel(), REPORT_CONFIGURATIONS, strict=True)):
        elbow = np.array([p.a1 * np.cos(q[0]), p.a1 * np.sin(q[0])])
        tip = forward(q, p)[:2]
        ax.plot([0, elbow[0], tip[0]], [0, elbow[1], tip[1]], "-o", color="0.3", lw=3)
        for ell, color, scale, label in ((velocity_ellipsoid(q, p), "tab:blue", 0.25, "velocity"),
                                         (force_ellipsoid(q, p), "tab:red", 0.05, "force")):
            pts = ell.axes @ (np.minimum(ell.semi_axes, 50.0)[:, None] * circle) * scale
            ax.plot(tip[0] + pts[0], tip[1] + pts[1], color=color, label=f"{label} (×{scale})")
        ax.set_aspect("equal")
        ax.set_title(f"q{k + 1} = ({q[0]:.2f}, {q[1]:.2f}, {q[2]:.1f}, {q[3]:.0f}),  w{k + 1} = {measure(q, p):.4f}",
                     fontsize=9)
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=7)
    fig.suptitle("manipulability ellipses of the report's configurations (planar task)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
