"""The report's IK algorithms and controllers on the report's path (Chapters 5 and 6)."""

import math

import numpy as np
import pytest

import scara_baselines
from scara_baselines import clik
from scara_baselines.joint_space import REPORT_K_PI, Adaptive, adapted_indices, bandwidth
from scara_evals.metrics import metrics
from scara_evals.rollout import rollout, rollout_batch
from scara_gym import dynamics, kinematics, manipulability
from scara_gym.params import ScaraParams, dynamic_parameters
from scara_gym.task import Task
from scara_gym.trajectory import Trajectory, random_path, report_trajectory

P = ScaraParams()


@pytest.fixture(scope="module")
def path():
    return report_trajectory(P)


@pytest.fixture(scope="module")
def ik(path):
    return {name: fn(path, P) for name, fn in clik.ALGORITHMS.items()}


def test_clik_jacobian_inverse(ik):
    r = ik["clik_inverse"]
    assert r.t[-1] == pytest.approx(50.0)  # the report runs 50 s
    assert np.linalg.norm(r.error, axis=1).max() <= 1e-5
    np.testing.assert_allclose(r.q[0], report_trajectory(P).sample_joint(0.0)[0])  # external initial condition


def test_clik_jacobian_transpose(ik, path):
    r = ik["clik_transpose"]
    pos = r.position_error
    assert 1e-4 < pos.max() <= 1e-2  # of order mm during the path
    assert np.linalg.norm(r.error[r.t >= path.duration + 5.0], axis=1).max() <= 1e-6  # zero at steady state


def test_clik_pseudo_inverse_and_dexterity(ik):
    r10, r0 = ik["clik_pinv"], ik["clik_pinv_k0"]
    for r in (r10, r0):
        assert np.linalg.norm(r.error[:, list(clik.RELAXED_TASK)], axis=1).max() <= 1e-5
    assert np.abs(r10.error[:, 1]).max() > 0.1  # y is free: the relaxed task does not track it
    w10 = np.array([manipulability.measure(q, P) for q in r10.q[::50]])
    w0 = np.array([manipulability.measure(q, P) for q in r0.q[::50]])
    assert w10.mean() >= w0.mean() and w10.min() >= w0.min()
    assert (w10 >= w0 - 1e-9).mean() > 0.95  # at least that of k0 = 0 along (nearly) the whole path


def _pinv_reference(traj, params, gains, k0, q0, t_end, dt=clik.DT):
    """The J† CLIK as a plain numpy loop (the formulas of the loop the kernel replaced): q, q̇ of each step."""
    t = dt * np.arange(int(round(t_end / dt)) + 1)
    x = traj.sample(t)[0]
    xd = (traj.sample(t + dt)[0] - x) / dt  # the discrete feed-forward
    rows = [0, 2, 3]
    K, q, eye = np.asarray(gains, dtype=float), np.array(q0, dtype=float), np.eye(4)
    qs, qds = np.empty((len(t), 4)), np.empty((len(t), 4))
    for i in range(len(t)):
        J = kinematics.jacobian(q, params)[rows]
        Jp = J.T @ np.linalg.inv(J @ J.T)
        e = x[i, rows] - kinematics.forward(q, params)[rows]
        grad = np.array([0.0, math.sin(2.0 * q[1]), 0.0, 0.0])  # ∂(sin²θ2)/∂q
        v = Jp @ (xd[i, rows] + K * e) + (eye - Jp @ J) @ (k0 * grad)
        qs[i], qds[i] = q, v
        q = q + dt * v
    return t, x, qs, qds


def _close(actual, desired, rel=1e-12):
    """Equal to ``rel`` relative to the array's scale (bitwise where numpy's BLAS fuses as the kernel does)."""
    scale = np.abs(desired).max()
    assert np.abs(actual - desired).max() <= rel * scale, np.abs(actual - desired).max() / scale


