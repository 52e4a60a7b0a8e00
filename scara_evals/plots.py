"""Report-style figures (matplotlib, headless): per controller, per IK algorithm, and comparisons.

The logs come from :mod:`scara_evals.runner`, decimated to a min and a max per bin
(:func:`scara_evals.runner.envelope`).
Units on every axis; the angles θ1, θ2, θ4 [rad] and the stroke d3 [m] never share an axis, nor the torques
τ1, τ2, τ4 [N m] and the quill force f3 [N].
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from scara_gym.params import DYNAMIC_PARAMETER_NAMES, ScaraParams, dynamic_parameters  # noqa: E402

JOINT_LABELS = ("θ1", "θ2", "d3", "θ4")
ANGLES = (0, 1, 3)  #: indices of the revolute joints (index 2, d3, is the prismatic quill)
EFFORT_LABELS = ("τ1", "τ2", "f3", "τ4")
EFFORT_UNITS = ("N m", "N m", "N", "N m")
ADAPTED = ("m_l3", "I_l4")  #: the parameters the payload changes (what the adaptive controller adapts)
ADAPTED_UNITS = {"m_l3": "kg", "I_l4": "kg m²"}


#: Fixed margins of the 4-column panel grids (controller and IK figures): tight_layout, which measures every label,
#: was a third of their drawing time, and their labels are the same from run to run.
GRID_MARGINS = {"left": 0.045, "right": 0.985, "bottom": 0.045, "top": 0.93, "wspace": 0.32, "hspace": 0.42}


def _save(fig, path: Path, dpi: int = 90, margins: dict[str, float] | None = None) -> Path:
    """Write ``fig`` as a 256-colour PNG (a third of the size of a true-colour one for line plots) and close it;
    laid out by ``margins`` (``Figure.subplots_adjust``), else by tight_layout."""
    from PIL import Image

    for a in fig.axes:
        a.tick_params(labelsize=7)
        for axis in ("x", "y") if a.name != "3d" else ():  # at most 4 intervals: the ticks' text is a quarter of the
            if getattr(a, f"get_{axis}scale")() == "linear":  # drawing, and a panel needs no more to be read
                a.locator_params(axis=axis, nbins=4)
    if margins:
        fig.subplots_adjust(**margins)
    else:
        fig.tight_layout()
    fig.set_dpi(dpi)
    fig.canvas.draw()  # the pixels straight to PIL: a PNG encoded by matplotlib first cost a third of the writing
    image = Image.frombuffer("RGBA", fig.canvas.get_width_height(physical=True), fig.canvas.buffer_rgba())
    image.convert("RGB").quantize(256, method=Image.Quantize.FASTOCTREE).save(path, format="png")
    plt.close(fig)
    return path


def _joint_panels(axes, t: np.ndarray, q: np.ndarray, what: str, units: tuple[str, str]) -> None:
    """θ1, θ2, θ4 on ``axes[0]`` [units[0]], d3 on ``axes[1]`` [units[1]]."""
    for i in ANGLES:
        axes[0].plot(t, q[:, i], lw=0.9, color=f"C{i}", label=JOINT_LABELS[i])
    axes[0].set(title=f"{what}: θ1, θ2, θ4", xlabel="t [s]", ylabel=f"[{units[0]}]")
    axes[0].legend(fontsize=7)
    axes[1].plot(t, q[:, 2], lw=0.9, color="C2")
    axes[1].set(title=f"{what}: d3", xlabel="t [s]", ylabel=f"[{units[1]}]")


def _operational_panels(ax_pos, ax_phi, t: np.ndarray, x: np.ndarray, ref: np.ndarray) -> None:
    """x, y, z [m] and φ [rad] against the reference (dashed)."""
    for i, n in enumerate(("x", "y", "z")):
        line, = ax_pos.plot(t, x[:, i], lw=0.9, label=n)
        ax_pos.plot(t, ref[:, i], lw=0.8, ls="--", color=line.get_color())
    ax_pos.set(title="position (dashed: reference)", xlabel="t [s]", ylabel="[m]")
    ax_pos.legend(fontsize=7)
    ax_phi.plot(t, x[:, 3], lw=0.9, color="tab:red", label="φ")
    ax_phi.plot(t, ref[:, 3], lw=0.8, ls="--", color="k", label="reference")
    ax_phi.set(title="orientation φ", xlabel="t [s]", ylabel="φ [rad]")
    ax_phi.legend(fontsize=7)


def _path_3d(ax, x: np.ndarray, ref: np.ndarray) -> None:
    ax.plot(*ref[:, :3].T, lw=1.0, ls="--", color="k", label="reference")
    ax.plot(*x[:, :3].T, lw=1.0, color="tab:red", label="tool")
    ax.set(title="3D path", xlabel="x [m]", ylabel="y [m]", zlabel="z [m]")
    ax.legend(fontsize=7)


def controller_figure(name: str, log: dict, path: Path) -> Path:
    """One figure per controller (report Figs. 6.6–6.19): joint positions and velocities, operational variables
    against the reference, the 3D path, position [mm] and orientation [mrad] error, τ1, τ2, f3, τ4."""
    t, x, e = log["t"], log["x"], log["error"]
    fig = plt.figure(figsize=(16, 13))
    gs = fig.add_gridspec(4, 4)
    row = [fig.add_subplot(gs[0, i]) for i in range(4)]
    _joint_panels(row[:2], t, log["q"], "joint positions", ("rad", "m"))
    _joint_panels(row[2:], t, log["qd"], "joint velocities", ("rad/s", "m/s"))
    _operational_panels(fig.add_subplot(gs[1, 0]), fig.add_subplot(gs[1, 1]), t, x, log["x_ref"])
    _path_3d(fig.add_subplot(gs[1, 2:4], projection="3d"), x, log["x_ref"])
    ax = fig.add_subplot(gs[2, 0:2])
    for i, n in enumerate(("x", "y", "z")):
        ax.plot(t, 1e3 * e[:, i], lw=0.9, label=f"e_{n}")
    ax.set(title="position error x_d − x", xlabel="t [s]", ylabel="[mm]")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(gs[2, 2:4])
    ax.plot(t, 1e3 * e[:, 3], lw=0.9, color="tab:purple")
    ax.set(title="orientation error φ_d − φ", xlabel="t [s]", ylabel="[mrad]")
    for i in range(4):
        ax = fig.add_subplot(gs[3, i])
        ax.plot(log["t_tau"], log["tau"][:, i], lw=0.7)
        ax.set(title=EFFORT_LABELS[i], xlabel="t [s]", ylabel=f"{EFFORT_LABELS[i]} [{EFFORT_UNITS[i]}]")
    fig.suptitle(f"{name} (min/max per 10 ms)")
    return _save(fig, path, margins=GRID_MARGINS)


def _error_panel(ax, t: np.ndarray, value: np.ndarray, title: str, unit: str, path_end: float) -> None:
    """A non-negative error on a log axis (zeros are left out), the end of the path dotted."""
    ax.semilogy(t, np.where(value > 0, value, np.nan), lw=0.8)
    ax.axvline(path_end, ls=":", color="0.5")
    ax.set(title=title, xlabel="t [s]", ylabel=f"[{unit}]")
    ax.grid(alpha=0.3, which="both")


def _tracked_position(task: tuple[int, ...]) -> str:
    return ", ".join("xyz"[i] for i in task if i < 3)


def ik_figure(name: str, log: dict, path: Path) -> Path:
    """One figure per IK algorithm (report Figs. 5.2–5.5, 5.7–5.10, 5.13–5.16, 5.21–5.26): q_d and q̇_d, the
    operational variables k(q_d) against x_d, the 3D path, the manipulability w(q_d) [m²], and the norms of the
    position error [m] and velocity error [m/s] (over the components the algorithm tracks) and of φ's."""
    t, x, xd = log["t"], log["x"], log["x_d"]
    end, tracked = log["path_duration"], _tracked_position(log["task"])
    fig = plt.figure(figsize=(16, 10))
    gs = fig.add_gridspec(3, 4)
    row = [fig.add_subplot(gs[0, i]) for i in range(4)]
    _joint_panels(row[:2], t, log["q"], "joint positions", ("rad", "m"))
    _joint_panels(row[2:], t, log["qd"], "joint velocities", ("rad/s", "m/s"))
    _operational_panels(fig.add_subplot(gs[1, 0]), fig.add_subplot(gs[1, 1]), t, x, xd)
    _path_3d(fig.add_subplot(gs[1, 2], projection="3d"), x, xd)
    ax = fig.add_subplot(gs[1, 3])
    ax.plot(t, log["manipulability"], lw=0.9, color="tab:brown")
    ax.set(title="manipulability w = a1 a2 |sin θ2|", xlabel="t [s]", ylabel="w [m²]")
    panels = ((log["pos_error"], f"‖e_p‖ over ({tracked})", "m"), (np.abs(log["error"][:, 3]), "|e_φ|", "rad"),
              (log["pos_error_dot"], f"‖ė_p‖ over ({tracked})", "m/s"),
              (np.abs(log["error_dot"][:, 3]), "|ė_φ|", "rad/s"))
    for i, (value, title, unit) in enumerate(panels):
        _error_panel(fig.add_subplot(gs[2, i]), t, value, title, unit, end)
    fig.suptitle(f"{log.get('algorithm', name)}: e = x_d − k(q_d), ė = ẋ_d − J_A q̇_d (dotted: end of the path; "
                 "min/max per 10 ms)")
    return _save(fig, path, margins=GRID_MARGINS)


