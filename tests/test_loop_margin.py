"""The adaptive controller's K_D procedure (scara_baselines.loop_margin): the loop matrix against the characteristic
polynomial of the same recursion derived by z-transform, its mass matrix against MuJoCo's, the shipped gains on the
edge of the criterion, and what the criterion predicts in simulation."""

import math

import mujoco
import numpy as np
import pytest

import scara_baselines
from scara_baselines.loop_margin import THETA2, loop_matrix, loop_radius
from scara_evals.rollout import rollout
from scara_gym import dynamics
from scara_gym.mjcf import home_qpos, load_model
from scara_gym.params import ScaraParams

REPORT_KD = (1500.0, 1500.0, 1500.0, 5.0)
LAM = scara_baselines.make("adaptive").lam
KD = scara_baselines.make("adaptive").kd


def _polynomial_roots(m: float, m_hat: float, kd: float, lam: float, dt: float, d: int) -> np.ndarray:
    """One joint: v_{k+1} = v_k − a v_{k−d} − c e_{k−d}, e_{k+1} = e_k + dt v_{k+1} has, by z-transform,
    z^d (z − 1)² + a (z − 1) + c dt z = 0 with a = dt (k_D + m̂λ)/m, c = dt k_D λ/m."""
    a, c = dt * (kd + m_hat * lam) / m, dt * kd * lam / m
    poly = np.polynomial.polynomial.polyadd(np.polynomial.polynomial.polymul([0.0] * d + [1.0], [1.0, -2.0, 1.0]),
                                            [-a, a + c * dt])
    return np.sort_complex(np.polynomial.polynomial.polyroots(poly))


@pytest.mark.parametrize("d", range(5))
@pytest.mark.parametrize("gains", [(12.0, 10.0, 300.0, 80.0), (0.3, 0.2, 4.0, 50.0), (27.5, 30.0, 1500.0, 0.0)])
def test_the_loop_matrix_has_the_recursions_characteristic_roots(gains, d):
    m, m_hat, kd, lam = gains
    eig = np.linalg.eigvals(loop_matrix(np.array([[m]]), np.array([[m_hat]]), [kd], [lam], 1e-3, d))
    nonzero = np.sort_complex(eig[np.abs(eig) > 1e-4])  # the delayed copies of q̃ add roots at 0 (a Jordan block:
    # ±1e-8 numerically)
    np.testing.assert_allclose(nonzero, _polynomial_roots(m, m_hat, kd, lam, 1e-3, d), rtol=0, atol=1e-7)


@pytest.mark.parametrize("d", range(6))
def test_without_position_feedback_the_bound_is_the_closed_form(d):
    """v_{k+1} = v_k − g v_{k−d} is stable iff g < 2 sin(π/(2(2d+1))) (the docstring's closed form)."""
    bound = 2.0 * math.sin(math.pi / (2 * (2 * d + 1)))
    for g, stable in ((0.999 * bound, True), (1.001 * bound, False)):
        roots = _polynomial_roots(1.0, 0.0, g / 1e-3, 0.0, 1e-3, d)
        fast = roots[np.abs(roots - 1.0) > 1e-6]  # λ = 0 leaves q̃ a pure integrator: a root at 1
        assert bool(np.abs(fast).max() < 1.0) == stable


def test_a_negative_delay_is_refused():
    with pytest.raises(ValueError, match="delay_steps"):
        loop_matrix(np.eye(1), np.eye(1), [1.0], [1.0], 1e-3, -1)


def test_the_mass_matrix_of_the_grid_is_mujocos():
    params = ScaraParams().with_payload(0.0)
    model = load_model(params)
    data = mujoco.MjData(model)
    b = np.zeros((4, 4))
    for t2 in THETA2[::12]:
        data.qpos[:] = home_qpos(params)
        data.qpos[1] = t2
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, b)
        np.testing.assert_allclose(dynamics.inertia(np.array([0.0, t2, 0.0, 0.0]), params), b, rtol=0, atol=1e-9)


def test_the_shipped_gains_are_the_grids_largest_with_a_2_ms_margin():
    """Stable up to 2 ms of delay everywhere; one grid step up (θ1 and θ2 together by 50, θ4 by 1) is not; not
    3 ms; the report's gains are unstable without delay."""
    assert max(loop_radius(KD, LAM, d) for d in (0, 1, 2)) < 1.0
    for joints, step in (((0, 1), 50.0), ((3,), 1.0)):
        up = list(KD)
        for j in joints:
            up[j] += step
        assert loop_radius(up, LAM, 2) > 1.0, joints
    assert loop_radius(KD, LAM, 3) > 1.0
    assert loop_radius(REPORT_KD, LAM, 0) > 1.0


def test_what_the_criterion_predicts_happens_on_a_random_path_at_0_kg():
    """Random path 0 ends at θ2 = −1.17 rad, where the report's K_D at 0 kg is unstable: the hold chatters at the
    torque limit. The shipped gains run it without saturating. (Each run in the single env: the vector env's arm
    is the same bits, tests/test_vector_env.py, at a quarter of the cost for one arm.)"""
    ours, report = scara_baselines.make("adaptive"), scara_baselines.make("adaptive", kd=REPORT_KD)
    new = rollout(ours, 0, "ours", trajectory="random", payload_mass=0.0)
    old = rollout(report, 0, "report", trajectory="random", payload_mass=0.0)
    assert new.termination == "" and new.saturated.sum() == 0
    assert old.saturated.sum() > 0.04 * len(old.t)


def test_what_the_criterion_predicts_happens_with_a_torque_delay():
    """3 ms: the report's gains diverge at 3 kg; the shipped gains run the report's path at 3 kg (the loop is
    unstable there only for |θ2| < 0.31 rad, which the path does not visit) and diverge at 0 kg (unstable at every
    pose); 2 ms at 0 kg runs. (Single-env runs, as above.)"""
    ours, report = scara_baselines.make("adaptive"), scara_baselines.make("adaptive", kd=REPORT_KD)
    at_3kg = rollout(ours, 0, "3 kg", payload_mass=3.0, torque_delay=0.003)
    old = rollout(report, 0, "report", payload_mass=3.0, torque_delay=0.003)
    at_0kg = rollout(ours, 0, "0 kg", payload_mass=0.0, torque_delay=0.003)
    assert at_3kg.termination == "" and at_3kg.saturated.sum() == 0
    assert old.termination != "" and at_0kg.termination != ""
    two_ms = rollout(ours, 0, "0 kg, 2 ms", payload_mass=0.0, torque_delay=0.002)
    assert two_ms.termination == "" and two_ms.saturated.sum() == 0