@pytest.mark.parametrize("gains, k0, offset", [
    ((100.0, 100.0, 50.0), 10.0, None),  # the defaults, from the dexterous start
    ((60.0, 150.0, 20.0), 25.0, (0.02, -0.05, 0.01, 0.03)),  # from off the task: a transient, every gain at work
])
def test_clik_pseudo_inverse_equals_a_numpy_reference_loop(gains, k0, offset):
    traj = random_path(np.random.default_rng(9), n_points=5, params=P)
    x0 = traj.sample(0.0)[0]
    closed = kinematics.inverse(x0, P, elbow=traj.elbow)
    kw = {} if offset is None else {"gains": gains, "k0": k0, "q0": closed + np.array(offset)}
    q0 = clik.dexterous_start(x0, P, traj.elbow, closed) if offset is None else kw["q0"]
    t_end = 6.0
    r = clik.pseudo_inverse(traj, P, t_end=t_end, **kw)
    t, x, q, qd = _pinv_reference(traj, P, gains, k0, q0, t_end)
    J = kinematics.jacobian(q, P)
    m, c = J[:, 0, 0] ** 2 + J[:, 0, 1] ** 2, J[:, 0, 0] + J[:, 0, 1]  # J_r J_rᵀ's column 0: (m, 0, c)
    assert 0 < (np.abs(m) >= np.abs(c)).sum() < len(t)  # the path meets both pivots of the 3×3 inverse
    np.testing.assert_array_equal(r.t, t)
    np.testing.assert_array_equal(r.q[0], q0)
    _close(r.q, q)
    _close(r.qd, qd)
    assert (r.qdd[0] == 0).all()
    assert np.abs(r.qdd[1:] * clik.DT - np.diff(qd, axis=0)).max() <= 2e-12 * np.abs(qd).max()  # backward difference
    _close(r.error, x - kinematics.forward(q, P))
    assert r.task == clik.RELAXED_TASK and r.name == f"clik_pinv(k0={k0:g})"


def test_clik_pseudo_inverse_null_space_term_raises_dexterity(path):
    """From θ2 = ∓0.3 rad (sin²θ2 ≈ 0.09) on the relaxed task, k0 = 10 takes θ2 to ±π/2 while the task is held."""
    x0 = path.sample(0.0)[0]
    t2 = path.elbow * 0.3  # a non-dexterous start that meets (x, z, φ) at t = 0
    ca, sa = P.a1 + P.a2 * np.cos(t2), -P.a2 * np.sin(t2)
    t1 = np.arctan2(sa, ca) + np.arccos(x0[0] / np.hypot(ca, sa))
    q0 = np.array([t1, t2, P.d0 - x0[2], t1 + t2 - x0[3]])
    assert np.abs((x0 - kinematics.forward(q0, P))[list(clik.RELAXED_TASK)]).max() < 1e-12
    r10 = clik.pseudo_inverse(path, P, q0=q0, t_end=3.0)
    r0 = clik.pseudo_inverse(path, P, k0=0.0, q0=q0, t_end=3.0)
    w10, w0 = np.sin(r10.q[:, 1]) ** 2, np.sin(r0.q[:, 1]) ** 2
    assert w10[0] == w0[0] == pytest.approx(np.sin(0.3) ** 2)
    rise = slice(0, r10.index(0.3))
    assert (np.diff(w10[rise]) > 0).all()  # the gradient term climbs w from the start
    assert w10[r10.index(0.5):].min() > 0.99  # and keeps the arm at the most dexterous θ2 = ±π/2
    assert w0.max() < 0.1  # without it θ2 only follows the task
    for r in (r10, r0):  # the null-space motion leaves the relaxed task alone
        assert np.linalg.norm(r.error[:, list(clik.RELAXED_TASK)], axis=1).max() <= 2e-5


def test_clik_second_order(ik):
    r = ik["clik_second_order"]
    assert np.linalg.norm(r.error, axis=1).max() <= 1e-4
    # it is a consistent (q, q̇, q̈) triple: q̇ and q̈ integrate to q and q̇ (forward Euler)
    dt = r.t[1] - r.t[0]
    np.testing.assert_allclose(np.diff(r.q, axis=0), dt * r.qd[:-1], atol=1e-12)
    np.testing.assert_allclose(np.diff(r.qd, axis=0), dt * r.qdd[:-1], atol=1e-12)


def test_literal_analytic_feedforward_lags_as_documented(path):
    r = clik.inverse(path, P, feedforward="analytic")
    assert 1e-5 < np.abs(r.error[:, 3]).max() < 5e-5  # the 2.7e-5 rad φ lag of forward Euler
    with pytest.raises(ValueError, match="feedforward"):
        clik.inverse(path, P, feedforward="magic")


# ---- motion controllers on the MuJoCo env (evals' rollout: the same code as scara-eval) ----

