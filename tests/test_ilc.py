"""Iterative learning control (scara_baselines.ilc, scara_evals.trials): the filter, the criterion, the runner."""

import math

import numpy as np
import pytest
from scipy.signal import butter, lfilter

from scara_baselines import ilc
from scara_evals import trials
from scara_gym.params import ScaraParams
from scara_gym.task import Task
from scara_gym.trajectory import random_path

P = ScaraParams()
DT = 0.001


def butterworth_gain(f, fc, order, dt=DT):
    """|Q| of the zero-phase digital Butterworth in closed form (bilinear, prewarped): 1/(1 + (tan πf dt /
    tan πf_c dt)^{2n})."""
    return 1.0 / (1.0 + (np.tan(np.pi * f * dt) / np.tan(np.pi * fc * dt)) ** (2 * order))


@pytest.fixture(scope="module")
def short_path():
    """A 6 s path of four points (three 2 s segments)."""
    return random_path(np.random.default_rng(1), n_points=4, params=P)


def test_zero_phase_filter_has_no_lag_on_a_sine():
    t = np.arange(0.0, 10.0, DT)
    f, fc, order = 2.0, 5.0, 2
    x = np.sin(2 * np.pi * f * t)
    y = ilc.zero_phase(x, fc, DT, order)
    inner = (t > 2.0) & (t < 8.0)  # past the ends' transients
    expected = butterworth_gain(f, fc, order) * x  # same phase, the closed-form gain
    np.testing.assert_allclose(y[inner], expected[inner], atol=1e-6)
    # the one-pass (causal) filter of the same Butterworth lags: the test tells the two apart
    b, a = butter(order, fc, fs=1 / DT)
    assert np.abs(lfilter(b, a, x)[inner] - expected[inner]).max() > 0.1


def test_q_gain_is_the_squared_butterworth():
    f = np.array([0.1, 1.0, 3.0, 10.0, 40.0, 200.0])
    for fc, order in ((2.0, 2), (15.0, 3)):
        np.testing.assert_allclose(ilc.q_gain(f, fc, DT, order), butterworth_gain(f, fc, order), rtol=1e-9,
                                   atol=1e-15)


@pytest.mark.parametrize("alpha", [0.3, 0.5, 1.5])
def test_criterion_without_delay_is_one_minus_alpha(alpha):
    """T̂ without delay is 1 exactly: sup |Q(1 − α)| = |1 − α| (Q(0) = 1), every cut-off passes."""
    for fc in (0.5, 5.0, 100.0):
        value = ilc.convergence(alpha, fc, 192.0, 24.0, 512.0, loop_delay=0.0)
        assert value == pytest.approx(abs(1 - alpha), abs=1e-9)
    grid = (1.0, 5.0, 100.0)
    assert ilc.choose_cutoff(alpha, 192.0, 24.0, 512.0, 0.0, grid=grid) == (100.0,) * 4


@pytest.mark.parametrize("delay,lead,alpha,fc", [(0.003, 0, 0.5, 15.0), (0.0027, 3, 1.0, 40.0),
                                                 (0.010, 2, 1.0, 8.0)])
def test_criterion_of_a_pure_delay_is_its_closed_form(delay, lead, alpha, fc):
    """Zero gains leave the feed-forward alone: T̂ = e^{−sT}, and |1 − α e^{jω(λdt − T)}|² = 1 − 2α cos ω(T − λdt)
    + α²."""
    n = 4000
    f = np.linspace(0.5 / DT / n, 0.5 / DT, n)
    closed = butterworth_gain(f, fc, 2) * np.sqrt(1 - 2 * alpha * np.cos(2 * np.pi * f * (delay - lead * DT))
                                                  + alpha**2)
    value = ilc.convergence(alpha, fc, 0.0, 0.0, 0.0, loop_delay=delay, lead=lead, n_freq=n)
    assert value == pytest.approx(max(closed.max(), abs(1 - alpha)), rel=1e-9)  # f = 0 too


def test_the_rule_picks_the_largest_cutoff_that_passes():
    """A pure 10 ms delay with α = 1 and no lead: |1 − e^{−jωT}| = 2|sin(ωT/2)| reaches 1 at 16.7 Hz; the rule
    must stop below the grid's cut-offs where Q still passes that much."""
    grid = (0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0)
    cut = ilc.choose_cutoff(1.0, 0.0, 0.0, 0.0, 0.010, grid=grid)
    passes = [fc for fc in grid if ilc.convergence(1.0, fc, 0.0, 0.0, 0.0, 0.010) <= ilc.DEFAULT_MARGIN]
    assert cut == (max(passes),) * 4 and max(passes) < 32.0
    with pytest.raises(ValueError, match="no cut-off"):
        ilc.choose_cutoff(1.0, 0.0, 0.0, 0.0, 0.050, grid=(30.0, 60.0))


def test_delays_of_the_presets():
    d = trials.delays("industrial", "motor")  # the reading aligned by its 1 ms: 2.7 ms − 1 ms to the learning
    assert d.loop == pytest.approx(0.0027) and d.output == pytest.approx(0.0017) and d.lead == 2
    assert d.measurement_delay == 1
    d = trials.delays("industrial", "tool")
    assert d.output == pytest.approx(0.0017) and d.lead == 2 and d.measurement_delay == 0
    assert trials.delays("worn", "tool").loop == pytest.approx(0.0055)


