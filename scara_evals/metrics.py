"""Every figure of a run, computed from the rollout's arrays only (so training logs and evaluations agree).

Units: positions in mm, angles in mrad, torques in the joints' units (N m, N m, N, N m), time in s.
"""

from __future__ import annotations

import math

import numpy as np

from scara_evals.rollout import RolloutLog
from scara_gym.kinematics import forward_rows
from scara_gym.tracking import wrap  # the one angle wrapping, [−π, π)

AXES = ("x", "y", "z")
SETTLE_MM = 0.1  #: the band of the settling time after a pick or a place [mm]
TRANSIENT_WINDOW_S = 0.5  #: the window after a pick or a place in which the peak error is taken [s]
JOINTS = ("theta1", "theta2", "d3", "theta4")
REVERSAL_WINDOW_S = 0.05  #: half-width of the window around a velocity reversal [s]
REVERSAL_JOINTS = (0, 1)  #: the joints whose reversals show friction at the tool: θ1, θ2
VIBRATION_BAND_HZ = (5.0, 60.0)  #: the band of the tool acceleration taken as vibration [Hz]

#: name → meaning, for the report's legend (per-axis and per-joint variants are suffixed _x.., _theta1..).
METRIC_DOCS: dict[str, str] = {
    "pos_rms_mm": "RMS of ‖x_d − x‖ over (x, y, z), whole episode [mm]",
    "pos_max_mm": "max of ‖x_d − x‖ [mm]",
    "pos_rms_mm_{axis}": "RMS of the error along one axis [mm]",
    "pos_max_mm_{axis}": "max |error| along one axis [mm]",
    "ori_rms_mrad": "RMS of the wrapped orientation error φ_d − φ [mrad]",
    "ori_max_mrad": "max |φ_d − φ| wrapped [mrad]",
    "steady_state_mm": "mean ‖e_p‖ over the last second of the hold after the path [mm]",
    "itae": "∫ t ‖e_p‖ dt over the episode [m s²]",
    "point_errors_mm": "‖e_p‖ at each knot time of the path (the 21 points) [mm]",
    "tau_rms_{joint}": "RMS torque/force of a joint",
    "tau_peak_{joint}": "peak |torque/force| of a joint",
    "tau_sq_integral": "∫ ‖τ‖² dt, all joints",
    "energy_j": "mechanical energy ∫ Σ|τ_i q̇_i| dt [J]",
    "saturation_fraction": "fraction of physics steps at which a joint torque hit its effort limit",
    "chattering_per_s": "total variation Σ_k Σ_i |τ_i,k − τ_i,k−1| per second of the episode",
    "compute_mean_us": "mean compute time of the policy/controller per control step [µs]",
    "compute_p99_us": "99th percentile of the compute time per control step [µs]",
    "compute_budget_fraction": "compute_p99 / the control period (the budget: 1 ms for the baselines)",
    "diverged": "1 if the simulation diverged",
    "duration_s": "simulated time [s]",
    "planned_duration_s": "the episode's full length had it not ended early: path + hold, or the window [s]",
    "termination": "why the episode ended early (diverged, position_error, ...; scara_gym.tracking.TERMINATIONS); "
                   "empty when it ran to its end",
    "ended_early": "1 if the episode ended early (its metrics cover only duration_s: not comparable with a full run)",
    # what the drives make meaningful (defined on every run)
    "reversal_rms_mm": f"RMS of ‖e_p‖ within ±{REVERSAL_WINDOW_S * 1e3:g} ms of each velocity reversal of θ1 or θ2 "
                       "(a sign change of q̇_d: friction's quadrant glitches) [mm]; NaN if the path has none",
    "reversal_max_mm": "max of ‖e_p‖ in the same windows [mm]",
    "vibration_rms_m_s2": f"RMS of the tool's acceleration (x, y, z) in the {VIBRATION_BAND_HZ[0]:g}–"
                          f"{VIBRATION_BAND_HZ[1]:g} Hz band (second differences of x, Hann-windowed "
                          "periodogram) [m/s²]; NaN if the run is shorter than a period of the band's low end or "
                          "its sampling cannot see the high end",
    "measured_pos_rms_mm": "RMS of ‖x_d − k(q_measured)‖: the tool error the controllers' measurement shows (motor "
                           "side under a drive) [mm]",
    "unseen_rms_mm": "RMS of ‖k(q_measured) − x‖: the tool error the measurement does not see (the joints' "
                     "deflection, the encoders' quantum and delay) [mm]",
    "unseen_max_mm": "max of ‖k(q_measured) − x‖ [mm]",
    # pick-and-place runs only (a log with carry_times)
    "pos_rms_mm_before": "pick_place: RMS ‖e_p‖ before the pick (no payload) [mm]",
    "pos_rms_mm_carrying": "pick_place: RMS ‖e_p‖ while the payload is carried [mm]",
    "pos_rms_mm_after": "pick_place: RMS ‖e_p‖ after the place (no payload) [mm]",
    "{change}_peak_mm": f"pick_place: peak ‖e_p‖ in the {TRANSIENT_WINDOW_S:g} s after the pick / the place "
                        "(change = pick, place; cut at the next change) [mm]",
    "{change}_settle_s": f"pick_place: time from the change until ‖e_p‖ stays ≤ {SETTLE_MM:g} mm up to the next "
                         "change or the episode's end [s]: 0 if it never leaves the band, inf if it never settles, "
                         "NaN if the change is not in the run",
}


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a)))) if len(a) else math.nan