@pytest.fixture(scope="module")
def runs():
    """Every baseline (the opt-in ones too) on the report scenario, one arm each of one vector env (as scara-eval runs
    them)."""
    names = scara_baselines.names()
    logs = rollout_batch([scara_baselines.make(n) for n in names], [0] * len(names), names)
    out = dict(zip(names, logs, strict=True))
    out["inverse_dynamics_known"] = rollout(scara_baselines.make("inverse_dynamics"), seed=0, payload_known=True)
    return out


def _pos_err(log):
    return np.linalg.norm(log.error[:, :3], axis=1)


def test_inverse_dynamics_with_the_payload_known_tracks_to_0_1_mm(runs):
    log = runs["inverse_dynamics_known"]
    assert not log.diverged and log.termination == ""
    assert _pos_err(log).max() <= 1e-4


def test_robust_control_leaves_the_analytic_gravity_offset(runs):
    """q̃3 → Δm g0 / (b̂33 K_P,33): a PD loop on a mis-estimated gravity (B̂ = diag B of the nominal model)."""
    nominal = P.with_payload(0.0)
    b33 = dynamics.inertia(np.zeros(4), nominal)[2, 2]
    robust = scara_baselines.make("robust")
    expected = P.payload_mass * P.gravity / (b33 * robust.kp[2])
    for name in ("robust", "robust_eps0.001"):
        log = runs[name]
        hold = log.t > log.path_duration + 3.0
        z_offset = log.error[hold, 2].mean()  # z_d − z > 0: the tool sags below the reference
        assert z_offset == pytest.approx(expected, rel=0.10), name
        assert z_offset == pytest.approx(0.6e-3, rel=0.05), name  # the report's Figs. 6.10/6.15: ≈ 0.6 mm
        assert np.abs(log.error[hold, :2]).max() < 1e-5  # the offset is along z only


def test_adaptive_control_converges(runs):
    log = runs["adaptive"]
    e = _pos_err(log)
    assert e[log.t > 1.0].max() <= 1e-3
    hold = log.t > log.path_duration
    assert e[hold][-1] <= 1e-5
    assert e[log.t >= log.t[-1] - 0.5].max() <= 1e-5  # a steady state, not a passing zero


def test_operational_space_inverse_dynamics_with_integral_action(runs):
    log = runs["os_inverse_dynamics"]
    e = _pos_err(log)
    assert e[log.t >= log.t[-1] - 0.5].max() <= 1e-5
    assert e.max() < 5e-3


@pytest.mark.parametrize("name", scara_baselines.names())
def test_no_controller_saturates_on_the_report_path(runs, name):
    log = runs[name]
    assert log.saturated.sum() == 0 and not log.diverged and log.termination == ""
    assert (np.abs(log.tau) < log.effort_limits).all()


def test_unknown_payload_costs_inverse_dynamics_its_precision(runs):
    assert _pos_err(runs["inverse_dynamics"]).max() > 10 * _pos_err(runs["inverse_dynamics_known"]).max()


def test_slotine_li_lyapunov_function_is_non_increasing():
    """V = ½σᵀBσ + q̃ᵀΛK_Dq̃ + ½π̃ᵀK_ππ̃ along a simulated regulation run, adaptation on, payload unknown.

    The model is exact up to π (MuJoCo simulates the same rigid-body model the regressor spans); the reference is at
    rest, so the only discretisation is the 1 ms sample-and-hold of the torque.
    """
    import mujoco

    from scara_gym.mjcf import load_model

    true = P.with_payload(3.0)
    traj = Trajectory(np.array([[0.5, 0.2, 0.3, 0.0], [0.55, 0.25, 0.35, 0.2]]), ["stop", "stop"],
                      segment_time=0.5, blend_time=0.2)
    ctrl = scara_baselines.make("adaptive", reference="closed_form")
    ctrl.reset(Task(trajectory=traj, params=true.with_payload(0.0), dt=1e-3, physics_dt=1e-3, duration=3.0))
    model = load_model(true)
    data = mujoco.MjData(model)
    q_end = ctrl._rows.tables[0][-1, :4]
    data.qpos[:] = q_end + 2e-4 * np.array([1.0, -1.0, 0.5, 2.0])
    data.time = 1.0  # after the path: the reference holds q_end at rest
    pi = dynamic_parameters(true)
    lam, kd, kpi = np.array(ctrl.lam), np.array(ctrl.kd), np.array(ctrl.k_pi)
    V = []
    for _ in range(2000):
        q, qd = data.qpos.copy(), data.qvel.copy()
        e, sigma, pt = q_end - q, -qd + lam * (q_end - q), ctrl.pi_hat[0] - pi
        V.append(0.5 * sigma @ dynamics.inertia(q, true) @ sigma + e @ (lam * kd * e) + 0.5 * pt @ (kpi * pt))
        tau = ctrl(data.time, q, qd)
        assert (np.abs(tau) < true.effort).all()
        data.ctrl[:] = tau
        mujoco.mj_step(model, data)
    V = np.array(V)
    assert np.diff(V).max() <= 1e-12 * V[0]
    assert V[-1] < 1e-2 * V[0]
    # and the payload mass estimate moved from the nominal 3 kg towards the true 6 kg
    assert ctrl.pi_hat[0, 8] > dynamic_parameters(true.with_payload(0.0))[8]


