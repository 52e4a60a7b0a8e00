"""The closed-form model against MuJoCo, finite differences and the report's figures."""

import math

import mujoco
import numpy as np
import pytest
from conftest import random_states

from scara_gym import dynamics as dyn
from scara_gym import kinematics as kin
from scara_gym import manipulability as manip
from scara_gym.mjcf import TOOL_SITE, load_model, set_payload, to_xml
from scara_gym.params import DYNAMIC_PARAMETER_NAMES, ScaraParams, dynamic_parameters

N_STATES = 60


def _mj_state(model, data, q, qd):
    data.qpos[:] = q
    data.qvel[:] = qd
    mujoco.mj_forward(model, data)


def test_mujoco_agrees_with_closed_form(params):
    model = load_model(params)
    data = mujoco.MjData(model)
    sid = model.site(TOOL_SITE).id
    M = np.zeros((4, 4))
    jacp, jacr = np.zeros((3, 4)), np.zeros((3, 4))
    for q, qd, _ in random_states(params, N_STATES, seed=1):
        _mj_state(model, data, q, qd)
        assert not data.efc_J.size, "test state must not touch a joint limit"
        mujoco.mj_fullM(model, data, M)
        np.testing.assert_allclose(M, dyn.inertia(q, params), atol=1e-9, rtol=0)
        np.testing.assert_allclose(data.qfrc_bias, dyn.coriolis(q, qd, params) @ qd + dyn.gravity(q, params),
                                   atol=1e-9, rtol=0)
        np.testing.assert_allclose(data.qfrc_passive, -dyn.friction(qd, params), atol=1e-9, rtol=0)
        T = kin.pose(q, params)
        np.testing.assert_allclose(data.site_xpos[sid], T[:3, 3], atol=1e-9, rtol=0)
        np.testing.assert_allclose(data.site_xmat[sid].reshape(3, 3), T[:3, :3], atol=1e-9, rtol=0)
        np.testing.assert_allclose(data.site_xpos[sid], kin.forward(q, params)[:3], atol=1e-9, rtol=0)
        mujoco.mj_jacSite(model, data, jacp, jacr, sid)
        J = kin.jacobian(q, params)
        np.testing.assert_allclose(np.vstack([jacp, jacr[2:]]), J, atol=1e-9, rtol=0)
        np.testing.assert_allclose(jacr[:2], 0.0, atol=1e-12)  # every rotation is about the vertical


def test_forward_dynamics_matches_mujoco_qacc(params):
    model = load_model(params)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(2)
    for q, qd, _ in random_states(params, N_STATES, seed=3):
        tau = rng.uniform(-0.5, 0.5) * params.effort
        data.ctrl[:] = tau
        _mj_state(model, data, q, qd)
        np.testing.assert_allclose(dyn.forward_dynamics(q, qd, tau, params), data.qacc, atol=1e-9, rtol=1e-9)


def test_inverse_dynamics_and_regressor_match_mj_inverse(params):
    model = load_model(params)
    data = mujoco.MjData(model)
    pi = dynamic_parameters(params)
    for q, qd, qdd in random_states(params, N_STATES, seed=4):
        _mj_state(model, data, q, qd)
        data.qacc[:] = qdd
        mujoco.mj_inverse(model, data)
        np.testing.assert_allclose(dyn.inverse_dynamics(q, qd, qdd, params), data.qfrc_inverse, atol=1e-9, rtol=0)
        np.testing.assert_allclose(dyn.regressor(q, qd, qd, qdd, params) @ pi, data.qfrc_inverse, atol=1e-9, rtol=0)