def metrics(log: RolloutLog) -> dict[str, float | list[float] | str]:
    """All metrics of one run (see :data:`METRIC_DOCS`)."""
    t = log.t
    e = np.asarray(log.error, dtype=float)
    ep = np.linalg.norm(e[:, :3], axis=1)
    ephi = np.abs(wrap(e[:, 3]))
    dt = np.diff(t, prepend=t[0])  # weight of each sample (row 0 has none)
    out: dict[str, float | list[float] | str] = {"name": log.name}
    out["pos_rms_mm"] = 1e3 * _rms(ep)
    out["pos_max_mm"] = 1e3 * float(ep.max())
    for i, axis in enumerate(AXES):
        out[f"pos_rms_mm_{axis}"] = 1e3 * _rms(e[:, i])
        out[f"pos_max_mm_{axis}"] = 1e3 * float(np.abs(e[:, i]).max())
    out["ori_rms_mrad"] = 1e3 * _rms(ephi)
    out["ori_max_mrad"] = 1e3 * float(ephi.max())
    hold = t >= max(log.path_duration, t[-1] - 1.0)
    out["steady_state_mm"] = 1e3 * float(ep[hold].mean()) if hold.any() and t[-1] > log.path_duration else math.nan
    out["itae"] = float(np.sum(t * ep * dt))
    knots = np.asarray(log.knot_times)
    idx = np.clip(np.searchsorted(t, knots - 1e-9), 0, len(t) - 1)
    out["point_errors_mm"] = [1e3 * float(ep[i]) if abs(t[i] - k) < 1e-6 else math.nan for i, k in zip(idx, knots,
                                                                                                      strict=True)]
    tau = np.asarray(log.tau, dtype=float)[1:]  # row 0 is the reset: nothing applied yet
    qd = np.asarray(log.qd, dtype=float)[:-1]  # the velocity at the start of each step
    w = np.diff(t)
    for i, joint in enumerate(JOINTS):
        out[f"tau_rms_{joint}"] = _rms(tau[:, i])
        out[f"tau_peak_{joint}"] = float(np.abs(tau[:, i]).max()) if len(tau) else math.nan
    out["tau_sq_integral"] = float(np.sum(np.sum(tau**2, axis=1) * w))
    out["energy_j"] = float(np.sum(np.sum(np.abs(tau * qd), axis=1) * w))
    substeps = max(1, int(round(log.control_dt / log.physics_dt)))
    out["saturation_fraction"] = float(np.sum(log.saturated[1:]) / max(1, len(tau) * substeps))
    span = t[-1] - t[0]
    out["chattering_per_s"] = float(np.abs(np.diff(tau, axis=0)).sum() / span) if span > 0 and len(tau) > 1 else 0.0
    ct = np.asarray(log.compute_time, dtype=float)[1:]
    out["compute_mean_us"] = 1e6 * float(ct.mean()) if len(ct) else math.nan
    out["compute_p99_us"] = p99_us = 1e6 * float(np.percentile(ct, 99)) if len(ct) else math.nan
    out["compute_budget_fraction"] = p99_us * 1e-6 / log.control_dt
    out["diverged"] = float(log.diverged)
    out["duration_s"] = float(span)
    out["planned_duration_s"] = float(log.episode_duration)
    out["termination"] = log.termination
    out["ended_early"] = float(log.termination != "")
    if log.carry_times is not None:
        out.update(carrying_metrics(t, ep, np.asarray(log.carrying, dtype=bool)))
    out.update(drive_metrics(log, ep))
    return out