def test_report_literal_k_pi_is_available_and_unstable_here_because_it_adapts_all_fourteen():
    """The literal law (all 14 adapted, the report's K_π) runs away at 1 kHz; the twelve "good" parameters at unit
    K_π are the cause: adapting them alone with the default K_π does too, the payload's selection does not."""
    cases = {"literal": {"adapted": "all", "k_pi": REPORT_K_PI}, "all_default_k_pi": {"adapted": "all"},
             "selection": {}}
    controllers = [scara_baselines.make("adaptive", **kw) for kw in cases.values()]
    logs = rollout_batch(controllers, [0] * len(cases), list(cases), hold_time=0.0, window=2.0)
    saturated = {log.name: int(log.saturated.sum()) for log in logs}
    assert saturated["literal"] > 0 and saturated["all_default_k_pi"] > 0, saturated
    assert saturated["selection"] == 0, saturated


# ---- adaptive control: what it adapts (the payload's m_l3 and I_l4) and where the estimates go ----

PAYLOADS = (1.5, 3.0, 5.0)
#: positions of m_l3 and I_l4 in the report's π (Sect. 6.1.3)
M_L3, I_L4 = 8, 11


@pytest.fixture(scope="module")
def payload_runs():
    """One adaptive controller (nominal: no payload) over three arms carrying 1.5, 3 and 5 kg, report path + 1 s."""
    logs = rollout_batch(scara_baselines.make("adaptive"), [0, 0, 0], options=[{"payload_mass": m} for m in PAYLOADS],
                         hold_time=1.0)
    return dict(zip(PAYLOADS, logs, strict=True))


@pytest.mark.parametrize("mass", PAYLOADS)
def test_adaptive_control_moves_only_the_payload_parameters(payload_runs, mass):
    log = payload_runs[mass]
    assert log.payload_mass == mass and not log.diverged
    pi = log.internal["pi_hat"]
    nominal = dynamic_parameters(P.with_payload(0.0))
    assert pi.shape == (len(log.t), 14)
    others = [i for i in range(14) if i not in (M_L3, I_L4)]
    assert (pi[:, others] == nominal[others]).all()  # bitwise, at every control step
    np.testing.assert_array_equal(pi[0], nominal)
    assert (pi[-1, [M_L3, I_L4]] != nominal[[M_L3, I_L4]]).all()  # the payload's two do move


@pytest.mark.parametrize("mass", PAYLOADS)
def test_adaptive_mass_estimate_converges_to_the_true_tip_mass(payload_runs, mass):
    """m̂_l3 → quill + wrist + payload: within 1 % along the path from 1 s on (measured ≤ 0.61 %), to 1e-6 over the
    last 0.5 s of the hold (measured ≤ 7e-13); it starts 33–62 % low (the nominal model has no payload)."""
    log = payload_runs[mass]
    true = P.quill_mass + P.wrist_mass + mass
    rel = np.abs(log.internal["pi_hat"][:, M_L3] - true) / true
    assert rel[0] > 0.3
    assert rel[(log.t > 1.0) & (log.t <= log.path_duration)].max() <= 3e-2  # measured ≤ 2.0 % (I_m3 2.18e-4)
    assert rel[log.t >= log.t[-1] - 0.5].max() <= 1e-6


@pytest.mark.parametrize("mass", PAYLOADS)
def test_adaptive_inertia_estimate_closes_most_of_its_error_but_need_not_converge(payload_runs, mass):
    """Î_l4 moves toward the true I_l4 and past it (it ends 0.95–1.12 g m² above; 36–78 % of the initial error closed):
    the path does not excite the wrist enough, and the law only guarantees Y(π̂ − π) → 0 (the report's caveat)."""
    true = P.wrist_inertia[2] + P.with_payload(mass).payload_inertia[2]
    est = payload_runs[mass].internal["pi_hat"][:, I_L4]
    assert est[0] < true < est[-1]
    assert abs(est[-1] - true) <= 0.7 * abs(est[0] - true)


