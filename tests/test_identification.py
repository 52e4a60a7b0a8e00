"""Identification (issue 27): the excitation, the base parameters, exact recovery on the ideal drive, the
confidence interval's shrinking with the excitation's length, the zero-phase filter, the model file and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from scara_baselines.identification import data, estimate, excitation, regressor
from scara_baselines.identification.model import IdentifiedModel, with_pi
from scara_baselines.identification.pipeline import identify, start
from scara_gym.params import DYNAMIC_PARAMETER_NAMES, ScaraParams, dynamic_parameters

BARE = ScaraParams().with_payload(0.0)
FAST = {"base_frequency": 0.2, "starts": 1, "iterations": 30}  # a 5 s period: cheap runs


@pytest.fixture(scope="module")
def designed():
    q0, nominal = start({"payload_mass": 0.0}, 0)
    return q0, nominal, excitation.design(nominal, q0, seed=0, base_frequency=0.2, starts=1, iterations=30)


@pytest.fixture(scope="module")
def exact():
    """Noise-free identification on the ideal drive, without a filter (the integrator's exact relation)."""
    return identify({"payload_mass": 0.0}, periods=1, cutoff=None, **FAST)


def test_excitation_starts_at_rest_and_is_periodic(designed):
    q0, _, exc = designed
    q, qd, qdd = exc.at(np.array([0.0, exc.period, 3 * exc.period]))
    np.testing.assert_allclose(q, np.broadcast_to(q0, (3, 4)), atol=1e-12)
    np.testing.assert_allclose(qd, 0.0, atol=1e-12)
    np.testing.assert_allclose(qdd, 0.0, atol=1e-10)


def test_excitation_derivatives_match_finite_differences(designed):
    _, _, exc = designed
    t, h = np.linspace(0.1, 4.9, 13), 1e-6
    q, qd, qdd = exc.at(t)
    np.testing.assert_allclose(qd, (exc.at(t + h)[0] - exc.at(t - h)[0]) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(qdd, (exc.at(t + h)[1] - exc.at(t - h)[1]) / (2 * h), atol=1e-5)


def test_excitation_within_limits_and_better_conditioned_than_its_start(designed):
    _, nominal, exc = designed
    worst = excitation.violations(exc, nominal, excitation.Limits(), samples=5000)
    assert max(worst.values()) <= 0.0, worst
    t = np.linspace(0.0, exc.period, 200, endpoint=False)
    kept = regressor.base_columns(nominal)

    def cond(e):
        q, qd, qdd = e.at(t)
        return regressor.condition_number(regressor.rows(q, qd, qd, qdd, nominal)[:, kept])

    rng = np.random.default_rng(5)
    random = excitation.Excitation(exc.q0, exc.base_frequency, *excitation.coefficients(
        rng.normal(size=32) * 0.01, exc.harmonics))
    assert cond(exc) < 10.0 and cond(exc) < cond(random) / 2


def test_design_is_reproducible(designed):
    q0, nominal, exc = designed
    again = excitation.design(nominal, q0, seed=0, base_frequency=0.2, starts=1, iterations=30)
    assert np.array_equal(again.a, exc.a) and np.array_equal(again.b, exc.b)


def test_the_shipped_designs_are_stored_and_returned_whole_on_any_blas():
    """The designs of the shipped identifications (seed 0 and its held-out seed) come from designs.json, whatever
    the BLAS kernels: an SLSQP design ends elsewhere under OpenBLAS's Haswell kernels than under this CPU's
    (docs/measurements/new_machine.md), and every identified number would follow it. The fitted one is the
    design docs/identification_industrial.json records."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    from scara_baselines.identification.pipeline import HELD_OUT_SEED

    root = Path(__file__).resolve().parents[1]
    stored = json.loads(excitation.STORE.read_text())["designs"]
    report = json.loads((root / "docs" / "identification_industrial.json").read_text())["excitation"]
    code = ("import json; from scara_baselines.identification import excitation as x, pipeline as p\n"
            "q0, nominal = p.start({'payload_mass': 0.0}, 0)\n"
            "print(json.dumps([x.design(nominal, q0, seed=s).a.tolist() for s in (0, p.HELD_OUT_SEED)]))")
    env = {"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin", "MUJOCO_GL": "egl", "OMP_NUM_THREADS": "1",
           "OPENBLAS_CORETYPE": "Haswell"}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert res.returncode == 0, res.stderr
    fitted, held = json.loads(res.stdout)
    by_seed = {d["seed"]: d for d in stored.values()}
    assert fitted == by_seed[0]["a"] == report["a"] and held == by_seed[HELD_OUT_SEED]["a"]
    q0, nominal = start({"payload_mass": 0.0}, 0)  # arguments not stored are designed (here: another seed)
    other = excitation.design(nominal, q0, seed=7, starts=1, iterations=5)
    assert not any(np.array_equal(other.a, np.array(d["a"])) for d in stored.values())


def test_base_parameters_report_the_unidentifiable_combination():
    basis = regressor.base(BARE)
    assert basis.rank == 19
    assert set(basis.unidentifiable()) == {"I_l1", "I_m1", "o_3"}
    first = basis.names()[0]  # m_l1 + I_l1/l1² + k_r1² I_m1/l1² (+ o_3's share): all three multiply q̈1 alone
    assert first.startswith("m_l1 + 16·I_l1 + 4e+04·I_m1")
    i = basis.kept.tolist().index(0)
    np.testing.assert_allclose(basis.beta[i, :2], [1 / BARE.l1**2, BARE.gear_ratios[0] ** 2 / BARE.l1**2],
                               rtol=1e-10)


def test_exact_recovery_on_the_ideal_drive(exact):
    truth = exact.estimate.basis.of(regressor.truth(BARE))
    est = exact.estimate.ols
    scale = np.maximum(np.abs(truth), estimate.SCALE_FLOOR[exact.estimate.basis.kept])
    assert np.max(np.abs(est - truth) / scale) <= 1e-6
    nonzero = np.abs(truth) > 0
    assert np.max(np.abs(est - truth)[nonzero] / np.abs(truth[nonzero])) <= 1e-6
    assert exact.held_out_error.max() <= 1e-6 and exact.fit_error.max() <= 1e-6
    # the consistent estimate agrees on the identifiable part (the truth is feasible)
    np.testing.assert_allclose(exact.estimate.basis.of(exact.estimate.theta), truth, rtol=1e-6, atol=1e-9)


def test_noise_interval_shrinks_as_the_excitation_lengthens():
    noisy = {"payload_mass": 0.0, "position_noise": 1e-5, "velocity_noise": 1e-3}
    short, long_ = (identify(noisy, periods=p, **FAST) for p in (1, 4))
    truth = short.estimate.basis.of(regressor.truth(BARE))
    ratio = short.estimate.half_width / long_.estimate.half_width
    assert np.median(ratio) > 1.6  # ≈ √4 = 2: four times the data
    err_short, err_long = (np.abs(r.estimate.wls - truth) / r.estimate.half_width for r in (short, long_))
    assert np.mean(err_short < 3.0) >= 0.9 and np.mean(err_long < 3.0) >= 0.9  # the truth inside the intervals
    scale = np.maximum(np.abs(truth), estimate.SCALE_FLOOR[short.estimate.basis.kept])
    assert np.linalg.norm((long_.estimate.wls - truth) / scale) < np.linalg.norm((short.estimate.wls - truth) / scale)


def test_zero_phase_filter_has_no_lag_on_a_sine():
    dt, f = 1e-3, 2.0
    t = np.arange(0, 4.0, dt)
    x = np.sin(2 * math.pi * f * t)
    y = data.lowpass(x[:, None], 20.0, dt)[:, 0]
    mid = slice(1000, 3000)  # away from the ends
    np.testing.assert_allclose(y[mid], x[mid], atol=2e-4)
    at_cutoff = data.lowpass(np.sin(2 * math.pi * 20.0 * t)[:, None], 20.0, dt)[mid, 0]
    # filtfilt squares the Butterworth's magnitude: 1/2 at the cut-off, and no phase: in step with the input
    np.testing.assert_allclose(at_cutoff, 0.5 * np.sin(2 * math.pi * 20.0 * t[mid]), atol=5e-3)


def test_model_round_trip(tmp_path):
    pi = dynamic_parameters(BARE) * np.linspace(0.8, 1.2, 14)
    p = with_pi(BARE, pi)
    np.testing.assert_allclose(dynamic_parameters(p), pi, rtol=1e-14)
    model = IdentifiedModel(p, (1.0, 0.5, 3.0, 0.1), (0.1, 0.0, 0.0, -0.1), 12.0)
    model.save(tmp_path / "m.json")
    back = IdentifiedModel.load(tmp_path / "m.json")
    np.testing.assert_allclose(dynamic_parameters(back.params), pi, rtol=1e-14)
    assert back.coulomb == model.coulomb and back.offset == model.offset and back.robot_seconds == 12.0
    (tmp_path / "bad.json").write_text("not json")
    with pytest.raises(ValueError, match="not an identified model"):
        IdentifiedModel.load(tmp_path / "bad.json")


def test_bad_input_names_the_problem(designed):
    q0, nominal, exc = designed
    big = excitation.Excitation(exc.q0, exc.base_frequency, exc.a * 20, exc.b * 20)
    with pytest.raises(ValueError, match="position limit"):
        excitation.check(big, nominal, excitation.Limits())
    fast = excitation.Excitation(exc.q0, 5.0, exc.a * 0.05, exc.b * 0.05)
    with pytest.raises(ValueError, match="acceleration limit|velocity limit|effort limit"):
        excitation.check(fast, nominal, excitation.Limits())
    t = np.linspace(0, 5, 6)
    q, qd, qdd = exc.at(t)
    with pytest.raises(ValueError, match="too short"):
        estimate.fit(q, qd, qd, qdd, np.zeros((6, 4)), nominal)
    still = excitation.Excitation(exc.q0, exc.base_frequency, exc.a * [[1], [1], [1], [0]],
                                  exc.b * [[1], [1], [1], [0]])  # joint 4 never moves
    t = np.linspace(0, 5, 400)
    q, qd, qdd = still.at(t)
    with pytest.raises(ValueError, match="singular.*(I_m4|I_l4|F_m4|Fc_4)"):
        estimate.fit(q, qd, qd, qdd, np.zeros((400, 4)), nominal)
    with pytest.raises(ValueError, match="q0"):
        excitation.design(nominal, np.array([0.0, 0.0, 2.0, 0.0]))
    with pytest.raises(ValueError, match="cutoff"):
        data.lowpass(np.zeros((10, 4)), 600.0, 1e-3)
    with pytest.raises(ValueError, match="harmonics"):
        excitation.design(nominal, q0, harmonics=1)


def test_names_follow_the_report():
    assert regressor.PARAMETER_NAMES[:14] == DYNAMIC_PARAMETER_NAMES
