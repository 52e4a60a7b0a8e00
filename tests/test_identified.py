"""The baselines on learned models (scara_baselines.identified) and the datasheet's rule (scara_baselines.datasheet)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import scara_baselines
from scara_baselines.datasheet import PHASE_MARGIN, RIGID, Datasheet, bandwidths, flexible_reference
from scara_baselines.identification import regressor
from scara_baselines.identification.model import IdentifiedModel
from scara_baselines.joint_space import bandwidth
from scara_gym import dynamics
from scara_gym.params import ScaraParams
from scara_gym.task import Task
from scara_gym.trajectory import report_trajectory

BARE = ScaraParams().with_payload(0.0)
SHEET = Datasheet((2.5e4, 5.7e3, RIGID, RIGID), 0.0027)


def _task() -> Task:
    return Task(trajectory=report_trajectory(), params=BARE, dt=0.001, physics_dt=0.001, duration=5.0)


def _torques(controller, steps=300) -> np.ndarray:
    controller.reset(_task())
    rng = np.random.default_rng(3)
    table = controller._rows.tables[0]
    out = []
    for k in range(steps):
        q = table[k, :4] + rng.normal(scale=1e-3, size=4)
        qd = table[k, 4:8] + rng.normal(scale=1e-2, size=4)
        out.append(controller(k * 0.001, q, qd))
    return np.array(out)


def test_identified_with_the_true_model_is_computed_torque_integral():
    exact = IdentifiedModel.from_theta(regressor.truth(BARE), BARE)
    ident = scara_baselines.make("computed_torque_integral_identified", identified=exact)
    plain = scara_baselines.make("computed_torque_integral")
    np.testing.assert_allclose(_torques(ident), _torques(plain), rtol=1e-12, atol=1e-9)


def test_friction_feed_forward_adds_coulomb_and_offset():
    coulomb, offset = (1.0, 0.5, 3.0, 0.1), (0.2, -0.1, 0.0, 0.05)
    model = IdentifiedModel.from_theta(np.concatenate([regressor.truth(BARE)[:14], coulomb, offset]), BARE)
    ident = scara_baselines.make("computed_torque_integral_identified", identified=model)
    bare = scara_baselines.make("computed_torque_integral_identified", identified=model, friction_feed_forward=False)
    diff = _torques(ident) - _torques(bare)
    qd_ref = ident._rows.tables[0][:300, 4:8]
    np.testing.assert_allclose(diff, np.array(coulomb) * np.sign(qd_ref) + np.array(offset), atol=1e-9)


def test_datasheet_rule_closed_form():
    w = bandwidths(SHEET, BARE, bandwidth(0.001))
    k = dynamics.constants(BARE)
    b22 = k[dynamics.DELTA] + BARE.armature[1]  # B22 does not depend on θ2
    b11 = k[dynamics.ALPHA] + 2 * k[dynamics.BETA] + BARE.armature[0]  # its largest: the stretched arm
    margin = 0.5 * math.pi - PHASE_MARGIN
    np.testing.assert_allclose(w[:2], [margin * BARE.armature[0] / (3 * b11 * 0.0027),
                                       margin * BARE.armature[1] / (3 * b22 * 0.0027)], rtol=1e-12)
    np.testing.assert_allclose(w[2:], bandwidth(0.001))  # rigid joints: the hold's bound is the smaller
    np.testing.assert_allclose(bandwidths(Datasheet(), BARE, 57.1), 57.1)


def test_per_joint_omega_is_the_placed_gains():
    w = np.array([7.0, 8.0, 50.0, 40.0])
    a = scara_baselines.make("computed_torque_integral", omega=tuple(w))
    b = scara_baselines.make("computed_torque_integral", kp=tuple(3 * w**2), kd=tuple(3 * w), ki=tuple(w**3))
    np.testing.assert_array_equal(_torques(a, 50), _torques(b, 50))
    tuned = scara_baselines.make("computed_torque_integral_tuned", datasheet=SHEET)
    tuned.reset(_task())
    np.testing.assert_allclose(tuned._kd, 3 * bandwidths(SHEET, BARE, bandwidth(0.001)))


def test_flexible_reference_adds_the_static_deflection():
    n, dt = 50, 0.001
    q, qd, qdd = np.zeros((n, 4)), np.zeros((n, 4)), np.zeros((n, 4))
    spring = np.tile([30.0, 12.0, 5.0, 1.0], (n, 1))
    m, md, mdd = flexible_reference(q, qd, qdd, spring, SHEET, dt)
    np.testing.assert_allclose(m[:, :2], [[30.0 / 2.5e4, 12.0 / 5.7e3]] * n, rtol=1e-12)
    assert np.array_equal(m[:, 2:], q[:, 2:])  # rigid joints keep q_d
    np.testing.assert_allclose(md, 0.0, atol=1e-12)
    np.testing.assert_allclose(mdd, 0.0, atol=1e-9)


def test_bad_input(tmp_path):
    with pytest.raises(ValueError, match="stiffness"):
        Datasheet((0.0, 1.0, RIGID, RIGID))
    with pytest.raises(ValueError, match="stiffness"):
        Datasheet(("1", 1.0, RIGID, RIGID))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="loop_delay"):
        Datasheet(loop_delay=1.0)
    with pytest.raises(ValueError, match="identified"):  # at construction, before any reset
        scara_baselines.make("computed_torque_integral_identified", identified=3)
    with pytest.raises(ValueError, match="not an identified model"):
        scara_baselines.make("computed_torque_integral_identified", identified=tmp_path / "none.json")
    with pytest.raises(ValueError, match="datasheet"):
        scara_baselines.make("computed_torque_integral_tuned", datasheet="industrial")
    for omega in ((1.0, -1.0, 1.0, 1.0), True, "x"):
        with pytest.raises(ValueError, match="omega"):
            scara_baselines.make("computed_torque_integral", omega=omega).reset(_task())


def test_a_model_of_another_robot_is_refused():
    exact = IdentifiedModel.from_theta(regressor.truth(BARE), BARE)
    other = Task(trajectory=report_trajectory(), params=BARE.replace(a2=0.45), dt=0.001, physics_dt=0.001,
                 duration=5.0)
    with pytest.raises(ValueError, match="another robot.*a2"):
        scara_baselines.make("computed_torque_integral_identified", identified=exact).reset(other)


def test_gains_are_derived_not_written_into_the_fields():
    import dataclasses

    ctl = scara_baselines.make("computed_torque_integral_tuned", datasheet=SHEET)
    ctl.reset(_task())
    assert ctl.omega is None and ctl.gains()["omega"] is None
    plain = dataclasses.replace(ctl, datasheet=Datasheet())
    plain.reset(_task())
    np.testing.assert_allclose(plain._kd, 3 * bandwidth(0.001))


def test_variants_pickle():
    import pickle

    ctl = scara_baselines.make("pid_gravity", identified=IdentifiedModel(BARE))
    ctl.reset(_task())
    back = pickle.loads(pickle.dumps(ctl))
    fresh = scara_baselines.make("pid_gravity", identified=IdentifiedModel(BARE))
    np.testing.assert_array_equal(_torques(back, 20), _torques(fresh, 20))


def test_flexible_reference_of_a_path_stays_within_the_effort():
    """The motor reference's extra acceleration on the report path stays small: the deflection is smoothed before
    it is differentiated (its raw second difference spiked at the segment joins)."""
    exact = IdentifiedModel.from_theta(regressor.truth(BARE), BARE)
    flex = scara_baselines.make("computed_torque_integral_identified", identified=exact, datasheet=SHEET,
                                friction_feed_forward=False)
    task = Task(trajectory=report_trajectory(), params=BARE, dt=0.001, physics_dt=0.001, duration=40.0)
    flex.reset(task)
    table, path = flex._rows.tables[0], scara_baselines.controller.joint_reference("clik2", task)
    extra = np.abs(table[:, 8:12] - path[:, 8:12]).max(axis=0)
    b = np.array([9.0, 1.6, 24.5, 0.01])  # about the largest b̂_jj [kg m², kg m², kg, kg m²]
    assert (b * extra < 0.1 * BARE.effort).all(), extra  # the feed-forward it adds: under 10 % of the effort
    # and the deflection itself is the static K⁻¹τ_s (closed form at a point of the path, within the smoothing)
    assert np.abs(table[:, :2] - path[:, :2]).max() < 60.0 / 5.7e3


@pytest.mark.parametrize("name", ["pd_gravity", "inverse_dynamics", "robust", "pid_gravity", "adaptive"])
def test_every_joint_space_baseline_takes_an_identified_model(name):
    exact = IdentifiedModel.from_theta(regressor.truth(BARE), BARE)
    np.testing.assert_allclose(_torques(scara_baselines.make(name, identified=exact), 100),
                               _torques(scara_baselines.make(name), 100), rtol=1e-12, atol=1e-9)
    coulomb, offset = (1.0, 0.5, 3.0, 0.1), (0.2, -0.1, 0.0, 0.05)
    rough = IdentifiedModel.from_theta(np.concatenate([regressor.truth(BARE)[:14], coulomb, offset]), BARE)
    with_ff = scara_baselines.make(name, identified=rough)
    without = scara_baselines.make(name, identified=rough, friction_feed_forward=False)
    diff = _torques(with_ff, 100) - _torques(without, 100)
    qd_ref = with_ff._rows.tables[0][:100, 4:8]
    np.testing.assert_allclose(diff, np.array(coulomb) * np.sign(qd_ref) + np.array(offset), atol=1e-9)


def _os_torques(controller, params: ScaraParams = BARE, steps=200) -> np.ndarray:
    """τ of the operational-space law at states near the report path's joint reference (its own reference is the
    tool's path)."""
    task = Task(trajectory=report_trajectory(), params=params, dt=0.001, physics_dt=0.001, duration=5.0)
    controller.reset(task)
    rng, out = np.random.default_rng(5), []
    for k in range(steps):
        ref = controller.reference_at(k * 0.001)
        out.append(controller(k * 0.001, ref.q[0] + rng.normal(scale=1e-3, size=4),
                              ref.qd[0] + rng.normal(scale=1e-2, size=4)))
    return np.array(out)


def test_operational_space_takes_an_identified_model_alone():
    exact = IdentifiedModel.from_theta(regressor.truth(BARE), BARE)
    np.testing.assert_allclose(_os_torques(scara_baselines.make("os_inverse_dynamics", identified=exact)),
                               _os_torques(scara_baselines.make("os_inverse_dynamics")), rtol=1e-12, atol=1e-9)
    # a model 20 % off in every parameter: the law on it is the law on a robot whose nominal model it is
    rough = IdentifiedModel.from_theta(np.concatenate([regressor.truth(BARE)[:14] * 1.2, np.zeros(8)]), BARE)
    on_rough = _os_torques(scara_baselines.make("os_inverse_dynamics", identified=rough))
    np.testing.assert_allclose(on_rough, _os_torques(scara_baselines.make("os_inverse_dynamics"), rough.params),
                               rtol=1e-12, atol=1e-9)
    assert np.abs(on_rough - _os_torques(scara_baselines.make("os_inverse_dynamics"))).max() > 1.0
    with pytest.raises(ValueError, match="datasheet"):  # the datasheet's gains and feed-forward are joint-space
        scara_baselines.make("os_inverse_dynamics", identified=exact, datasheet=SHEET)