def test_regressor_is_linear_in_any_dynamic_parameters():
    """Y depends on geometry only: random masses/inertias/drives give Y·π(params) = MuJoCo's inverse dynamics."""
    rng = np.random.default_rng(5)
    base = ScaraParams()
    for trial in range(5):
        p = base.replace(
            link1_mass=rng.uniform(5, 15), link2_mass=rng.uniform(4, 12), quill_mass=rng.uniform(1, 3),
            wrist_mass=rng.uniform(0.5, 2), link1_inertia=(0.05,) + (0.3 * rng.uniform(0.5, 1),) * 2,
            link2_inertia=(0.04,) + (0.2 * rng.uniform(0.5, 1),) * 2, payload_mass=rng.uniform(0, 6),
            rotor_inertias=tuple(rng.uniform(1e-5, 3e-4, 4)), motor_viscous=tuple(rng.uniform(1e-4, 2e-3, 4)))
        model = load_model(p)
        data = mujoco.MjData(model)
        pi = dynamic_parameters(p)
        for q, qd, qdd in random_states(p, 10, seed=10 + trial):
            _mj_state(model, data, q, qd)
            data.qacc[:] = qdd
            mujoco.mj_inverse(model, data)
            np.testing.assert_allclose(dyn.regressor(q, qd, qd, qdd, base) @ pi, data.qfrc_inverse, atol=1e-9)


def test_regressor_with_reference_velocity_is_b_qddr_plus_c_qdr(params):
    pi = dynamic_parameters(params)
    rng = np.random.default_rng(6)
    for q, qd, qdd in random_states(params, 20, seed=7):
        qdr = rng.normal(size=4)
        expected = (dyn.inertia(q, params) @ qdd + dyn.coriolis(q, qd, params) @ qdr
                    + dyn.friction(qdr, params) + dyn.gravity(q, params))
        np.testing.assert_allclose(dyn.regressor(q, qd, qdr, qdd, params) @ pi, expected, atol=1e-10)


def test_inertia_symmetric_positive_definite_and_skew_symmetry(params):
    h = 1e-6
    for q, qd, _ in random_states(params, N_STATES, seed=8):
        B = dyn.inertia(q, params)
        np.testing.assert_array_equal(B, B.T)
        assert np.linalg.eigvalsh(B).min() > 0
        Bdot = (dyn.inertia(q + h * qd, params) - dyn.inertia(q - h * qd, params)) / (2 * h)
        N = Bdot - 2 * dyn.coriolis(q, qd, params)
        np.testing.assert_allclose(N, -N.T, atol=1e-7)
        x = np.random.default_rng(0).normal(size=4)
        assert abs(x @ N @ x) < 1e-7


def test_jacobian_dot_is_the_derivative_of_the_jacobian(params):
    h = 1e-6
    for q, qd, _ in random_states(params, N_STATES, seed=9):
        fd = (kin.jacobian(q + h * qd, params) - kin.jacobian(q - h * qd, params)) / (2 * h)
        np.testing.assert_allclose(kin.jacobian_dot(q, qd, params), fd, atol=1e-8)


def test_jacobian_is_the_derivative_of_forward(params):
    h = 1e-6
    for q, _, _ in random_states(params, 20, seed=10):
        fd = np.column_stack([(kin.forward(q + h * e, params) - kin.forward(q - h * e, params)) / (2 * h)
                              for e in np.eye(4)])
        np.testing.assert_allclose(kin.jacobian(q, params), fd, atol=1e-8)


def test_pose_is_the_product_of_the_dh_matrices(params):
    """T_e^b = T_0^b A_1^0 A_2^1 A_3^2 A_4^3 with the DH table of Table 2.1."""

    def dh(a, alpha, d, theta):
        ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
        return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d],
                         [0, 0, 0, 1]])

    for q, _, _ in random_states(params, 20, seed=11):
        T0b = np.eye(4)
        T0b[2, 3] = params.d0
        T = T0b @ dh(params.a1, 0, 0, q[0]) @ dh(params.a2, math.pi, 0, q[1]) @ dh(0, 0, q[2], 0) @ dh(0, 0, 0, q[3])
        np.testing.assert_allclose(kin.pose(q, params), T, atol=1e-12)


