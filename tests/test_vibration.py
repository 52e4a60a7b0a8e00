"""The vibration guard (scara_baselines.vibration): its filter against scipy's, when it lowers K_D, and what it does
on the robots: nothing where nothing rings, the worn run that rang kept on the path."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

import scara_baselines
from scara_baselines import vibration
from scara_baselines.datasheet import RIGID, Datasheet
from scara_baselines.identification.model import IdentifiedModel
from scara_baselines.vibration import Guard
from scara_evals.learned import datasheet_of, preset_of
from scara_evals.metrics import metrics
from scara_evals.rollout import rollout
from scara_evals.scenarios import SCENARIOS
from scara_gym.params import ScaraParams
from scara_gym.task import Task
from scara_gym.trajectory import report_trajectory

DT = 0.001
SLOW = 20.0  #: [1/s] growth of a driven ring: fast/slow mean square (1 + 2σ·50 ms)/(1 + 2σ·5 ms) = 2.5, below 5
FAST = 200.0  #: [1/s] growth of a loop without phase margin: the ratio 7, above 5
DOCS = Path(__file__).resolve().parents[1] / "docs"
SHEET = Datasheet((2.5e4, 5.7e3, RIGID, RIGID), 0.0027)


def _gains(arms: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """The placed K_P, K_D, K_I (3, 4) of ω = (20, 25, 60, 40) rad/s and their rows (3, arms, 4)."""
    w = np.array([20.0, 25.0, 60.0, 40.0])
    placed = np.stack([3 * w**2, 3 * w, w**3])
    return placed, np.tile(placed[:, None], (1, arms, 1))


def _run(guard: Guard, ev: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
    """The gain rows (steps, 3, N, 4) after each update with the velocity errors ``ev`` (steps, N, 4), on ``rows``
    (3, N, 4; lowered in place) or on the placed ones."""
    placed, placed_rows = _gains(ev.shape[1])
    rows = placed_rows if rows is None else rows
    out = []
    for e in ev:
        guard.update(np.ascontiguousarray(e), np.zeros_like(e), 0, placed, rows)
        out.append(rows.copy())
    return np.array(out)


def test_the_mean_square_is_scipys_band_pass_averaged():
    rng = np.random.default_rng(0)
    ev = rng.normal(size=(2000, 3, 4))
    guard = Guard(3, (0, 1), np.array([0.0, 0.0]), DT)  # gain 0: the level stays 0, nothing is lowered
    _run(guard, ev)
    sos = signal.butter(2, vibration.BAND_HZ, "bandpass", fs=1 / DT, output="sos")
    band = signal.sosfilt(sos, ev[:, :, :2], axis=0)
    for tau, mean_square in ((vibration.TIME_CONSTANT, guard.mean_square),
                             (vibration.FAST_TIME_CONSTANT, guard.fast_mean_square)):
        a = DT / tau
        averaged = signal.lfilter([a], [1.0, a - 1.0], band**2, axis=0)[-1]
        np.testing.assert_allclose(mean_square, averaged, rtol=1e-9)


def _sine(hz: float, amplitude: float, steps: int, arm: int = 0, joint: int = 0, arms: int = 2,
          growth: float | None = SLOW, start: float = 1e-4) -> np.ndarray:
    """A sine of ``amplitude`` on one arm's joint, grown into from ``start`` × amplitude at e^{growth·t} (``growth``
    [1/s], a logistic envelope: the default a ring the path drives up slowly, the guard's K_D-then-ω sequence; None:
    the whole amplitude from t = 0)."""
    t = DT * np.arange(steps)
    envelope = amplitude if growth is None else amplitude / (1.0 + (1.0 / start - 1.0) * np.exp(-growth * t))
    ev = np.zeros((steps, arms, 4))
    ev[:, arm, joint] = envelope * np.sin(2 * np.pi * hz * t)
    return ev


def _amplitude(hz: float, level: float, kd: float, gain: float) -> float:
    """The sine amplitude of q̃̇ whose band-passed RMS makes ``level`` through K_D and the gain."""
    _, h = signal.sosfreqz(signal.butter(2, vibration.BAND_HZ, "bandpass", fs=1 / DT, output="sos"), [hz], fs=1 / DT)
    return level * np.sqrt(2.0) / (abs(h[0]) * kd * gain)


GAIN = np.array([0.05, 0.1])


def test_a_ring_lowers_kd_then_omega_to_their_floors_on_that_arm_alone():
    placed, _ = _gains()
    ev = _sine(50.0, _amplitude(50.0, 20.0 * vibration.THRESHOLD, placed[1, 0], GAIN[0]), 1000)
    rows = _run(Guard(2, (0, 1), GAIN, DT), ev)
    kp, kd, ki = (rows[:, g, 0, 0] / placed[g, 0] for g in range(3))
    steps = np.flatnonzero(np.diff(kd)) + 1
    f, g = vibration.FLOOR, vibration.OMEGA_FLOOR
    velocity, omega = np.array([0.5, 0.25, f, f, f]), np.array([1.0, 1.0, 1.0, 0.5, g])  # K_D's own, then ω's
    np.testing.assert_allclose(kd[steps], velocity * omega)
    np.testing.assert_allclose(kp[steps], omega**2)
    np.testing.assert_allclose(ki[steps], omega**3)
    assert len(steps) == 5 and kd[-1] == pytest.approx(f * g, rel=1e-12)  # no lower than the floors
    gaps = np.diff(steps)
    assert (gaps >= round(vibration.HOLDOFF / DT) + 1).all()  # at most once per hold-off
    np.testing.assert_allclose(rows[:, :, 0, 1] / placed[:, 1], rows[:, :, 0, 0] / placed[:, 0], rtol=1e-12)  # θ2: θ1's
    np.testing.assert_array_equal(rows[:, :, 0, 2:], np.broadcast_to(placed[:, 2:], (1000, 3, 2)))  # d3, θ4 keep
    np.testing.assert_array_equal(rows[:, :, 1], np.broadcast_to(placed, (1000, 3, 4)))  # the quiet arm: the rule's


def test_a_ring_that_grows_by_itself_takes_kd_straight_to_the_delay_floor():
    """A 50 Hz ring growing at σ = 200 /s from a level of 5e-5 to 1000 × the threshold: the first step, before the
    slow level reaches the threshold, sets K_D's factor to FLOOR with K_P and K_I kept; then ω steps, each as
    soon as the hold-off allows. Grown at σ = 30 /s (fast/slow mean square ≈ 3.1, peaks 4 < 5), its first step is
    K_D × SHRINK."""
    placed, _ = _gains()
    amplitude = _amplitude(50.0, 1e3 * vibration.THRESHOLD, placed[1, 0], GAIN[0])
    ev = _sine(50.0, amplitude, 400, growth=FAST, start=1e-7)
    rows = _run(Guard(2, (0, 1), GAIN, DT), ev)
    kp, kd, ki = (rows[:, g, 0, 0] / placed[g, 0] for g in range(3))
    steps = np.flatnonzero(np.diff(kd, prepend=1.0))
    omega = np.array([1.0, vibration.SHRINK, vibration.OMEGA_FLOOR])
    np.testing.assert_allclose(kd[steps], vibration.FLOOR * omega)
    np.testing.assert_allclose(kp[steps], omega**2)
    np.testing.assert_allclose(ki[steps], omega**3)
    assert (np.diff(steps) == round(vibration.HOLDOFF / DT) + 1).all()
    before = Guard(2, (0, 1), GAIN, DT)
    _run(before, ev[:steps[0] + 1])
    slow_level = np.sqrt(before.mean_square[0, 0]) * placed[1, 0] * GAIN[0]
    assert slow_level < vibration.GROWTH_LEVEL < vibration.THRESHOLD  # the fast level's trigger, not the slow one's
    slow = _run(Guard(2, (0, 1), GAIN, DT), _sine(50.0, amplitude, 1000, growth=30.0, start=1e-7))[:, 1, 0, 0]
    assert slow[np.flatnonzero(slow < placed[1, 0])[0]] == vibration.SHRINK * placed[1, 0]


def _unseen(guard: Guard, ev: np.ndarray, rows: np.ndarray) -> None:
    """Feed ``guard`` the velocity errors ``ev`` while its gain is 0 (it sees no level, so it acts on none), then
    give its gain back."""
    gain = guard.gain.copy()
    guard.gain[:] = 0.0
    _run(guard, ev, rows)
    guard.gain[:] = gain


def _established(guard: Guard, level: float, steps: int = 400) -> np.ndarray:
    """A steady 50 Hz ring on arm 0's θ1 of ``level`` (at the rule's K_D) established :func:`_unseen`, then seen:
    the rows after each of ``steps`` further calls."""
    placed, rows = _gains()
    ev = _sine(50.0, _amplitude(50.0, level, placed[1, 0], guard.gain[0]), 600 + steps, growth=None)
    _unseen(guard, ev[:600], rows)
    return _run(guard, ev[600:], rows)


def test_an_established_ring_steps_once_per_hold_off_and_stops_when_the_level_falls():
    """A steady ring the guard starts to see at 20 × the threshold (fast/slow ratio 1: the 50 ms path): steps
    every HOLDOFF + 1 calls to both floors. At 3 × the threshold the level, from the current K_D, falls below the
    threshold after K_D × ¼: no further step."""
    placed, _ = _gains()
    kd = _established(Guard(2, (0, 1), GAIN, DT), 20.0 * vibration.THRESHOLD)[:, 1, 0, 0] / placed[1, 0]
    steps = np.flatnonzero(np.diff(kd, prepend=1.0))
    np.testing.assert_allclose(kd[steps], [0.5, 0.25, 0.2, 0.1, 0.2 * vibration.OMEGA_FLOOR])
    assert (np.diff(steps) == round(vibration.HOLDOFF / DT) + 1).all()
    kd = _established(Guard(2, (0, 1), GAIN, DT), 3.0 * vibration.THRESHOLD)[:, 1, 0, 0] / placed[1, 0]
    assert kd[-1] == 0.25 and len(np.flatnonzero(np.diff(kd, prepend=1.0))) == 2


def _near_the_limit(share: float, level: float, steps: int = 300, growth: float | None = None) -> np.ndarray:
    """A 50 Hz ring of ``level`` on arm 0's θ1, its law commanding ``share`` of the effort limit on that joint at
    every call: K_D's factor after each call. Steady (``growth`` None): established unseen first, then watched;
    else grown into from 1e-3 × the level at σ = ``growth`` [1/s] and watched from the start."""
    placed, rows = _gains()
    guard = Guard(2, (0, 1), GAIN, DT)
    effort = np.array([100.0, 50.0, 300.0, 10.0])
    tau = np.zeros((2, 4))
    tau[0, 0] = -share * effort[0]
    amplitude = _amplitude(50.0, level, placed[1, 0], GAIN[0])
    if growth is None:
        ev = _sine(50.0, amplitude, 600 + steps, growth=None)
        _unseen(guard, ev[:600], rows)  # (the guard's gain is its own copy: GAIN stays)
        ev = ev[600:]
    else:
        ev = _sine(50.0, amplitude, steps, growth=growth, start=1e-3)
    assert GAIN.tolist() == [0.05, 0.1]
    kd = []
    for e in ev:
        guard.record(tau, effort)
        _run(guard, e[None], rows)
        kd.append(rows[1, 0, 0] / placed[1, 0])
    np.testing.assert_array_equal(guard.torque_share[0], [share, 0.0])
    return np.array(kd)


def test_a_ring_whose_command_nears_the_limit_lowers_kd_below_the_threshold():
    """A steady ring at 0.6 × the threshold: under a command of 0.95 of the limit K_D halves at the first call and
    again after a hold-off, where its level (0.075) falls below HEADROOM_LEVEL; under 0.8 of the limit (the 50 Hz
    ripple of the fast mean square projects it to ≈ 0.83), or with a ring below HEADROOM_LEVEL, nothing."""
    level = 0.6 * vibration.THRESHOLD
    near = _near_the_limit(0.95, level)
    steps = np.flatnonzero(np.diff(near, prepend=1.0))
    np.testing.assert_array_equal(steps, [0, round(vibration.HOLDOFF / DT) + 1])
    assert near[-1] == vibration.SHRINK**2
    assert (_near_the_limit(0.8, level) == 1.0).all()
    assert (_near_the_limit(0.99, 0.08) == 1.0).all()  # HEADROOM_LEVEL is 0.1
    assert _near_the_limit(0.99, 0.12)[-1] < 1.0


def test_a_growing_ring_is_projected_by_its_growth():
    """A ring growing at σ = 30 /s (below the growth trigger) to 0.8 × the threshold under a command of 0.75 of the
    limit: projected over a hold-off by e^{σ̂·10 ms} ≈ 1.35 it passes 0.9, so K_D halves while the ring grows
    (the slow level never reaches the threshold); the same ring steady under the same command, nothing."""
    level = 0.8 * vibration.THRESHOLD
    grown = _near_the_limit(0.75, level, steps=1000, growth=30.0)
    first = np.flatnonzero(grown < 1.0)
    assert len(first) and grown[first[0]] == vibration.SHRINK  # a ring's step, not the growth trigger's floor
    assert (_near_the_limit(0.75, level) == 1.0).all()


def test_the_law_records_its_command_for_the_headroom_test():
    law = scara_baselines.make("computed_torque_integral_tuned", datasheet=SHEET)
    law.reset([_task(DT)] * 3)
    rng = np.random.default_rng(1)
    q, qd = rng.normal(scale=0.1, size=(3, 4)), rng.normal(size=(3, 4))
    tau = law(np.full(3, 0.2), q, qd)
    np.testing.assert_array_equal(law._guard.torque_share, np.abs(tau[:, :2]) / law.effort[:2])


@pytest.mark.parametrize("sigma", [0.0, 10.0, 45.0, 150.0])
def test_the_projection_inverts_the_mean_squares_of_a_growing_ring(sigma):
    """For A e^{σt} the exponential averages of the square are e^{2σt}/(1 + 2στ): their ratio R gives back σ, and
    the share grows by e^{σ·HEADROOM_HORIZON}. A decaying ring (R < 1) projects no growth; R ≥ τ_s/τ_f, no bound."""
    slow, fast = (1.0 / (1.0 + 2 * sigma * tau) for tau in (vibration.TIME_CONSTANT, vibration.FAST_TIME_CONSTANT))
    want = 0.5 * np.exp(sigma * vibration.HEADROOM_HORIZON)
    assert vibration.projected_share(0.5, fast, slow) == pytest.approx(want, rel=1e-12)
    assert vibration.projected_share(0.5, 0.5, 1.0) == 0.5
    bound = vibration.TIME_CONSTANT / vibration.FAST_TIME_CONSTANT
    assert vibration.projected_share(0.5, bound, 1.0) == np.inf
    assert vibration.projected_share(0.5, 1.0, 0.0) == np.inf and vibration.projected_share(0.0, 10.0, 1.0) == 0.0


def test_a_velocity_error_that_is_not_finite_leaves_the_joint_watched():
    placed, _ = _gains()
    ev = _sine(50.0, _amplitude(50.0, 20.0 * vibration.THRESHOLD, placed[1, 0], GAIN[0]), 400)
    ev[5, 0, 0] = np.nan
    guard = Guard(2, (0, 1), GAIN, DT)
    rows = _run(guard, ev)
    assert np.isfinite(guard.memory).all() and rows[-1, 1, 0, 0] < placed[1, 0]


def test_a_reset_arm_starts_afresh_and_the_other_runs_on_bit_for_bit():
    """Two arms ring; arm 0 is reset inside a hold-off: its state is a new guard's, and from there it runs as a new
    guard fed the rest; arm 1 runs on as in a guard never reset."""
    placed, _ = _gains()
    amplitude = _amplitude(50.0, 8.0 * vibration.THRESHOLD, placed[1, 0], GAIN[0])
    ev = _sine(50.0, amplitude, 700) + _sine(50.0, amplitude, 700, arm=1)
    guards = [Guard(2, (0, 1), GAIN, DT) for _ in range(3)]  # never reset; reset at 500; new at 500
    rows = [_gains()[1] for _ in guards]
    never, guard, afresh = guards
    held = []
    for e in ev:
        _run(never, e[None], rows[0])
        held.append(never.hold[0])
    cut = int(np.flatnonzero(np.array(held) > 0)[-1])  # mid-hold-off after arm 0's last step
    _run(guard, ev[:cut + 1], rows[1])
    assert guard.velocity_scale[0] < 1.0 and guard.velocity_scale[1] < 1.0 and guard.hold[0] > 0
    guard.reset(np.array([0]))
    rows[1][:, 0] = placed  # (the law puts a reset arm's rows back to the rule's)
    names = ("memory", "mean_square", "fast_mean_square", "velocity_scale", "bandwidth_scale", "hold")
    for name in names:
        np.testing.assert_array_equal(getattr(guard, name)[0], getattr(afresh, name)[0])
    _run(guard, ev[cut + 1:], rows[1])
    _run(afresh, ev[cut + 1:], rows[2])
    for name in names:
        np.testing.assert_array_equal(getattr(guard, name)[0], getattr(afresh, name)[0])
        np.testing.assert_array_equal(getattr(guard, name)[1], getattr(never, name)[1])
    np.testing.assert_array_equal(rows[1][:, 1], rows[0][:, 1])
    np.testing.assert_array_equal(rows[1][:, 0], rows[2][:, 0])
    guard.torque_share[:] = 0.5
    guard.reset(np.array([1]))
    np.testing.assert_array_equal(guard.torque_share, [[0.5, 0.5], [0.0, 0.0]])


def test_below_the_threshold_or_outside_the_band_nothing_is_lowered():
    placed, rows = _gains()
    quiet = _sine(50.0, _amplitude(50.0, 0.8 * vibration.THRESHOLD, placed[1, 0], GAIN[0]), 1000)
    slow = _sine(1.0, 50 * _amplitude(50.0, vibration.THRESHOLD, placed[1, 0], GAIN[0]), 1000)  # the path's content
    for ev in (quiet, slow):
        np.testing.assert_array_equal(_run(Guard(2, (0, 1), GAIN, DT), ev)[-1], rows)


def test_the_floor_of_kd_keeps_the_placed_loop_stable():
    """s³ + c·3ω s² + 3ω² s + ω³ (K_D scaled by c, K_P and K_I of ω) is Hurwitz iff c > 1/9: so at the floor."""
    roots = [np.roots([1.0, 3.0 * c, 3.0, 1.0]).real.max() for c in (vibration.FLOOR, 1 / 9 - 1e-3)]
    assert roots[0] < -0.05 and roots[1] > 0.0


def test_bad_input():
    with pytest.raises(ValueError, match="vibration_guard"):
        scara_baselines.make("computed_torque_integral_tuned", datasheet=SHEET, vibration_guard="yes")
    with pytest.raises(ValueError, match="dt"):
        vibration.band_sections(0.004)


def test_a_period_too_slow_for_the_band_is_refused_before_the_reset_changes_anything():
    law = scara_baselines.make("computed_torque_integral_tuned", datasheet=SHEET)
    law.reset([_task(DT)] * 2)
    before = (law.n, law.dt, law._guard, law._rows_of_gains.copy())
    with pytest.raises(ValueError, match="dt"):
        law.reset([_task(0.004)] * 5)
    assert (law.n, law.dt, law._guard) == before[:3]
    np.testing.assert_array_equal(law._rows_of_gains, before[3])
    off = scara_baselines.make("computed_torque_integral_tuned", datasheet=SHEET, vibration_guard=False)
    off.reset([_task(0.004)])  # without the guard the period is the law's own business
    assert off._guard is None


def _task(dt: float) -> Task:
    return Task(trajectory=report_trajectory(), params=ScaraParams().with_payload(0.0), dt=dt, physics_dt=DT,
                duration=1.0)


def _base(env: dict, guard: bool, folder: Path):
    """The drive method's base as the benchmark makes it, on the model docs/identification_<drive>.json records."""
    drive = preset_of(env)
    model = folder / f"{drive}.json"
    model.write_text(json.dumps(json.loads((DOCS / f"identification_{drive}.json").read_text())["model"]))
    return scara_baselines.make("computed_torque_integral_identified", datasheet=datasheet_of(drive),
                                identified=IdentifiedModel.load(model), vibration_guard=guard)


