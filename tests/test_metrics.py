"""Metrics on synthetic logs with known answers."""

import math

import numpy as np
import pytest

from scara_baselines.clik import IKResult
from scara_evals.metrics import ik_metrics, metrics, wrap
from scara_evals.rollout import RolloutLog


def _log(t, error=None, tau=None, qd=None, saturated=None, compute=None, path_duration=None, knots=None):
    n = len(t)
    return RolloutLog(
        name="synthetic", t=t, q=np.zeros((n, 4)), qd=np.zeros((n, 4)) if qd is None else qd, x=np.zeros((n, 4)),
        x_ref=np.zeros((n, 4)), error=np.zeros((n, 4)) if error is None else error,
        tau=np.zeros((n, 4)) if tau is None else tau,
        compute_time=np.full(n, 1e-5) if compute is None else compute,
        clipped=np.zeros(n, dtype=int), saturated=np.zeros(n, dtype=int) if saturated is None else saturated,
        effort_limits=np.array([100.0, 50.0, 300.0, 10.0]), path_duration=t[-1] if path_duration is None else
        path_duration, knot_times=np.array([0.0]) if knots is None else knots, control_dt=t[1] - t[0],
        physics_dt=0.001, payload_mass=3.0, diverged=False, termination="")


T = np.round(np.arange(0, 10.0 + 1e-9, 0.001), 9)


def test_constant_offset():
    e = np.zeros((len(T), 4))
    e[:, 0], e[:, 1], e[:, 2] = 0.003, -0.004, 0.0  # a 3-4-5 offset of 5 mm
    m = metrics(_log(T, error=e, path_duration=8.0, knots=np.array([0.0, 2.0, 4.0])))
    assert m["pos_rms_mm"] == pytest.approx(5.0) and m["pos_max_mm"] == pytest.approx(5.0)
    assert m["pos_rms_mm_x"] == pytest.approx(3.0) and m["pos_max_mm_y"] == pytest.approx(4.0)
    assert m["steady_state_mm"] == pytest.approx(5.0)
    assert m["point_errors_mm"] == pytest.approx([5.0, 5.0, 5.0])
    # ITAE of a constant: e·T²/2 (left Riemann sum on the grid)
    assert m["itae"] == pytest.approx(0.005 * 10.0**2 / 2, rel=1e-3)


def test_sinusoid_rms_and_max():
    e = np.zeros((len(T), 4))
    e[:, 2] = 0.002 * np.sin(2 * np.pi * 1.0 * T)  # whole periods: RMS = A/√2
    m = metrics(_log(T, error=e))
    assert m["pos_rms_mm"] == pytest.approx(2.0 / math.sqrt(2), rel=1e-3)
    assert m["pos_max_mm"] == pytest.approx(2.0, rel=1e-6)


def test_orientation_error_is_wrapped():
    e = np.zeros((len(T), 4))
    e[:, 3] = 2 * np.pi + 0.01  # a full turn plus 10 mrad is a 10 mrad error
    m = metrics(_log(T, error=e))
    assert m["ori_rms_mrad"] == pytest.approx(10.0) and m["ori_max_mrad"] == pytest.approx(10.0)
    assert wrap(np.array([np.pi - 1e-9, -np.pi, 3 * np.pi / 2])) == pytest.approx([np.pi - 1e-9, -np.pi, -np.pi / 2])


def test_torque_step_total_variation_saturation_and_energy():
    tau = np.zeros((len(T), 4))
    tau[T >= 5.0, 0] = 20.0  # one step of 20 N m at t = 5 s
    sat = np.zeros(len(T), dtype=int)
    sat[T >= 9.0] = 1  # the last second at the limit: 10 % of the physics steps (1 per control step)
    qd = np.zeros((len(T), 4))
    qd[:, 0] = 0.5
    m = metrics(_log(T, tau=tau, saturated=sat, qd=qd))
    assert m["chattering_per_s"] == pytest.approx(20.0 / 10.0)
    assert m["saturation_fraction"] == pytest.approx(0.1, abs=1e-3)
    assert m["tau_peak_theta1"] == 20.0 and m["tau_rms_theta1"] == pytest.approx(20.0 / math.sqrt(2), rel=1e-3)
    assert m["energy_j"] == pytest.approx(20.0 * 0.5 * 5.0, rel=1e-3)  # |τ q̇| for the last 5 s
    assert m["tau_sq_integral"] == pytest.approx(400.0 * 5.0, rel=1e-3)
    # a chattering signal: ±1 N m alternating each ms has TV 2 per step
    tau2 = np.zeros((len(T), 4))
    tau2[:, 1] = np.where(np.arange(len(T)) % 2 == 0, 1.0, -1.0)
    assert metrics(_log(T, tau=tau2))["chattering_per_s"] == pytest.approx(2.0 * (len(T) - 2) / 10.0)


