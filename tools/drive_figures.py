"""The drive figures of docs/evals.md#on-real-drives (``make drive-figures``): one controller on the report path on
the ideal, industrial and worn drives — the tool error along the path, a zoom on a velocity reversal of θ1, the
deflection of joints 1 and 2 against their motor torque, the spectrum of the tool's acceleration.

The controller is inverse dynamics with K_D = 20 s⁻¹ and K_P = K_D²/4 on joints 1 and 2, the highest of 5, 10, 20, 30
and 100 s⁻¹ that runs the industrial drives to the end without saturating: the report's K_D = 100 s⁻¹ makes the
sampled motor loop of an elastic joint unstable (the finding of docs/evals.md), so its figures would show the torque
limit, not the drives. No gain of those runs the worn drives both to the end and within a few mm.
"""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import scara_baselines  # noqa: E402
import scara_gym  # noqa: E402, F401  (registers the env)
from scara_evals.metrics import VIBRATION_BAND_HZ, acceleration_spectrum, reversal_windows  # noqa: E402
from scara_gym import drive as drives  # noqa: E402
from scara_gym.mjcf import PHYSICS_DT  # noqa: E402
from scara_gym.tracking import REFERENCE_SLICES  # noqa: E402

OUT = Path(__file__).resolve().parents[1] / "docs" / "img"
PRESETS = ("ideal", "industrial", "worn")
COLOURS = {"ideal": "0.3", "industrial": "tab:blue", "worn": "tab:red"}
KD = 20.0


def controller() -> scara_baselines.Controller:
    return scara_baselines.make("inverse_dynamics", kd=(KD, KD, 250.0, 100.0), kp=(KD * KD / 4, KD * KD / 4, 2000.0,
                                                                                   1250.0))


def run(preset: str) -> dict[str, np.ndarray]:
    """One episode on the report path (3 kg unknown): per 1 ms step the time, ‖e_p‖, the tool position, q̇_d, the
    flex angles and the actuator torques of θ1 and θ2."""
    env = gym.make("Scara-Track-v0", drive=preset, payload_mass=3.0, inner_controller=controller())
    u = env.unwrapped
    obs, info = env.reset(seed=0)
    flex = u.plant.layout.flex_qpos
    rows: dict[str, list] = {k: [] for k in ("t", "e", "x", "qd_ref", "flex", "torque")}
    zero = np.zeros(4, dtype=np.float32)
    while True:
        obs, _, terminated, truncated, info = env.step(zero)
        rows["t"].append(info["t"])
        rows["e"].append(info["position_error"])
        rows["x"].append(info["x"][:3].copy())
        rows["qd_ref"].append(info["reference"][REFERENCE_SLICES["qd_ref"]].copy())
        rows["flex"].append(u.data.qpos[flex].copy() if len(flex) else np.zeros(2))
        rows["torque"].append(u.data.actuator_force[:2].copy())
        if terminated or truncated:
            break
    env.close()
    return {k: np.array(v) for k, v in rows.items()}


def tool_error(logs: dict[str, dict]) -> None:
    fig, ax = plt.subplots(figsize=(9, 3.2))
    for name, log in logs.items():
        ax.semilogy(log["t"], 1e3 * log["e"], color=COLOURS[name], lw=0.8, label=f"{name} (to {log['t'][-1]:.1f} s)")
    ax.set(xlabel="t [s]", ylabel="‖e_p‖ [mm]",
           title=f"tool error on the report path, inverse dynamics (K_D = {KD:g} s⁻¹)")
    ax.legend(fontsize=8)
    _save(fig, "drive_tool_error.png")


def reversal_zoom(logs: dict[str, dict]) -> None:
    ref = logs["ideal"]
    t = ref["t"]
    near = reversal_windows(t, ref["qd_ref"])
    first = t[np.flatnonzero(near)[0]] + 0.05 if near.any() else t[len(t) // 2]
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for name, log in logs.items():
        m = np.abs(log["t"] - first) < 0.4
        if m.any():
            ax.plot(log["t"][m], 1e3 * log["e"][m], color=COLOURS[name], lw=1.0, label=name)
    ax.axvline(first, color="0.6", ls=":", lw=0.8)
    ax.set(xlabel="t [s]", ylabel="‖e_p‖ [mm]", title=f"around the velocity reversal at t = {first:.2f} s")
    ax.legend(fontsize=8)
    _save(fig, "drive_reversal_zoom.png")


def deflection(logs: dict[str, dict]) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for j, ax in enumerate(axes):
        for name in ("industrial", "worn"):
            log = logs[name]
            ax.plot(1e3 * log["flex"][:, j], log["torque"][:, j], color=COLOURS[name], lw=0.5, alpha=0.7,
                    label=f"{name}: motor torque")
            d = drives.PRESETS[name]
            phi = np.linspace(-np.abs(log["flex"][:, j]).max(), np.abs(log["flex"][:, j]).max(), 100)
            ax.plot(1e3 * phi, d.stiffness[j] * phi + d.hardening[j] * phi**3, color=COLOURS[name], ls="--", lw=1.2,
                    label=f"{name}: spring K1φ + cφ³")
        ax.set(xlabel=f"deflection φ{j + 1} = link − motor [mrad]", ylabel=f"τ{j + 1} [N m]", title=f"joint {j + 1}")
        ax.legend(fontsize=7)
    _save(fig, "drive_deflection.png")


def spectrum(logs: dict[str, dict]) -> None:
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for name, log in logs.items():
        if len(log["x"]) < 1000:
            continue
        f, amplitude = acceleration_spectrum(log["x"], PHYSICS_DT)  # (the runs' control period)
        amp = np.sqrt((amplitude**2).sum(axis=1))  # over x, y, z
        ax.loglog(f[1:], amp[1:], color=COLOURS[name], lw=0.7, label=f"{name} ({log['t'][-1]:.1f} s)")
    ax.axvspan(*VIBRATION_BAND_HZ, color="0.9", zorder=0)
    ax.set(xlabel="f [Hz]", ylabel="|a(f)| [m/s²]", title="tool acceleration spectrum (band of vibration_rms shaded)")
    ax.legend(fontsize=8)
    _save(fig, "drive_spectrum.png")


def _save(fig, name: str) -> None:
    fig.tight_layout()
    fig.savefig(OUT / name, dpi=90)
    plt.close(fig)
    print(f"wrote docs/img/{name}")


def main() -> int:
    logs = {name: run(name) for name in PRESETS}
    tool_error(logs)
    reversal_zoom(logs)
    deflection(logs)
    spectrum(logs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