def test_without_an_elastic_joint_or_switched_off_there_is_no_guard():
    task = _task(DT)
    for kwargs in ({"datasheet": Datasheet()}, {"datasheet": SHEET, "vibration_guard": False}):
        law = scara_baselines.make("computed_torque_integral_tuned", **kwargs)
        law.reset(task)
        assert law._guard is None
    law = scara_baselines.make("computed_torque_integral_tuned", datasheet=SHEET)
    law.reset(task)
    assert law._guard is not None and law._guard.joints.tolist() == [0, 1]


def test_the_worn_run_that_rang_stays_on_the_path_and_a_quiet_run_is_unchanged_to_the_bit(tmp_path):
    """random_worn seed 1: the unguarded base rings at 50 Hz from 1.9 s and leaves the path at 2.6 s; guarded it
    ends the path, never at a torque limit (without the headroom test θ2 touched it at 2.38 s, at a level of 0.26
    under a path torque of 0.6). random_industrial seed 0, where nothing rings: the same bits with and without the
    guard."""
    worn = dict(SCENARIOS["random_worn"].env)
    ringing, guarded = (metrics(rollout(_base(worn, g, tmp_path), seed=1, **worn)) for g in (False, True))
    assert ringing["ended_early"] and not guarded["ended_early"]
    assert guarded["saturation_fraction"] == 0.0
    industrial = dict(SCENARIOS["random_industrial"].env)
    logs = [rollout(_base(industrial, g, tmp_path), seed=0, **industrial) for g in (False, True)]
    np.testing.assert_array_equal(logs[0].error, logs[1].error)