def pinv_path_planes(logs: dict[str, dict], path: Path) -> Path:
    """The J† paths in the xz plane, which the relaxed task (x, z, φ) tracks (report Fig. 5.17), and in the xy
    plane, where y is left free; positions in m."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 6), gridspec_kw={"width_ratios": (1.6, 1.0)})
    ref = next(iter(logs.values()))["x_d"]
    for ax, (i, j) in zip(axes, ((0, 2), (0, 1)), strict=True):
        for (name, log), style in zip(logs.items(), ("-", ":"), strict=False):
            ax.plot(log["x"][:, i], log["x"][:, j], lw=1.6, ls=style, label=log.get("algorithm", name))
        ax.plot(ref[:, i], ref[:, j], lw=0.9, ls="--", color="k", label="reference x_d")
        ax.set(xlabel=f"{'xyz'[i]} [m]", ylabel=f"{'xyz'[j]} [m]", aspect="equal")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_title("xz plane (tracked)")
    axes[1].set_title("xy plane (y free)")
    fig.suptitle("CLIK with the Jacobian pseudo-inverse, relaxed task (x, z, φ)")
    return _save(fig, path)


def manipulability_along_path(inverse: dict, pinvs: dict[str, dict], path: Path) -> Path:
    """w(q(t)) [m²] of each J† run against the J⁻¹ run's, one panel per J† run (report Figs. 5.18–5.19); the
    dashed line is the maximum a1 a2 (θ2 = ±π/2)."""
    p = ScaraParams()
    fig, axes = plt.subplots(1, len(pinvs), figsize=(6.5 * len(pinvs), 4.5), squeeze=False)
    for ax, (name, log) in zip(axes[0], pinvs.items(), strict=True):
        ax.plot(inverse["t"], inverse["manipulability"], lw=1.0, label="J⁻¹")
        ax.plot(log["t"], log["manipulability"], lw=1.0, label=log.get("algorithm", name).replace("clik_pinv", "J†"))
        ax.axhline(p.a1 * p.a2, ls="--", color="0.4", lw=0.8, label="a1 a2")
        ax.axvline(log["path_duration"], ls=":", color="0.5")
        ax.set(title=f"manipulability: {log.get('algorithm', name)} vs clik_inverse", xlabel="t [s]",
               ylabel="w = a1 a2 |sin θ2| [m²]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return _save(fig, path)


def phase_plane(name: str, phase: dict, path: Path) -> Path:
    """The robust controller's boundary layer (report Fig. 6.4): per joint the error trajectory (q̃, q̃̇) at every
    control step with the band |q̃̇_i| < ε / Q₂₂,ii that ‖z‖ < ε implies (z = Q₂₂ q̃̇ for the diagonal Q), and
    ‖z‖(t) against ε."""
    q_err, qd_err, eps, q_z = phase["q_err"], phase["qd_err"], phase["eps"], phase["q_z"]
    z = np.linalg.norm(q_z * qd_err, axis=1)
    fig = plt.figure(figsize=(16, 8))
    gs = fig.add_gridspec(2, 4)
    for k, i in enumerate((0, 1, 2, 3)):
        ax = fig.add_subplot(gs[0, k])
        u = ("rad", "rad/s") if i in ANGLES else ("m", "m/s")
        ax.axhspan(-eps / q_z[i], eps / q_z[i], color="tab:green", alpha=0.15, label="|z_i| < ε")
        ax.plot(q_err[:, i], qd_err[:, i], lw=0.4, color="tab:blue")
        ax.plot(q_err[0, i], qd_err[0, i], "o", ms=4, color="k", label="t = 0")
        ax.set(title=f"joint {JOINT_LABELS[i]}", xlabel=f"q̃ [{u[0]}]", ylabel=f"q̃̇ [{u[1]}]")
        ax.ticklabel_format(style="sci", scilimits=(-2, 2))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    ax = fig.add_subplot(gs[1, :])
    ax.semilogy(phase["t"], np.where(z > 0, z, np.nan), lw=0.4, label="‖z‖")
    ax.axhline(eps, color="tab:red", ls="--", label=f"ε = {eps:g}")
    ax.set(title=f"‖z‖ = ‖Q₂₂ q̃̇‖ (Q₂₂ = diag{tuple(float(v) for v in q_z)}): inside the layer "
                 f"{np.mean(z < eps):.1%} of the control steps, max ‖z‖ = {z.max():.2g}", xlabel="t [s]",
           ylabel="‖z‖ [Q₂₂ · (rad/s, m/s)]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.suptitle(f"{name}: error trajectory and boundary layer (every 1 ms step)")
    return _save(fig, path)


def true_parameters(payload_mass: float) -> dict[str, float]:
    """The adapted parameters' true values [kg, kg m²] from ScaraParams with that payload: m_l3 = quill + wrist +
    payload, I_l4 = wrist + payload."""
    pi = dynamic_parameters(ScaraParams().with_payload(payload_mass))
    return {n: float(pi[DYNAMIC_PARAMETER_NAMES.index(n)]) for n in ADAPTED}


def parameter_estimates(name: str, log: dict, path: Path) -> Path:
    """π̂(t) of an adaptive controller: m̂_l3 [kg] and Î_l4 [kg m²] against their true values (dashed)."""
    pi_hat, true = log["internal"]["pi_hat"], true_parameters(log["payload_mass"])
    fig, axes = plt.subplots(1, len(ADAPTED), figsize=(13, 4.5))
    for ax, n in zip(axes, ADAPTED, strict=True):
        ax.plot(log["t"], pi_hat[:, DYNAMIC_PARAMETER_NAMES.index(n)], lw=1.0, label="estimate (π̂)")
        ax.axhline(true[n], ls="--", color="k", lw=0.9, label=f"true {true[n]:.4g} {ADAPTED_UNITS[n]}")
        ax.set(title=f"{n}: estimate and true value", xlabel="t [s]", ylabel=f"{n} [{ADAPTED_UNITS[n]}]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"{name}: adapted parameters (true: ScaraParams with the {log['payload_mass']:g} kg payload; the "
                 "other 12 stay nominal)")
    return _save(fig, path)


def _save_log_plot(fig, ax, path: Path) -> Path:
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return _save(fig, path, dpi=100)


LINESTYLES = ("-", "--", ":")  #: the comparison figures' line styles, in turn within a panel


#: the colours after tab10's, each far from all of tab10's hues
EXTRA_COLORS = ("black", "darkgoldenrod", "navy", "maroon", "magenta", "springgreen")


def qualitative_colors() -> list[tuple[float, float, float, float]]:
    """16 distinct colours: matplotlib's tab10, then :data:`EXTRA_COLORS`."""
    from matplotlib.colors import to_rgba

    tab10 = plt.get_cmap("tab10")
    return [tab10(k) for k in range(10)] + [to_rgba(c) for c in EXTRA_COLORS]