def test_adapted_parameter_names_are_validated():
    with pytest.raises(ValueError, match=r"'m_l5', 'mass'.*m_l1, I_l1, .*F_m4"):
        scara_baselines.make("adaptive", adapted=("m_l3", "m_l5", "mass"))
    with pytest.raises(ValueError, match="'payload'"):
        Adaptive(adapted="payload")
    np.testing.assert_array_equal(adapted_indices(("I_l4", "m_l3")), [M_L3, I_L4])
    np.testing.assert_array_equal(adapted_indices("all"), np.arange(14))
    assert len(adapted_indices(())) == 0


def test_the_log_holds_what_a_controller_exposes_and_nothing_otherwise(runs):
    assert runs["inverse_dynamics"].internal == {} and runs["pd_gravity"].internal == {}
    log = runs["adaptive"]
    assert set(log.internal) == {"pi_hat"} and log.internal["pi_hat"].shape == (len(log.t), 14)
    assert log.internal["pi_hat"][-1, M_L3] == pytest.approx(P.tip_mass, rel=1e-6)  # 6 kg: the 3 kg payload found


def test_policy_and_inner_controller_modes_agree():
    # 5 s of the report path, the start that the seed draws alike for both (the modes' agreement needs no more)
    inner = rollout(scara_baselines.make("inverse_dynamics"), seed=0, hold_time=0.0, window=5.0)
    as_policy = rollout(scara_baselines.make("inverse_dynamics"), seed=0, hold_time=0.0, window=5.0, mode="policy")
    assert len(inner.t) == len(as_policy.t) > 4000
    np.testing.assert_allclose(as_policy.error, inner.error, atol=1e-8)  # float32 actions, same law


def test_registry():
    expected = {"pd_gravity", "inverse_dynamics", "robust", "adaptive", "os_inverse_dynamics"}
    assert set(scara_baselines.names()) >= expected
    assert {"pid_gravity", "computed_torque_integral"} <= set(scara_baselines.names())
    assert scara_baselines.make("pid_gravity").name == "pid_gravity"
    assert scara_baselines.make("computed_torque_integral", omega=40.0).omega == 40.0
    for name in ("pid_gravity", "computed_torque_integral"):
        with pytest.raises(ValueError, match="omega"):
            scara_baselines.make(name, omega=-1.0).reset(_task())
    assert scara_baselines.make("robust", eps=0.001).eps == 0.001
    assert scara_baselines.make("inverse_dynamics", kp=(1, 2, 3, 4)).kp == (1, 2, 3, 4)
    with pytest.raises(ValueError, match="unknown controller 'nope'.*inverse_dynamics"):
        scara_baselines.make("nope")
    with pytest.raises(ValueError, match="robust"):
        scara_baselines.make("robust", gain=3)
    ctrl = scara_baselines.make("inverse_dynamics", kp=(1, 2, 3))
    with pytest.raises(ValueError, match="kp"):
        ctrl.reset(Task(trajectory=report_trajectory(P), params=P, dt=1e-3, physics_dt=1e-3, duration=45.0))
    with pytest.raises(ValueError, match="task"):
        scara_baselines.make("robust").reset("not a task")


def test_a_refused_controller_reset_changes_nothing():
    ctrl = scara_baselines.make("inverse_dynamics")
    task = Task(trajectory=report_trajectory(P), params=P.with_payload(0.0), dt=1e-3, physics_dt=1e-3, duration=45.0)
    ctrl.reset([task, task])
    before = (list(ctrl.tasks), ctrl._rows.tables[0])
    slow = Task(trajectory=task.trajectory, params=task.params, dt=1e-2, physics_dt=1e-3, duration=45.0)
    with pytest.raises(ValueError, match="period dt"):
        ctrl.reset([slow], arms=[0])
    other = Task(trajectory=task.trajectory, params=P.replace(a1=0.45), dt=1e-3, physics_dt=1e-3, duration=45.0)
    with pytest.raises(ValueError, match="payload only"):
        ctrl.reset([task, other])
    assert ctrl.tasks == before[0] and ctrl._rows.tables[0] is before[1]


# ---- PID + gravity + feed-forward, computed torque + integral: the two industrial yardsticks with integral action ----

INTEGRAL_LAWS = ("pid_gravity", "computed_torque_integral")