@pytest.mark.parametrize("kwargs,name,bound", [
    ({"alpha": 0.0}, "alpha", "(0, 2)"), ({"alpha": 2.0}, "alpha", "(0, 2)"), ({"alpha": -1}, "alpha", "(0, 2)"),
    ({"cutoff": 0.0}, "cutoff", "(0, 500)"), ({"cutoff": 500.0}, "cutoff", "(0, 500)"),
    ({"measurement": "laser"}, "measurement", "'motor', 'tool'"), ({"trials": 0}, "trials", ">= 1"),
])
def test_bad_input_is_refused_before_any_work(monkeypatch, kwargs, name, bound):
    def no_env(*a, **k):
        raise AssertionError("an env was made before the input was checked")

    monkeypatch.setattr(trials.gym, "make", no_env)
    with pytest.raises(ValueError, match=name) as err:
        trials.run_trials(**kwargs)
    assert bound in str(err.value)
    if name != "trials":
        with pytest.raises(ValueError, match=name):
            ilc.IterativeLearning(**kwargs)


def test_reference_table_adds_r_and_its_central_differences(short_path):
    c = ilc.IterativeLearning()
    task = Task(short_path, P, DT, DT, short_path.duration + 0.5)
    c.reset(task)
    base = c.path_reference(task).copy()
    t = np.arange(len(base)) * DT
    w = 2 * np.pi * 1.5
    c.correction = 1e-3 * np.sin(w * t)[:, None] * np.ones(4)
    c.reset(task)
    table = c._rows.tables[0]
    inner = slice(1, -1)
    np.testing.assert_allclose(table[:, 0:4] - base[:, 0:4], c.correction, atol=1e-15)
    # central differences of a sine: sin(wh)/h and 2(cos(wh) − 1)/h² times the exact derivatives
    np.testing.assert_allclose((table[:, 4:8] - base[:, 4:8])[inner],
                               (1e-3 * math.sin(w * DT) / DT * np.cos(w * t))[inner, None] * np.ones(4), atol=1e-12)
    assert np.array_equal(c.path_reference(task), base)  # the shared path table is untouched


def test_learn_of_a_constant_error_is_alpha_times_it(short_path):
    c = ilc.IterativeLearning(alpha=0.5, cutoff=5.0, lead=3)
    c.reset(Task(short_path, P, DT, DT, short_path.duration + 0.5))
    q_d = c.path_reference(c.task)[:, 0:4]
    t = np.arange(len(q_d)) * DT
    offset = np.array([1e-3, -2e-3, 5e-4, 1e-4])
    e = c.learn(t, q_d - offset)
    np.testing.assert_allclose(e, np.broadcast_to(offset, e.shape), atol=1e-15)
    np.testing.assert_allclose(c.correction, np.broadcast_to(0.5 * offset, e.shape), atol=1e-12)


def test_an_old_reading_is_aligned_to_the_time_it_was_taken(short_path):
    """y(t) = q_d(t − d) read d steps late is no error once aligned; unaligned it is q_d(t) − q_d(t − d)."""
    task = Task(short_path, P, DT, DT, short_path.duration + 0.5)
    aligned, naive = ilc.IterativeLearning(measurement="motor", measurement_delay=3), ilc.IterativeLearning()
    for c in (aligned, naive):
        c.reset(task)
    q_d = aligned.path_reference(task)[:, 0:4]
    t = np.arange(len(q_d)) * DT
    y = np.vstack([np.repeat(q_d[:1], 3, axis=0), q_d[:-3]])  # the reading of time t − 3 ms, returned at t
    e = aligned.learning_error(t, y)
    assert np.abs(e[:-3]).max() < 1e-12 and not e[-3:].any()  # the last 3 ms were not read yet: zero
    np.testing.assert_allclose(naive.learning_error(t, y)[3:], q_d[3:] - q_d[:-3], atol=1e-15)


def test_a_correction_of_another_length_is_cut_or_padded(short_path):
    c = ilc.IterativeLearning(cutoff=5.0)
    task = Task(short_path, P, DT, DT, short_path.duration + 0.5)
    c.reset(task)
    n = len(c.path_reference(task))
    q_d = c.path_reference(task)[:, 0:4]
    t = np.arange(n) * DT
    for m in (n // 2, 2 * n):
        c.correction = np.full((m, 4), 1e-3)
        c.reset(task)  # the table takes the rows it has
        assert c.learn(t, q_d).shape == (n, 4) and c.correction.shape == (n, 4)
    assert "correction" not in c.gains()


@pytest.fixture(scope="module")
def short_runs(short_path):
    return {m: trials.run_trials(4, m, "industrial", seed=0, hold_time=0.5, trajectory=short_path)
            for m in ("tool", "motor")}


@pytest.mark.parametrize("measurement", ["tool", "motor"])
def test_learning_error_decreases_monotonically(short_runs, measurement):
    res = short_runs[measurement]
    norms = [tr.learning_rms for tr in res.trials]
    assert all(b < a for a, b in zip(norms, norms[1:], strict=False)), norms
    assert norms[-1] < 0.5 * norms[0]
    assert res.trials[-1].robot_time_s == pytest.approx(4 * 6.5)
    if measurement == "tool":  # the link-side error falls with the error it learns from, and is the one it sees
        assert res.trials[-1].rms_mm < 0.5 * res.trials[0].rms_mm
        assert [tr.seen_rms_mm for tr in res.trials] == pytest.approx([tr.rms_mm for tr in res.trials], rel=1e-9)


def test_same_seed_same_bits(short_path, short_runs):
    again = trials.run_trials(4, "tool", "industrial", seed=0, hold_time=0.5, trajectory=short_path)
    first = short_runs["tool"]
    assert again.trials == first.trials
    assert np.array_equal(again.controller.correction, first.controller.correction)
    assert np.array_equal(again.last_error, first.last_error)