def drive_metrics(log: RolloutLog, ep: np.ndarray) -> dict[str, float]:
    """Velocity-reversal error, vibration and measured-against-true tool error of a run (see
    :data:`METRIC_DOCS`), ``ep`` its ‖e_p‖ per row [m]."""
    t = log.t
    out: dict[str, float] = {}
    near = reversal_windows(t, np.asarray(log.qd_ref, dtype=float)) if len(log.qd_ref) else np.zeros(len(t), bool)
    out["reversal_rms_mm"] = 1e3 * _rms(ep[near])
    out["reversal_max_mm"] = 1e3 * float(ep[near].max()) if near.any() else math.nan
    out["vibration_rms_m_s2"] = band_rms(np.asarray(log.x, dtype=float)[:, :3], log.control_dt, VIBRATION_BAND_HZ)
    if len(log.q_measured) and log.params is not None:
        seen = forward_rows(np.ascontiguousarray(log.q_measured, dtype=float), log.params)[:, :3]
        x, x_ref = np.asarray(log.x, dtype=float)[:, :3], np.asarray(log.x_ref, dtype=float)[:, :3]
        unseen = np.linalg.norm(seen - x, axis=1)
        out["measured_pos_rms_mm"] = 1e3 * _rms(np.linalg.norm(x_ref - seen, axis=1))
        out["unseen_rms_mm"], out["unseen_max_mm"] = 1e3 * _rms(unseen), 1e3 * float(unseen.max())
    else:
        out["measured_pos_rms_mm"] = out["unseen_rms_mm"] = out["unseen_max_mm"] = math.nan
    return out


def reversal_windows(t: np.ndarray, qd_ref: np.ndarray) -> np.ndarray:
    """Rows (T,) within ±:data:`REVERSAL_WINDOW_S` of a velocity reversal of a joint of :data:`REVERSAL_JOINTS`: a
    row where q̇_d,j changes sign from the last non-zero value before it (a pause at rest between them counts)."""
    near = np.zeros(len(t), dtype=bool)
    for j in REVERSAL_JOINTS:
        moving = np.flatnonzero(qd_ref[:, j] != 0.0)
        if len(moving) < 2:
            continue
        sign = np.sign(qd_ref[moving, j])
        for k in moving[1:][sign[1:] != sign[:-1]].tolist():
            near |= np.abs(t - t[k]) <= REVERSAL_WINDOW_S + 1e-9  # (the grid's rounding: both ends in)
    return near