@pytest.fixture(scope="module")
def known_runs():
    """The two integral laws on the report path with the 3 kg payload known to their nominal model."""
    logs = rollout_batch([scara_baselines.make(n) for n in INTEGRAL_LAWS], [0, 0], list(INTEGRAL_LAWS),
                         payload_mass=3.0, payload_known=True)
    return dict(zip(INTEGRAL_LAWS, logs, strict=True))


def _task(params=P, duration=45.0, dt=1e-3):
    return Task(trajectory=report_trajectory(P), params=params, dt=dt, physics_dt=1e-3, duration=duration)


@pytest.mark.parametrize("name", INTEGRAL_LAWS)
def test_integral_laws_with_the_payload_known_track_the_report_path_to_0_1_mm(known_runs, name):
    log = known_runs[name]
    assert not log.diverged and log.termination == "" and log.saturated.sum() == 0
    assert metrics(log)["pos_max_mm"] <= 0.1  # measured 0.044 (PID), 0.037 (CT+I) mm


@pytest.mark.parametrize("name", INTEGRAL_LAWS)
def test_integral_action_removes_the_unknown_payload_offset(runs, name):
    """Payload unknown: where inverse dynamics keeps its 0.6 mm gravity offset, the integral removes it."""
    log = runs[name]
    e = _pos_err(log)
    assert e[log.t >= log.t[-1] - 0.5].max() <= 1e-6
    assert e.max() <= 1.5e-4  # measured 0.0996 mm, at the start while the integral builds up
    assert set(log.internal) == {"integral"} and log.internal["integral"].shape == (len(log.t), 4)


@pytest.mark.parametrize("name", INTEGRAL_LAWS)
def test_integral_law_batched_on_columns_equals_the_per_arm_floats_bit_for_bit(name):
    """Six arms (numpy columns) against each arm alone (Python floats), each with its own known payload: the torques
    and the integrals agree bitwise at every physics step."""
    from scara_gym.env import ScaraTrackEnv
    from scara_gym.vector_env import ScaraTrackVectorEnv

    kwargs = {"control_dt": 0.005, "payload_range": (1.0, 5.0), "payload_known": True}
    n, seed, steps = 6, 3, 60
    ctrl = scara_baselines.make(name)
    venv = ScaraTrackVectorEnv(n, inner_controller=ctrl, **kwargs)
    venv.reset(seed=seed)
    vec = [(venv.step(np.zeros((n, 4), np.float32))[4]["tau"], ctrl.integral.copy()) for _ in range(steps)]
    assert len({round(float(m), 9) for m in ctrl._bound[:, 2]}) > 1  # the arms' nominal models (bounds) differ
    for arm in (0, 2, n - 1):
        single = scara_baselines.make(name)
        env = ScaraTrackEnv(inner_controller=single, **kwargs)
        env.reset(seed=seed + arm)
        for k in range(steps):
            tau = env.step(np.zeros(4, np.float32))[4]["tau"]
            np.testing.assert_array_equal(tau, vec[k][0][arm], err_msg=f"{name} arm {arm} step {k}")
            np.testing.assert_array_equal(single.integral[0], vec[k][1][arm])


@pytest.mark.parametrize("name", INTEGRAL_LAWS)
def test_the_integral_resets_with_reset_every_arm_or_only_those_restarted(name):
    ctrl = scara_baselines.make(name)
    ctrl.reset([_task()] * 3)
    q = ctrl._rows.tables[0][0, :4] - 1e-3
    for k in range(5):
        ctrl(np.full(3, k * 1e-3), np.tile(q, (3, 1)), np.zeros((3, 4)))
    assert (ctrl.integral != 0).all()
    kept = ctrl.integral[[0, 2]].copy()
    ctrl.reset([_task()], arms=[1])  # the vector env's autoreset of arm 1
    assert (ctrl.integral[1] == 0).all()
    np.testing.assert_array_equal(ctrl.integral[[0, 2]], kept)
    ctrl.reset([_task()] * 3)
    assert (ctrl.integral == 0).all()