@pytest.mark.parametrize("elbow", [1, -1])
def test_inverse_recovers_q_on_both_elbows(params, elbow):
    for q, _, _ in random_states(params, N_STATES, seed=12):
        q = q.copy()
        q[1] = elbow * abs(q[1])
        q_back = kin.inverse(kin.forward(q, params), params, elbow=elbow)
        np.testing.assert_allclose(q_back, q, atol=1e-9)


def test_inverse_rejects_unreachable_points(params):
    with pytest.raises(ValueError, match="unreachable.*radius"):
        kin.inverse([1.2, 0.0, 0.3, 0.0], params)
    with pytest.raises(ValueError, match="d3"):
        kin.inverse([0.5, 0.2, 2.0, 0.0], params)
    with pytest.raises(ValueError, match="elbow"):
        kin.inverse([0.5, 0.2, 0.3, 0.0], params, elbow=0)


# The report's manipulability measures w1..w6 (Sect. 3.3), printed to 4 decimals.
REPORT_W = (0.1017, 0.2165, 0.2165, 0.1250, 0.0773, 0.0520)


@pytest.mark.parametrize("task", ["planar", "full"])
def test_report_manipulability_measures(task):
    p = ScaraParams()
    for q, w in zip(manip.REPORT_CONFIGURATIONS, REPORT_W, strict=True):
        assert round(manip.measure(q, p, task), 4) == w


@pytest.mark.parametrize("task", ["planar", "full"])
def test_manipulability_of_rows_is_the_closed_form(task):
    """w over (N, 4) rows (the IK figures' curve) is a1 a2 |sin θ2| row by row, and each row's scalar w."""
    p = ScaraParams()
    q = np.random.default_rng(3).uniform([-2.5, -2.5, 0.2, -3.0], [2.5, 2.5, 0.8, 3.0], (200, 4))
    w = manip.measure(q, p, task)
    assert w.shape == (200,)
    np.testing.assert_allclose(w, p.a1 * p.a2 * np.abs(np.sin(q[:, 1])), rtol=1e-9, atol=1e-12)
    assert w.tolist() == [manip.measure(row, p, task) for row in q]


@pytest.mark.parametrize("task", ["planar", "full"])
def test_velocity_and_force_ellipsoids_are_dual(task):
    p = ScaraParams()
    for q in manip.REPORT_CONFIGURATIONS:
        J = manip.task_jacobian(q, p, task)
        vel, force = manip.velocity_ellipsoid(q, p, task), manip.force_ellipsoid(q, p, task)
        np.testing.assert_allclose(np.abs(vel.axes.T @ force.axes), np.eye(len(J)), atol=1e-12)
        np.testing.assert_allclose(vel.semi_axes * force.semi_axes, 1.0, rtol=1e-12)
        for u, s, f in zip(vel.axes.T, vel.semi_axes, force.semi_axes, strict=True):
            v = s * u  # on the velocity ellipsoid: v^T (J J^T)^-1 v = 1
            assert v @ np.linalg.solve(J @ J.T, v) == pytest.approx(1.0, rel=1e-9)
            g = f * u  # on the force ellipsoid: γ^T (J J^T) γ = 1
            assert g @ (J @ J.T) @ g == pytest.approx(1.0, rel=1e-9)


def test_force_ellipsoid_is_infinite_at_a_singularity():
    f = manip.force_ellipsoid([0.3, 0.0, 0.5, 0.0], ScaraParams())
    assert np.isinf(f.semi_axes).any() or f.semi_axes.max() > 1e12


# ---- MJCF generated from the parameters ----