def acceleration_spectrum(x: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies f [Hz], one-sided amplitudes (F, k) [units/s²]) of the acceleration of the rows ``x`` (T, k)
    sampled every ``dt`` [s]: the Hann-windowed spectrum of the second differences, the mean removed, each bin
    divided by the second difference's gain (2 sin(ω dt/2)/dt)²/ω² and scaled so that a sine of amplitude A reads A
    at its bin."""
    a = np.diff(x, n=2, axis=0) / (dt * dt)
    n = len(a)
    window = np.hanning(n)[:, None]  # (the slow motion of the path would leak into the band through a plain cut)
    spectrum = np.abs(np.fft.rfft((a - a.mean(axis=0)) * window, axis=0))
    f = np.fft.rfftfreq(n, dt)
    w = 2.0 * math.pi * f[1:]
    spectrum[1:] /= ((2.0 * np.sin(w * dt / 2.0) / dt) ** 2 / w**2)[:, None]
    return f, spectrum * (2.0 / (n * float(window.mean())))


def band_rms(x: np.ndarray, dt: float, band: tuple[float, float]) -> float:
    """RMS [units/s²] of the acceleration of the rows ``x`` (T, k) sampled every ``dt`` [s], in ``band`` [Hz]
    (Parseval on :func:`acceleration_spectrum`); NaN where the run cannot resolve the band."""
    n = len(x) - 2
    if n < 2 or n * dt < 1.0 / band[0] or 0.5 / dt < band[1]:
        return math.nan
    f, amplitude = acceleration_spectrum(x, dt)
    inside = (f >= band[0]) & (f <= band[1])
    window = np.hanning(n)
    # a bin's amplitude A holds A²/2 of power; the window spreads a sine over bins by mean(w²)/mean(w)²
    power = np.sum(amplitude[inside] ** 2) / 2.0 * float(np.mean(window)) ** 2 / float(np.mean(window**2))
    return float(math.sqrt(power))


def carrying_metrics(t: np.ndarray, ep: np.ndarray, carrying: np.ndarray) -> dict[str, float]:
    """The pick-and-place figures of a run from its rows' times t [s], ‖e_p‖ [m] and carrying flags: RMS before,
    while and after carrying, and the transient after each change (see :data:`METRIC_DOCS`)."""
    picks = np.flatnonzero(carrying[1:] & ~carrying[:-1]) + 1  # the first row of each change
    places = np.flatnonzero(~carrying[1:] & carrying[:-1]) + 1
    rows = np.arange(len(t))
    first_carried = np.flatnonzero(carrying)[0] if carrying.any() else len(t)
    out = {"pos_rms_mm_before": 1e3 * _rms(ep[rows < first_carried]),
           "pos_rms_mm_carrying": 1e3 * _rms(ep[carrying]),
           "pos_rms_mm_after": 1e3 * _rms(ep[~carrying & (rows > first_carried)])}
    changes = np.sort(np.concatenate([picks, places]))
    for name, found in (("pick", picks), ("place", places)):
        if len(found) == 0:
            out[f"{name}_peak_mm"] = out[f"{name}_settle_s"] = math.nan
            continue
        i0 = int(found[0])
        later = changes[changes > i0]
        stop = int(later[0]) if len(later) else len(t)  # the change's phase: up to the next change or the end
        peak, settle = transient(t[i0:stop], ep[i0:stop])
        out[f"{name}_peak_mm"], out[f"{name}_settle_s"] = 1e3 * peak, settle
    return out


def transient(t: np.ndarray, ep: np.ndarray) -> tuple[float, float]:
    """(peak ‖e_p‖ [m] over the first :data:`TRANSIENT_WINDOW_S`, settling time [s]) of a phase starting at a
    change, rows t [s] and ‖e_p‖ [m]: the settling time is from t[0] to the first row after which ‖e_p‖ stays
    within :data:`SETTLE_MM` to the phase's end (0: always within; inf: outside at the end)."""
    window = t < t[0] + TRANSIENT_WINDOW_S
    outside = np.flatnonzero(ep > SETTLE_MM * 1e-3)
    if len(outside) == 0:
        settle = 0.0
    elif outside[-1] == len(t) - 1:
        settle = math.inf
    else:
        settle = float(t[outside[-1] + 1] - t[0])
    return float(ep[window].max()), settle


def ik_metrics(result) -> dict[str, float | str]:
    """Max and RMS of the IK error e = x_d − k(q), during and after the path (position in mm, φ in mrad).

    Only the components the algorithm tracks count (``result.task``: (x, z, φ) for the relaxed J† task).
    """
    e = np.asarray(result.error)
    pos_axes = [i for i in result.task if i < 3]
    ep = np.linalg.norm(e[:, pos_axes], axis=1)
    ephi = np.abs(wrap(e[:, 3])) if 3 in result.task else np.zeros(len(e))
    during, after = result.t <= result.path_duration, result.t > result.path_duration
    out: dict[str, float | str] = {"name": result.name}
    for label, mask in (("during", during), ("after", after)):
        out[f"pos_max_mm_{label}"] = 1e3 * float(ep[mask].max()) if mask.any() else math.nan
        out[f"pos_rms_mm_{label}"] = 1e3 * _rms(ep[mask])
        out[f"ori_max_mrad_{label}"] = 1e3 * float(ephi[mask].max()) if mask.any() else math.nan
        out[f"ori_rms_mrad_{label}"] = 1e3 * _rms(ephi[mask])
    out["pos_final_mm"] = 1e3 * float(ep[-1])
    out["task"] = "".join("xyzφ"[i] for i in result.task)
    return out