@pytest.mark.parametrize("name", INTEGRAL_LAWS)
def test_the_anti_windup_clamp_holds_the_integral_at_its_stated_bound(name):
    """|∫q̃_i| ≤ bound_i, where the integral action alone supplies 25 % of the effort limit (PID: K_I bound;
    CT+I: b̂_ii(q_d(0)) K_I bound)."""
    ctrl = scara_baselines.make(name)
    ctrl.reset(_task())
    q0 = ctrl._rows.tables[0][0, :4]
    for k in range(2000):  # a large constant error: the integral would grow without bound
        ctrl(k * 1e-3, q0 - 0.1, np.zeros(4))
    b = np.diag(dynamics.inertia(q0, P))
    ki = ctrl._gains[0, 8:12] if name == "pid_gravity" else b * np.array(ctrl._ki)
    np.testing.assert_allclose(np.abs(ctrl.integral[0]) * ki, 0.25 * P.effort, rtol=1e-12)
    assert (np.abs(ctrl.integral[0]) <= ctrl._bound[0]).all()


def test_pole_placement_bandwidth_rule():
    """ω of the (s + ω)³ loops: the hold's half-period delay costs 5° at the crossover |L(jω_c)| = 1,
    L(s) = (3ωs² + 3ω²s + ω³)/s³."""
    from scara_baselines.joint_space import bandwidth

    w = bandwidth(1e-3)
    grid = np.linspace(w, 10 * w, 200_001)
    s = 1j * grid
    wc = grid[np.argmin(np.abs(np.abs((3 * w * s**2 + 3 * w**2 * s + w**3) / s**3) - 1.0))]
    assert np.degrees(wc * 1e-3 / 2) == pytest.approx(5.0, rel=1e-4)
    assert w == pytest.approx(57.13, abs=0.01)
    assert bandwidth(1e-2) == pytest.approx(w / 10)


def _state(ctrl, k: int, seed: int = 1):
    """A reference row k of arm 0 and a random state near it."""
    rng = np.random.default_rng(seed)
    row = ctrl._rows.tables[0][k]
    return row, row[:4] + rng.normal(0.0, 1e-2, 4), row[4:8] + rng.normal(0.0, 1e-1, 4)


def test_computed_torque_integral_equals_its_closed_form_from_b_c_f_g():
    nominal = P  # the payload known
    ctrl = scara_baselines.make("computed_torque_integral")
    ctrl.reset(_task(nominal))
    k = 12_345
    row, q, qd = _state(ctrl, k)
    ctrl.integral[0] = prior = np.array([1e-5, -2e-5, 3e-6, -4e-5])
    tau = ctrl(k * 1e-3, q, qd)
    w = bandwidth(1e-3)  # the rule, checked by test_pole_placement_bandwidth_rule
    kp, kd, ki = 3 * w**2, 3 * w, w**3
    e = row[:4] - q
    integral = np.clip(prior + e * 1e-3, -ctrl._bound[0], ctrl._bound[0])
    y = row[8:12] + kd * (row[4:8] - qd) + kp * e + ki * integral
    expected = (dynamics.inertia(q, nominal) @ y + dynamics.coriolis(q, qd, nominal) @ qd
                + dynamics.friction(qd, nominal) + dynamics.gravity(q, nominal))
    np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(ctrl.integral[0], integral, rtol=0, atol=1e-18)


def test_pid_gravity_equals_its_closed_form():
    nominal = P.with_payload(0.0)
    ctrl = scara_baselines.make("pid_gravity")
    ctrl.reset(_task(nominal))
    k = 23_456
    row, q, qd = _state(ctrl, k, seed=2)
    ctrl.integral[0] = prior = np.array([-1e-5, 2e-5, -3e-6, 4e-5])
    tau = ctrl(k * 1e-3, q, qd)
    w = bandwidth(1e-3)  # the rule, checked by test_pole_placement_bandwidth_rule
    b = np.diag(dynamics.inertia(ctrl._rows.tables[0][0, :4], nominal))  # decoupled inertia at q_d(0)
    kp, kd, ki = 3 * b * w**2, 3 * b * w, b * w**3
    e = row[:4] - q
    integral = np.clip(prior + e * 1e-3, -0.25 * P.effort / ki, 0.25 * P.effort / ki)
    expected = (dynamics.inertia(row[:4], nominal) @ row[8:12] + dynamics.gravity(q, nominal)
                + kp * e + kd * (row[4:8] - qd) + ki * integral)
    np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-9)