def test_a_unit_with_twice_the_datasheets_loop_delay_stays_on_the_path(tmp_path):
    """random_industrial_wide seed 10 draws a 3 ms observation delay (the datasheet's loop delay is 2.7 ms in all):
    unguarded, its velocity loop rings from the start and leaves the path within 0.6 s; guarded, the growing ring
    takes K_D to FLOOR before the torque limits, and the run ends the path unsaturated."""
    wide = dict(SCENARIOS["random_industrial_wide"].env)
    ringing = rollout(_base(wide, False, tmp_path), seed=10, **wide)
    assert ringing.termination and ringing.t[-1] < 0.6
    law = _base(wide, True, tmp_path)
    guarded = metrics(rollout(law, seed=10, **wide))
    assert not guarded["ended_early"] and guarded["saturation_fraction"] == 0.0
    assert law._guard.velocity_scale[0] == vibration.FLOOR


def test_a_guard_pickled_before_the_fast_mean_square_loads_with_it_at_rest():
    old = Guard(2, (0, 1), GAIN, DT)
    for name in ("fast_mean_square", "fast_alpha", "torque_share"):
        del old.__dict__[name]
    loaded = pickle.loads(pickle.dumps(old))
    fresh = Guard(2, (0, 1), GAIN, DT)
    for name in ("fast_mean_square", "fast_alpha", "torque_share"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(fresh, name))


def test_the_guard_pickles_midway():
    placed, _ = _gains()
    ev = _sine(50.0, _amplitude(50.0, 8.0 * vibration.THRESHOLD, placed[1, 0], GAIN[0]), 400)
    whole = _run(Guard(2, (0, 1), GAIN, DT), ev)
    first = Guard(2, (0, 1), GAIN, DT)
    rows = _run(first, ev[:37])[-1]
    second = pickle.loads(pickle.dumps(first))
    np.testing.assert_array_equal(_run(second, ev[37:], rows.copy()), whole[37:])