def test_compute_time_statistics():
    ct = np.full(len(T), 1e-4)
    ct[::100] = 5e-4  # 1 % of the steps are slow
    m = metrics(_log(T, compute=ct))
    assert m["compute_mean_us"] == pytest.approx(104.0, rel=1e-2)
    assert 100.0 <= m["compute_p99_us"] <= 500.0
    assert m["compute_budget_fraction"] == pytest.approx(m["compute_p99_us"] / 1000.0)  # 1 ms control period


def test_ik_metrics_split_during_and_after():
    t = np.arange(0, 50.001, 0.001)
    e = np.zeros((len(t), 4))
    e[t <= 40.0, 0] = 1e-3
    e[t > 40.0, 0] = 1e-7
    r = IKResult("x", t, np.zeros((len(t), 4)), np.zeros((len(t), 4)), np.zeros((len(t), 4)), np.zeros((len(t), 4)),
                 e, 40.0)
    m = ik_metrics(r)
    assert m["pos_max_mm_during"] == pytest.approx(1.0) and m["pos_max_mm_after"] == pytest.approx(1e-4)
    assert m["pos_final_mm"] == pytest.approx(1e-4)


def _pick_place_log(e: np.ndarray, carrying: np.ndarray):
    import dataclasses

    return dataclasses.replace(_log(T, error=e), carrying=carrying, carry_times=(2.0, 6.0))


def test_pick_place_rms_is_split_before_while_and_after_carrying():
    carrying = (T >= 2.0 - 1e-9) & (T < 6.0 - 1e-9)
    e = np.zeros((len(T), 4))
    e[:, 0] = np.where(T < 2.0 - 1e-9, 1e-3, np.where(carrying, 2e-3, 3e-3))
    m = metrics(_pick_place_log(e, carrying))
    assert m["pos_rms_mm_before"] == pytest.approx(1.0)
    assert m["pos_rms_mm_carrying"] == pytest.approx(2.0)
    assert m["pos_rms_mm_after"] == pytest.approx(3.0)
    assert "pick_peak_mm" not in metrics(_log(T, error=e))  # only a pick-and-place run has them


def test_pick_place_transients_peak_and_settling_time():
    """After the pick (t = 2 s) ‖e‖ jumps to 0.5 mm and decays as 0.5·exp(−(t − 2)/0.1) mm: it stays within 0.1 mm
    from 0.1·ln 5 s on; after the place (t = 6 s) it rises to 0.2 mm and stays: it never settles."""
    carrying = (T >= 2.0 - 1e-9) & (T < 6.0 - 1e-9)
    e = np.zeros((len(T), 4))
    s = T - 2.0
    e[:, 1] = np.where(carrying, 0.5e-3 * np.exp(-s / 0.1), 0.0)
    e[T >= 6.0 - 1e-9, 1] = 0.2e-3
    m = metrics(_pick_place_log(e, carrying))
    assert m["pick_peak_mm"] == pytest.approx(0.5)
    assert m["pick_settle_s"] == pytest.approx(0.1 * math.log(5.0), abs=1.5e-3)
    assert m["place_peak_mm"] == pytest.approx(0.2) and m["place_settle_s"] == math.inf
    calm = np.zeros((len(T), 4))
    quiet = metrics(_pick_place_log(calm, carrying))
    assert quiet["pick_settle_s"] == 0.0 and quiet["place_settle_s"] == 0.0 and quiet["pick_peak_mm"] == 0.0
    never = metrics(_pick_place_log(calm, np.zeros(len(T), bool)))  # the pick is not in the run
    assert math.isnan(never["pick_peak_mm"]) and math.isnan(never["pick_settle_s"])
    assert math.isnan(never["pos_rms_mm_carrying"]) and never["pos_rms_mm_before"] == 0.0