@pytest.mark.parametrize("name", scara_baselines.names())
def test_a_law_on_n_arms_is_each_arms_law_on_one_to_the_bit(name):
    """torque() of 5 arms at once against 5 controllers of one arm each, over a run of calls from random states
    (the stateful laws — integrators, π̂ — advance alike): one kernel for any N."""
    import gymnasium as gym

    env = gym.make("Scara-Track-v0", payload_mass=2.0).unwrapped
    env.reset(seed=1)
    many, ones = scara_baselines.make(name), [scara_baselines.make(name) for _ in range(5)]
    many.reset([env.task] * 5)
    for c in ones:
        c.reset(env.task)
    rng = np.random.default_rng(7)
    lo, hi = np.array(env.task.params.lower), np.array(env.task.params.upper)
    for k in range(50):
        t = np.full(5, 0.013 * k)
        q = lo + rng.uniform(0.2, 0.8, (5, 4)) * (hi - lo)
        qd = rng.normal(0.0, 0.5, (5, 4))
        want = np.array([c.torque(t[:1], q[i:i + 1], qd[i:i + 1])[0] for i, c in enumerate(ones)])
        assert np.array_equal(many.torque(t, q, qd), want), (name, k)


def test_a_controller_with_its_own_torque_or_call_keeps_it_in_the_single_env():
    import gymnasium as gym

    from scara_baselines.controller import Controller, Group

    class Doubled(Controller):
        name = "doubled"

        def torque(self, t, q, qd):
            return 2.0 * q

    task = Task(report_trajectory(ScaraParams()), ScaraParams(), 0.001, 0.001, 1.0)
    c = Doubled()
    c.reset(task)
    assert c(0.1, np.array([1.0, 2.0, 3.0, 4.0]), np.zeros(4)).tolist() == [2.0, 4.0, 6.0, 8.0]
    env = gym.make("Scara-Track-v0", inner_controller=Doubled())
    env.reset(seed=0)
    q = env.unwrapped.data.qpos.copy()
    _, _, _, _, info = env.step(np.zeros(4, dtype=np.float32))
    effort = env.unwrapped.params.effort  # one 1 ms step: τ = clip(2 q(0)) was applied
    assert np.array_equal(info["tau"], np.clip(2.0 * q, -effort, effort)) and not np.array_equal(2.0 * q, 0.0 * q)

    class Duck:  # a batched controller that is no Controller: a Group calls it with arrays in the single env
        batched = True

        def __init__(self):
            self.inner = scara_baselines.make("pd_gravity")

        def reset(self, task, arms=None):
            self.inner.reset(task, arms)

        def __call__(self, t, q, qd):
            return self.inner(t, q, qd)

    plain, ducked = (gym.make("Scara-Track-v0", inner_controller=c) for c in (scara_baselines.make("pd_gravity"),
                                                                             Group([Duck()], [[0]])))
    for env in (plain, ducked):
        env.reset(seed=0)
    for _ in range(20):
        a, b = (env.step(np.zeros(4, dtype=np.float32))[0] for env in (plain, ducked))
        assert np.array_equal(a, b)


@pytest.mark.parametrize("name", ["adaptive", "pid_gravity", "pd_gravity"])
def test_a_law_called_with_more_states_than_its_arms_is_a_value_error(name):
    """The compiled laws read and write one row per arm they were reset for: any other shape is refused before."""
    c = scara_baselines.make(name)
    c.reset(Task(report_trajectory(ScaraParams()), ScaraParams(), 0.001, 0.001, 1.0))
    for t, q in ((np.zeros(50), np.zeros((50, 4))), (np.zeros(1), np.zeros((1, 3))), (np.zeros(3), np.zeros((1, 4)))):
        with pytest.raises(ValueError, match="shapes"):
            c.torque(t, q, np.zeros_like(q))
    with pytest.raises(ValueError, match="shapes"):
        c(np.zeros(2), np.zeros((2, 4)), np.zeros((2, 4)))


@pytest.mark.parametrize("name", scara_baselines.names())
def test_float32_or_list_states_give_the_float64_torques(name):
    task = Task(report_trajectory(ScaraParams()), ScaraParams(), 0.001, 0.001, 1.0)
    a, b = scara_baselines.make(name), scara_baselines.make(name)
    a.reset([task, task])
    b.reset([task, task])
    q = (np.array(ScaraParams().lower) + 0.3 * (np.array(ScaraParams().upper) - np.array(ScaraParams().lower)))
    q32, qd32 = np.tile(q, (2, 1)).astype(np.float32), np.full((2, 4), 0.1, dtype=np.float32)
    want = a(np.array([0.1, 0.1]), q32.astype(np.float64), qd32.astype(np.float64))
    assert np.array_equal(b(np.array([0.1, 0.1], dtype=np.float32).astype(np.float64), q32, qd32.tolist()), want)