def test_mjcf_reads_every_number_from_params():
    p = ScaraParams().replace(a1=0.45, link1_mass=11.0, effort_limits=(200.0, 90.0, 350.0, 8.0))
    model = load_model(p)
    np.testing.assert_allclose(model.dof_armature, p.armature)
    np.testing.assert_allclose(model.dof_damping, p.viscous)
    np.testing.assert_allclose(model.actuator_ctrlrange, np.column_stack([-p.effort, p.effort]))
    np.testing.assert_allclose(model.jnt_range, np.column_stack([p.lower, p.upper]))
    assert model.opt.timestep == 0.001
    assert model.body("link1").mass[0] == 11.0
    assert model.body("link2").pos[0] == 0.45


def test_payload_mass_changes_at_run_time_without_recompiling():
    p0, p3 = ScaraParams().with_payload(0.0), ScaraParams().with_payload(3.0)
    model = load_model(p0)
    set_payload(model, p3)
    data = mujoco.MjData(model)
    M = np.zeros((4, 4))
    for q, qd, _ in random_states(p3, 10, seed=13):
        _mj_state(model, data, q, qd)
        mujoco.mj_fullM(model, data, M)
        np.testing.assert_allclose(M, dyn.inertia(q, p3), atol=1e-9)
        np.testing.assert_allclose(data.qfrc_bias, dyn.nonlinear(q, qd, p3) - dyn.friction(qd, p3), atol=1e-9)


def test_xml_is_deterministic():
    assert to_xml(ScaraParams()) == to_xml(ScaraParams())


# ---- parameters ----

def test_dynamic_parameters_in_the_reports_order():
    p = ScaraParams()
    pi = dict(zip(DYNAMIC_PARAMETER_NAMES, dynamic_parameters(p), strict=True))
    assert len(pi) == 14
    assert pi["m_l3"] == pytest.approx(p.quill_mass + p.wrist_mass + p.payload_mass)
    assert pi["I_l4"] == pytest.approx(p.wrist_inertia[2] + p.payload_inertia[2])
    assert pi["m_l1"] == p.link1_mass and pi["F_m4"] == p.motor_viscous[3]


def test_with_payload():
    p = ScaraParams()
    assert p.with_payload(0.0).payload_mass == 0.0 and p.with_payload(0.0).payload_inertia == (0, 0, 0)
    assert p.with_payload(3.0) == p
    assert p.with_payload(6.0).payload_inertia == pytest.approx((6e-3,) * 3)
    with pytest.raises(ValueError, match="mass"):
        p.with_payload(-1.0)
    with pytest.raises(ValueError, match="mass"):
        p.with_payload(float("nan"))


@pytest.mark.parametrize("changes, field", [
    ({"link1_mass": 0.0}, "link1_mass"),
    ({"quill_mass": -1.0}, "quill_mass"),
    ({"link2_inertia": (0.1, 0.1, -0.1)}, "link2_inertia"),
    ({"link2_inertia": (0.01, 0.01, 0.1)}, "link2_inertia"),
    ({"joint_lower": (0.0, -1.0, 0.3, -1.0), "joint_upper": (0.0, 1.0, 1.0, 1.0)}, "joint_lower"),
    ({"effort_limits": (1.0, 1.0, 0.0, 1.0)}, "effort_limits"),
    ({"gear_ratios": (1.0, 1.0, 1.0)}, "gear_ratios"),
    ({"a1": float("nan")}, "a1"),
    ({"l1": 0.7}, "l1"),
])
def test_params_validation_names_the_field(changes, field):
    with pytest.raises(ValueError, match=field):
        ScaraParams().replace(**changes)


# ---- bad input ----

Q = np.array([0.1, 0.5, 0.6, 0.2])