def error_comparison(logs: dict[str, dict], path: Path) -> Path:
    """‖e_p‖ [mm] over time (log scale): the classical controllers (scara_baselines.known()) in the top panel, the
    learned policies below on the same axes; each controller its own colour (:func:`qualitative_colors`, classical
    first) and, in its panel, a line style of :data:`LINESTYLES` in turn (controllers whose errors coincide, as
    robust and inverse dynamics at the gravity offset, stay apart)."""
    import scara_baselines

    known = set(scara_baselines.known())
    groups = {"classical controllers": [n for n in logs if n in known],
              "learned policies": [n for n in logs if n not in known]}
    shown = {title: names for title, names in groups.items() if names}
    palette = qualitative_colors()
    color = {n: palette[k % len(palette)] for k, n in enumerate(n for names in shown.values() for n in names)}
    fig, axes = plt.subplots(len(shown), 1, figsize=(10, 3.2 + 2.6 * len(shown)), sharex=True, sharey=True,
                             squeeze=False)
    for ax, (title, names) in zip(axes[:, 0], shown.items(), strict=True):
        for k, name in enumerate(names):
            log = logs[name]
            t, e = log["t"], np.maximum(log["pos_error"] * 1e3, 1e-9)
            early = t[-1] < log["path_duration"]  # it stopped before the path's end: × where it did
            ax.semilogy(t, e, lw=0.9, color=color[name], ls=LINESTYLES[k % len(LINESTYLES)],
                        label=f"{name} (× ended at {t[-1]:.2f} s)" if early else name)
            if early:
                ax.semilogy(t[-1:], e[-1:], "x", color=color[name], ms=8, mew=2)
        ax.set(ylabel="‖x_d − x‖ [mm]", title=title)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle("position error, report scenario (3 kg payload unknown)")
    return _save(fig, path, dpi=100)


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
        ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]")
        ax.set_title(f"q{k + 1} = ({q[0]:.2f}, {q[1]:.2f}, {q[2]:.1f}, {q[3]:.0f}),  w{k + 1} = {measure(q, p):.4f}",
                     fontsize=9)
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=7)
    fig.suptitle("manipulability ellipses of the report's configurations (planar task)")
    return _save(fig, path)


