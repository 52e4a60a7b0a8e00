"""The adaptive controller's K_D procedure (scara_baselines.loop_margin): the delayed loop's bound against the roots
of its characteristic polynomial, the shipped gains inside it, and what the bound predicts in simulation."""

import numpy as np
import pytest

import scara_baselines
from scara_baselines.loop_margin import delayed_loop_bound, loop_gain
from scara_evals.rollout import rollout_batch
from scara_gym import dynamics
from scara_gym.params import ScaraParams

REPORT_KD = (1500.0, 1500.0, 1500.0, 5.0)


def _stable(g: float, d: int) -> bool:
    """All roots of z^(d+1) − z^d + g inside the unit circle (v_{k+1} = v_k − g v_{k−d})."""
    return np.abs(np.roots([1.0, -1.0] + [0.0] * (d - 1) + [g] if d else [1.0, g - 1.0])).max() < 1.0


@pytest.mark.parametrize("d", range(6))
def test_the_delayed_loop_bound_is_where_the_roots_leave_the_unit_circle(d):
    bound = delayed_loop_bound(d)
    assert _stable(0.999 * bound, d) and not _stable(1.001 * bound, d)


def test_a_negative_delay_is_refused():
    with pytest.raises(ValueError, match="delay_steps"):
        delayed_loop_bound(-1)


def test_the_worst_case_is_the_stretched_arm_without_payload():
    """dt B⁻¹K_D from MuJoCo's own mass matrix at θ2 = 0, 0 kg, equals the procedure's worst case."""
    import mujoco

    from scara_gym.mjcf import home_qpos, load_model

    params = ScaraParams().with_payload(0.0)
    model = load_model(params)
    data = mujoco.MjData(model)
    data.qpos[:] = home_qpos(params)
    data.qpos[1] = 0.0
    mujoco.mj_forward(model, data)
    b = np.zeros((4, 4))
    mujoco.mj_fullM(model, data, b)
    np.testing.assert_allclose(b, dynamics.inertia(data.qpos, params), rtol=0, atol=1e-9)
    kd = np.diag(scara_baselines.make("adaptive").kd)
    at_zero = np.abs(np.linalg.eigvals(1e-3 * np.linalg.solve(b, kd))).max()
    assert loop_gain(scara_baselines.make("adaptive").kd, 1e-3) == pytest.approx(at_zero, rel=1e-9)


def test_the_adaptive_gains_keep_the_margin_to_a_3_ms_delay_and_the_reports_do_not():
    kd = scara_baselines.make("adaptive").kd
    assert loop_gain(kd, 1e-3) < delayed_loop_bound(3)
    assert loop_gain([k * 1.1 if k < 1000 else k for k in kd], 1e-3) > delayed_loop_bound(3)  # the largest round ones
    assert loop_gain(REPORT_KD, 1e-3) > delayed_loop_bound(0)  # beyond 2: the undelayed loop oscillates


@pytest.mark.parametrize("env", [{"trajectory": "random", "payload_mass": 0.0}, {"payload_mass": 3.0,
                                                                                 "torque_delay": 0.003}],
                         ids=["random-path-0-kg", "3-ms-delay"])
def test_what_the_bound_predicts_happens(env):
    """Random path 0 ends at θ2 = −1.17 rad, where the report's K_D at 0 kg is past the bound: the hold chatters at
    the torque limit; 3 ms of delay makes the report's gains diverge. The procedure's gains do neither."""
    ours, report = scara_baselines.make("adaptive"), scara_baselines.make("adaptive", kd=REPORT_KD)
    new, old = rollout_batch([ours, report], [0, 0], ["ours", "report"], **env)
    assert new.termination == "" and new.saturated.sum() == 0
    assert old.saturated.sum() > 0.04 * len(old.t)