PUBLIC_CALLS = {
    "forward": lambda a: kin.forward(a, ScaraParams()),
    "pose": lambda a: kin.pose(a, ScaraParams()),
    "jacobian": lambda a: kin.jacobian(a, ScaraParams()),
    "jacobian_dot(q)": lambda a: kin.jacobian_dot(a, Q, ScaraParams()),
    "jacobian_dot(qd)": lambda a: kin.jacobian_dot(Q, a, ScaraParams()),
    "inverse": lambda a: kin.inverse(a, ScaraParams()),
    "inertia": lambda a: dyn.inertia(a, ScaraParams()),
    "coriolis(q)": lambda a: dyn.coriolis(a, Q, ScaraParams()),
    "coriolis(qd)": lambda a: dyn.coriolis(Q, a, ScaraParams()),
    "gravity": lambda a: dyn.gravity(a, ScaraParams()),
    "friction": lambda a: dyn.friction(a, ScaraParams()),
    "inverse_dynamics(qdd)": lambda a: dyn.inverse_dynamics(Q, Q, a, ScaraParams()),
    "forward_dynamics(tau)": lambda a: dyn.forward_dynamics(Q, Q, a, ScaraParams()),
    "regressor(qd_r)": lambda a: dyn.regressor(Q, Q, a, Q, ScaraParams()),
    "regressor(qdd_r)": lambda a: dyn.regressor(Q, Q, Q, a, ScaraParams()),
    "measure": lambda a: manip.measure(a, ScaraParams()),
    "velocity_ellipsoid": lambda a: manip.velocity_ellipsoid(a, ScaraParams()),
}


@pytest.mark.parametrize("name", sorted(PUBLIC_CALLS))
@pytest.mark.parametrize("bad, why", [
    (np.zeros(3), "shape"), (np.zeros((4, 1)), "shape"), ([0.1, float("nan"), 0, 0], "finite"),
    ([0.1, 0.2, float("inf"), 0], "finite"), ("abcd", "4 numbers"), (None, "4 numbers"),
])
def test_public_functions_reject_bad_arrays(name, bad, why):
    with pytest.raises(ValueError, match=why):
        PUBLIC_CALLS[name](bad)


def test_manipulability_rejects_unknown_task():
    with pytest.raises(ValueError, match="task"):
        manip.measure(Q, ScaraParams(), task="xyz")


def test_the_compiled_jacobian_helpers_match_the_matrices(params):
    """The scalar kernels the CLIK loops and laws call (J_A⁻¹r, J̇_A q̇, J_A q̇, J_Aᵀr, k(q), diag B) against the
    4×4 matrices of the public functions."""
    rng = np.random.default_rng(14)
    a1, a2, d0 = params.a1, params.a2, params.d0
    for q, qd, _ in random_states(params, 30, seed=15):
        r = rng.normal(size=4)
        t1, t2 = q[0], q[1]
        np.testing.assert_allclose(kin.jacobian(q, params) @ kin.solve_jacobian(t1, t2, tuple(r), a1, a2), r,
                                   atol=1e-10)
        np.testing.assert_allclose(kin.jacobian_dot_qd(t1, t2, qd[0], qd[1], a1, a2),
                                   kin.jacobian_dot(q, qd, params) @ qd, atol=1e-12)
        np.testing.assert_allclose(kin.jacobian_qd(t1, t2, tuple(qd), a1, a2), kin.jacobian(q, params) @ qd,
                                   atol=1e-12)
        np.testing.assert_allclose(kin.jacobian_transpose(t1, t2, tuple(r), a1, a2), kin.jacobian(q, params).T @ r,
                                   atol=1e-12)
        np.testing.assert_allclose(kin.pose_of(*q, a1, a2, d0), kin.forward(q, params), atol=0)


def test_inertia_diagonal_is_the_diagonal(params):
    for q, _, _ in random_states(params, 10, seed=16):
        np.testing.assert_allclose(dyn.inertia_diagonal_of(np.cos(q[1]), dyn.constants(params)),
                                   np.diag(dyn.inertia(q, params)), atol=0)
        np.testing.assert_allclose(dyn.inertia_diagonal_rows(q[None], dyn.constants(params)[None])[0],
                                   np.diag(dyn.inertia(q, params)), atol=0)