def interval_estimates(stats: dict, title: str, path: Path) -> Path:
    """A scenario's statistics over runs × tasks (:mod:`scara_evals.statistics`): per method the IQM of the RMS error
    [mm] with its bootstrap interval (log axis when they span more than a decade), and, if pairs were compared, the
    probability that A has a lower error than B with its interval."""
    methods, compared = stats["methods"], stats["probability_of_improvement"]
    level = f"{stats['confidence']:.0%}"
    rows = max(len(methods), len(compared), 2)
    fig, axes = plt.subplots(1, 2 if compared else 1, figsize=(13 if compared else 7, 1.2 + 0.35 * rows),
                             squeeze=False)
    ax = axes[0, 0]
    names = list(methods)[::-1]  # the first method on top
    iqm = np.array([methods[n]["iqm"] for n in names])
    low, high = (np.array([methods[n][k] for n in names]) for k in ("iqm_ci_low", "iqm_ci_high"))
    for i, n in enumerate(names):
        color = "tab:orange" if methods[n]["n_runs"] > 1 else "tab:blue"
        ax.errorbar(iqm[i], i, xerr=[[iqm[i] - low[i]], [high[i] - iqm[i]]], fmt="o", color=color, capsize=3, ms=4)
    ax.set_yticks(range(len(names)), [f"{n} ({methods[n]['n_runs']} × {methods[n]['n_tasks']})" for n in names],
              fontsize=7)
    if high.max() > 10 * max(low.min(), 1e-12):
        ax.set_xscale("log")
    ax.set(xlabel=f"IQM of {stats['metric']} [mm] (lower is better), {level} CI", ylabel="method (runs × tasks)",
           title="IQM over runs × tasks (orange: several runs)")
    ax.grid(alpha=0.3, which="both", axis="x")
    if compared:
        ax = axes[0, 1]
        labels = [f"{c['a']} < {c['b']}" for c in compared][::-1]
        p = np.array([c["probability"] for c in compared])[::-1]
        lo, hi = (np.array([c[k] for c in compared])[::-1] for k in ("ci_low", "ci_high"))
        ax.errorbar(p, range(len(p)), xerr=[p - lo, hi - p], fmt="o", color="tab:green", capsize=3, ms=4)
        ax.axvline(0.5, color="k", lw=0.8, ls="--")
        ax.set_yticks(range(len(p)), labels, fontsize=7)
        ax.set(xlim=(-0.02, 1.02), xlabel=f"P(A has a lower error than B), {level} CI",
               title="probability of improvement")
        ax.grid(alpha=0.3, axis="x")
    fig.suptitle(f"{title} — {len(stats['tasks'])} tasks, {stats['reps']} bootstrap replications", fontsize=9)
    return _save(fig, path)