def test_a_rollout_logs_the_carrying_flag_and_the_pick_place_times():
    import scara_baselines
    from scara_evals.rollout import rollout
    from scara_gym.trajectory import Trajectory

    pts = np.array([[0.5, -0.4, 0.2, 0.0], [0.6, 0.0, 0.3, 0.5], [0.4, 0.3, 0.2, 0.0], [0.5, -0.4, 0.2, 0.0]])
    log = rollout(scara_baselines.make("inverse_dynamics"), seed=0, payload_mass=3.0, pick_place=(1, 2),
                  hold_time=0.5, trajectory=Trajectory(pts, ["stop"] * 4, 1.5, 0.7))
    assert log.carry_times == (1.5, 3.0)
    np.testing.assert_array_equal(log.carrying, (log.t >= 1.5 - 1e-9) & (log.t < 3.0 - 1e-9))
    m = metrics(log)
    for key in ("pos_rms_mm_before", "pos_rms_mm_carrying", "pos_rms_mm_after", "pick_peak_mm", "place_peak_mm"):
        assert np.isfinite(m[key]) and m[key] > 0.0, key
    assert m["pick_peak_mm"] <= m["pos_max_mm"]


def test_band_rms_of_a_sinusoid_inside_and_outside_the_band():
    """A 20 Hz tool oscillation of amplitude A: its acceleration's RMS is A·ω²/√2, at 1 ms and at 8 ms sampling
    (where the second difference alone would give 20 % less); a 1 Hz motion and a 100 Hz one lie outside the 5–60 Hz
    band."""
    from scara_evals.metrics import VIBRATION_BAND_HZ, band_rms

    dt, amplitude = 0.001, 1e-4
    t = np.arange(0.0, 2.0, dt)
    w = 2 * np.pi * 20.0
    x = np.stack([amplitude * np.sin(w * t), 0 * t, 0 * t], axis=1)
    assert band_rms(x, dt, VIBRATION_BAND_HZ) == pytest.approx(amplitude * w**2 / np.sqrt(2), rel=2e-3)
    coarse = np.arange(0.0, 4.0, 0.008)
    x8 = np.stack([amplitude * np.sin(w * coarse), 0 * coarse, 0 * coarse], axis=1)
    assert band_rms(x8, 0.008, VIBRATION_BAND_HZ) == pytest.approx(amplitude * w**2 / np.sqrt(2), rel=5e-3)
    for f in (1.0, 100.0):
        slow = np.stack([np.sin(2 * np.pi * f * t)] * 3, axis=1)
        assert band_rms(slow, dt, VIBRATION_BAND_HZ) < 1e-3 * (2 * np.pi * f) ** 2
    assert np.isnan(band_rms(x[:100], dt, VIBRATION_BAND_HZ))  # 0.1 s: shorter than a 5 Hz period
    assert np.isnan(band_rms(x[::10], 0.01, VIBRATION_BAND_HZ))  # 100 Hz sampling cannot see 60 Hz


def test_reversal_windows_mark_sign_changes_across_a_pause():
    from scara_evals.metrics import REVERSAL_WINDOW_S, reversal_windows

    t = np.arange(0.0, 3.0, 0.001)
    qd = np.zeros((len(t), 4))
    qd[:, 0] = np.where(t < 1.0, 0.5, np.where(t < 1.2, 0.0, -0.5))  # θ1 reverses across a 0.2 s pause
    qd[:, 1] = 0.3  # θ2 never reverses
    qd[:, 2] = np.sign(np.sin(2 * np.pi * t))  # d3's reversals do not count
    near = reversal_windows(t, qd)
    k = int(np.flatnonzero(t >= 1.2)[0])
    assert near[k] and near[np.abs(t - (t[k] - REVERSAL_WINDOW_S)) < 1e-9].all()
    assert near.sum() == 2 * int(round(REVERSAL_WINDOW_S / 0.001)) + 1
    assert not reversal_windows(t, np.ones((len(t), 4))).any()


def test_measured_and_unseen_errors_of_a_drive_run():
    """On the industrial drives the encoders' tool pose differs from the true one (deflection, delay): unseen > 0;
    on the ideal robot the measurement is the truth: unseen = 0 and the measured error is the true one."""
    import scara_baselines
    from scara_evals.rollout import rollout

    kw = {"trajectory": "report", "hold_time": 0.0, "window": 0.6}
    ideal = metrics(rollout(scara_baselines.make("pd_gravity"), **kw))
    assert ideal["unseen_max_mm"] == 0.0 and ideal["measured_pos_rms_mm"] == pytest.approx(ideal["pos_rms_mm"])
    drive = metrics(rollout(scara_baselines.make("pd_gravity"), drive="industrial", **kw))
    assert drive["unseen_rms_mm"] > 1e-4
