"""The drives through the env (issue 26, "Must show"): each effect alone, stepped by ``env.step``, against closed forms
and MuJoCo's own arrays (never the drive code's numbers); delays and encoders bit for bit; bad input at
``gym.make``; determinism and pickling. tests/test_drive.py checks the MuJoCo model alone (through mj_step)."""

import math
import os
import pickle
import re

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import scara_gym  # noqa: E402, F401
from scara_gym import drive as drives  # noqa: E402
from scara_gym import dynamics  # noqa: E402
from scara_gym.drive import INDUSTRIAL, WORN, Drive, DriveRange  # noqa: E402
from scara_gym.env import ScaraTrackEnv  # noqa: E402
from scara_gym.mjcf import PHYSICS_DT, load_model  # noqa: E402
from scara_gym.params import JOINT_NAMES, ScaraParams  # noqa: E402
from scara_gym.tracking import DRIVE_INFO_KEYS, INFO_KEYS, OBSERVATION_SLICES  # noqa: E402

ENV_ID = "Scara-Track-v0"
P = ScaraParams()  # the env's robot (the report's 3 kg payload)
#: termination bounds far away: the report path's reference moves on while these tests hold the arm or spin a joint
FREE = {"max_position_error": 10.0, "max_orientation_error": 100.0}
HOLD = 1000.0  #: a static friction [N m, N] that holds a joint against every load of these tests (τ_max ≤ 300)
EFFORT = P.effort


def make(drive, **kwargs):
    """``gym.make`` of the env with ``drive`` on the report path (1 ms control), the far termination bounds."""
    return gym.make(ENV_ID, drive=drive, **{**FREE, **kwargs})


def action(tau) -> np.ndarray:
    """The action of the joint torques ``tau`` (4,) [N m, N m, N, N m]: τ/τ_max as float32."""
    return (np.asarray(tau, dtype=np.float64) / EFFORT).astype(np.float32)


def quill_weight() -> float:
    """The quill's gravity load g(q)[2] [N] (the robot's own, payload included): its hold force."""
    return float(dynamics.gravity(np.zeros(4), P)[2])


def rigid_link_inertia(joint: int, q: np.ndarray, params: ScaraParams = P,
                       model: mujoco.MjModel | None = None) -> tuple[float, float]:
    """(J_l, J_m) of ``joint`` at pose ``q`` from MuJoCo's mass matrix of the rigid model of ``params`` (``model``
    if given; no drive code): J_l = 1/[(M − J_m e eᵀ)⁻¹]_jj, the link side with every other joint free; J_m =
    k_r² I_m (``ScaraParams.armature``)."""
    model = load_model(params) if model is None else model
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    m = np.zeros((4, 4))
    mujoco.mj_fullM(model, data, m)
    j_m = float(params.armature[joint])
    m[joint, joint] -= j_m
    return 1.0 / float(np.linalg.inv(m)[joint, joint]), j_m


def crossing_frequency(x: np.ndarray) -> float:
    """The frequency [Hz] of an oscillation sampled every 1 ms, from its linearly interpolated zero crossings."""
    s = np.flatnonzero(np.sign(x[:-1]) != np.sign(x[1:]))
    t = (s + x[s] / (x[s] - x[s + 1])) * PHYSICS_DT
    return (len(t) - 1) / (2.0 * (t[-1] - t[0]))


def run(env, actions, seed: int = 0):
    """Reset ``env`` with ``seed`` and step it with ``actions`` (K, 4): the K + 1 (obs, reward, info)."""
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, info)]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        assert not term, info["termination"]
        out.append((obs, r, info))
    return out


def wiggle(steps: int, amplitude: float = 0.1) -> np.ndarray:
    """(steps, 4) open-loop actions: sines on θ1, θ2, θ4 and the quill's weight held (a moving, bounded arm)."""
    t = np.arange(steps) * PHYSICS_DT
    a = np.zeros((steps, 4))
    a[:, 0] = amplitude * np.sin(2 * math.pi * 3.0 * t)
    a[:, 1] = amplitude * np.sin(2 * math.pi * 5.0 * t + 1.0)
    a[:, 2] = quill_weight() / EFFORT[2] + 0.02 * np.sin(2 * math.pi * 2.0 * t)
    a[:, 3] = amplitude * np.sin(2 * math.pi * 7.0 * t + 2.0)
    return a.astype(np.float32)


def pd_action(obs: np.ndarray) -> np.ndarray:
    """A joint PD on the observed (measured) state and its reference, with the quill's weight held."""
    s = OBSERVATION_SLICES
    kp, kd = np.array([900.0, 400.0, 2e4, 30.0]), np.array([60.0, 20.0, 2000.0, 1.0])
    tau = kp * (obs[s["q_ref"]] - obs[s["q"]]) + kd * (obs[s["qd_ref"]] - obs[s["qd"]])
    tau[2] += quill_weight()
    return action(np.clip(tau, -EFFORT, EFFORT))


# ---- friction ----

#: θ4's friction under test [N m] (F_c, F_s); the other joints held by HOLD
WRIST_COULOMB, WRIST_STATIC = 1.0, 1.5
WRIST_FRICTION = Drive(coulomb=(HOLD, HOLD, HOLD, WRIST_COULOMB), static=(HOLD, HOLD, HOLD, WRIST_STATIC))


def test_the_wrist_breaks_away_at_the_static_level():
    """A torque on θ4 ramped at 0.05 N m/s from 0.8 F_s: the joint sticks (up to 0.99 F_s it creeps by less than
    v_s/50, the friction constraint's softness) until the torque reaches F_s, then breaks away (|q̇| > v_s/2 within a
    few ms). θ4 is the joint whose torque reacts on link 2 (through the quill): θ1, θ2 and d3 are held by a static
    friction of 1000 (N m, N) in the same drive, so that the wrist turns against its own inertia alone and the quill
    keeps its height without a force (its weight ≈ 59 N)."""
    env = make(WRIST_FRICTION)
    env.reset(seed=0)
    v_s, rate = WRIST_FRICTION.stribeck_velocity[3], 0.05  # [rad/s], [N m/s]
    breakaway, creep = None, 0.0
    for k in range(int(0.4 * WRIST_STATIC / rate / PHYSICS_DT)):
        tau = 0.8 * WRIST_STATIC + rate * k * PHYSICS_DT
        *_, info = env.step(action([0.0, 0.0, 0.0, tau]))
        if abs(info["qd_true"][3]) > v_s / 2:
            breakaway = info["tau"][3]
            break
        if tau < 0.99 * WRIST_STATIC:
            creep = max(creep, abs(info["qd_true"][3]))
    assert breakaway is not None, "the wrist never broke away"
    assert creep < v_s / 50
    print(f"breakaway {breakaway:.4f} vs F_s {WRIST_STATIC} N m, creep {creep:.2e} rad/s")
    assert breakaway == pytest.approx(WRIST_STATIC, rel=0.02)


@pytest.mark.parametrize("tau", [1.6, 2.0])
def test_the_wrist_slides_at_the_coulomb_level(tau):
    """A constant torque above F_s on θ4 (the others held as above): at the steady velocity, τ − F_v q̇ = F_c with
    F_v = k_r²F_m (``ScaraParams().viscous``); 1 s is 16 time constants J/F_v of the wrist."""
    env = make(WRIST_FRICTION)
    env.reset(seed=0)
    velocities = []
    for _ in range(1000):
        *_, info = env.step(action([0.0, 0.0, 0.0, tau]))
        velocities.append(info["qd_true"][3])
    qd = velocities[-1]
    assert abs(velocities[-1] - velocities[-50]) < 1e-6 * abs(qd)  # steady
    sliding = info["tau"][3] - P.viscous[3] * qd
    print(f"sliding {sliding:.6f} vs F_c {WRIST_COULOMB} N m at {qd:.3f} rad/s")
    assert sliding == pytest.approx(WRIST_COULOMB, rel=0.02)


# ---- the elastic joints ----

@pytest.mark.parametrize(("joint", "k"), [(0, 2.5e4), (1, 5.7e3)])
def test_the_two_mass_mode_of_a_free_response_has_the_closed_form_frequency(joint, k):
    """A torque doublet (+τ then −τ, 1 ms each: a short pulse of zero net impulse, so the arm stays at its pose) on
    the motor of an elastic joint, then zero torque; the deflection φ = q_true − q (link minus the exact, undelayed
    motor reading) rings at √(K(1/J_l + 1/J_m))/2π, J_l from MuJoCo's mass matrix of the rigid model at the start
    pose with every other joint free, J_m = k_r²I_m. No damping anywhere (ζ = 0, viscous friction off), no
    hardening; the quill is held by friction (d3 is decoupled from the horizontal joints)."""
    stiffness = (k, 0.0) if joint == 0 else (0.0, k)
    drive = Drive(stiffness=stiffness, coulomb=(0.0, 0.0, HOLD, 0.0), viscous_scale=(0.0, 0.0, 0.0, 0.0))
    env = make(drive)
    _, info = env.reset(seed=0)
    j_l, j_m = rigid_link_inertia(joint, info["q_true"])
    pulse = np.zeros(4)
    pulse[joint] = 0.2 * EFFORT[joint]
    phi = []
    for n in range(1002):
        *_, info = env.step(action(pulse if n == 0 else -pulse if n == 1 else np.zeros(4)))
        phi.append(info["q_true"][joint] - info["q"][joint])
    phi = np.array(phi[2:])
    expected = math.sqrt(k * (1.0 / j_l + 1.0 / j_m)) / (2.0 * math.pi)
    measured = crossing_frequency(phi)
    print(f"{JOINT_NAMES[joint]}: mode {measured:.3f} vs {expected:.3f} Hz (J_l {j_l:.4f}, J_m {j_m:.4f} kg m²)")
    assert np.abs(phi).max() > 1e-5 and len(np.flatnonzero(np.diff(np.sign(phi)))) > 50
    assert measured == pytest.approx(expected, rel=0.02)


@pytest.mark.parametrize(("joint", "tau", "k1", "c"), [(1, 30.0, 5.7e3, 6.8e7), (1, 10.0, 5.7e3, 0.0),
                                                       (0, 60.0, 2.5e4, 2.4e9)])
def test_a_held_torque_deflects_the_link_by_the_secant_of_the_hardening_curve(joint, tau, k1, c):
    """The motor of an elastic joint holds τ, balanced by a tool force (``force_pulse`` over the whole run)
    perpendicular to the lever from the joint's axis to the wrist, of moment −τ about it (from MuJoCo's positions
    at the start pose); the other joints are held by static friction (they carry the force's other moments and
    the motor's reaction). With ζ = 0.5 the mode settles within 0.1 s; after 1.5 s the deflection is the real root
    of K1 φ + c φ³ = τ (np.roots), i.e. τ/|φ| = the secant K1 + c φ²."""
    zeros = (0.0, 0.0)
    pick = (lambda v: (v, 0.0)) if joint == 0 else (lambda v: (0.0, v))
    held = tuple(0.0 if j == joint else HOLD for j in range(4))
    drive = Drive(stiffness=pick(k1), hardening=pick(c) if c else zeros, elastic_damping_ratio=pick(0.5),
                  coulomb=held)
    probe = gym.make(ENV_ID)
    _, info = probe.reset(seed=0)
    model = load_model(P)
    data = mujoco.MjData(model)
    data.qpos[:] = info["q_true"]
    mujoco.mj_forward(model, data)
    lever = data.xipos[model.body("wrist").id] - data.xanchor[model.joint(JOINT_NAMES[joint]).id]
    lever[2] = 0.0
    along = lever / np.linalg.norm(lever)
    force = -tau / np.linalg.norm(lever) * np.cross([0.0, 0.0, 1.0], along)  # moment −τ about +z
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jacBodyCom(model, data, jacp, None, model.body("wrist").id)
    assert (jacp.T @ force)[joint] == pytest.approx(-tau, rel=1e-12)  # MuJoCo's generalised force of the push
    env = make(drive, force_pulse=(0.0, 10.0, tuple(force.tolist())))
    env.reset(seed=0)
    torque = np.zeros(4)
    torque[joint] = tau
    deflection = []
    for _ in range(1500):
        *_, info = env.step(action(torque))
        deflection.append(info["q_true"][joint] - info["q"][joint])
    phi = -deflection[-1]  # the motor leads the link
    roots = np.roots([c, 0.0, k1, -tau]) if c else np.array([tau / k1])
    expected = float(roots[np.abs(roots.imag) < 1e-12].real.max())
    applied = info["tau"][joint]
    print(f"{JOINT_NAMES[joint]} under {applied:.4f} N m: φ {phi:.6e} vs {expected:.6e} rad, secant "
          f"{applied / phi:.1f} vs {k1 + c * expected ** 2:.1f} N m/rad")
    assert abs(deflection[-1] - deflection[-200]) < 1e-4 * phi  # settled
    assert phi == pytest.approx(expected, rel=0.02)
    assert applied / phi == pytest.approx(k1 + c * expected ** 2, rel=0.02)


# ---- torque generation ----

@pytest.mark.parametrize("lag", [2e-4, 1e-3, 2e-3])
def test_the_current_loops_step_response_has_the_lags_time_constant(lag):
    """A torque step through ``env.step`` (1 ms control); MuJoCo's ``actuator_force`` after the n-th step is
    u (1 − exp(−n dt/τ_i)) (actearly: the n-th step applies the filter's state after it): τ_i fitted from the log
    of 1 − f/u over the steps where it is above rounding, and the first step's force exactly (no extra delay)."""
    env = make(Drive(current_lag=(lag, lag, lag, lag)))
    env.reset(seed=0)
    u = np.array([20.0, -10.0, 150.0, 2.0])
    a = action(u)
    force = []
    for _ in range(10):
        *_, info = env.step(a)
        force.append(env.unwrapped.data.actuator_force.copy())
    commanded = info["tau"]
    assert commanded == pytest.approx(u, rel=1e-6)
    force = np.array(force)
    # no step of delay beyond the filter's own: the first step already applies u (1 − exp(−dt/τ_i))
    assert force[0] == pytest.approx(commanded * (1.0 - math.exp(-PHYSICS_DT / lag)), rel=1e-9)
    t = (np.arange(len(force)) + 1) * PHYSICS_DT
    for j in range(4):
        rest = 1.0 - force[:, j] / commanded[j]
        keep = rest > 1e-9
        assert keep.sum() >= 2
        fitted = -1.0 / np.polyfit(t[keep], np.log(rest[keep]), 1)[0]
        print(f"{JOINT_NAMES[j]}: τ_i {fitted:.6e} vs {lag:.1e} s")
        assert fitted == pytest.approx(lag, rel=0.02)


def motor_dofs(model: mujoco.MjModel) -> list[int]:
    """The dof addresses of the joints named θ1, θ2, d3, θ4 (the motor hinges), by MuJoCo's names."""
    return [int(model.jnt_dofadr[model.joint(name).id]) for name in JOINT_NAMES]


def test_the_drive_gain_error_scales_the_applied_torque():
    """With ε per joint, MuJoCo's actuator_force and qfrc_actuator (at the motor dofs) are (1 + ε)·info["tau"]
    after every step; on an elastic drive too (the actuator drives the motor hinge)."""
    eps = np.array([0.05, -0.03, 0.02, -0.04])
    for stiffness in ((0.0, 0.0), (2.5e4, 5.7e3)):
        env = make(Drive(gain_error=tuple(eps.tolist()), stiffness=stiffness))
        env.reset(seed=0)
        dofs = motor_dofs(env.unwrapped.model)
        for a in wiggle(20, 0.3):
            *_, info = env.step(a)
            data = env.unwrapped.data
            applied = (1.0 + eps) * info["tau"]
            assert data.actuator_force == pytest.approx(applied, rel=1e-12)
            assert data.qfrc_actuator[dofs] == pytest.approx(applied, rel=1e-12)
        assert np.abs(info["tau"]).min() > 0.5
        assert info["drive_gain_error"].tolist() == eps.tolist()


def test_a_drawn_gain_error_is_the_one_applied():
    """With ``gain_error_range``, info["drive_gain_error"] (ε + U(range), per joint and episode) is what MuJoCo
    applies: actuator_force = (1 + info["drive_gain_error"])·info["tau"]; a new episode draws anew."""
    eps, (low, high) = 0.01, (-0.02, 0.02)
    env = make(Drive(gain_error=(eps, 0.0, 0.0, 0.0), gain_error_range=(low, high)))
    drawn = []
    for seed in (0, 1):
        _, info = env.reset(seed=seed)
        error = info["drive_gain_error"]
        assert error.shape == (4,) and np.all(error != np.array([eps, 0.0, 0.0, 0.0]))
        assert np.all(np.array([eps, 0, 0, 0]) + low <= error) and np.all(error <= np.array([eps, 0, 0, 0]) + high)
        for a in wiggle(10, 0.3):
            *_, info = env.step(a)
            assert info["drive_gain_error"].tolist() == error.tolist()
            assert env.unwrapped.data.actuator_force == pytest.approx((1.0 + error) * info["tau"], rel=1e-12)
        drawn.append(error)
    assert not np.array_equal(drawn[0], drawn[1])


# ---- delays ----

#: a drive whose effects do not touch the measurement: friction only (so that the reference run is a drive too)
BASE = Drive(coulomb=(1.0, 0.5, 3.0, 0.1))
STEPS = 200


@pytest.mark.parametrize("d", [1, 2, 5])
def test_an_observation_delay_of_d_steps_is_d_steps_exactly(d):
    """observation_delay = d: info["q"], info["qd"] (and the observation's q) at step k are, bit for bit, the
    reading of step k − d of the same drive without the delay and the same actions (the reset's reading for
    k < d); the simulated robot (q_true) is the same to the bit."""
    actions = wiggle(STEPS)
    late = run(make(BASE.replace(observation_delay=d)), actions)
    now = run(make(BASE), actions)
    for k, ((obs, _, info), (_, _, ref)) in enumerate(zip(late, now, strict=True)):
        seen = now[max(k - d, 0)][2]
        np.testing.assert_array_equal(info["q"], seen["q"], err_msg=f"q at step {k}")
        np.testing.assert_array_equal(info["qd"], seen["qd"], err_msg=f"qd at step {k}")
        np.testing.assert_array_equal(obs[OBSERVATION_SLICES["q"]], seen["q"].astype(np.float32))
        np.testing.assert_array_equal(info["q_true"], ref["q_true"], err_msg=f"q_true at step {k}")
    assert not np.array_equal(late[STEPS][2]["q"], late[STEPS][2]["q_true"])  # it is late


def shifted(actions: np.ndarray, d: int) -> np.ndarray:
    """``actions`` delayed by d steps, the first held for the first d (the torque_delay FIFO's start)."""
    return np.concatenate([np.repeat(actions[:1], d, axis=0), actions[:len(actions) - d]]) if d else actions


def assert_same_robot(a, b, what: str) -> None:
    """Two runs' true states, applied torques, observations and tracking rewards, bit for bit, step by step (not
    the effort term: it is the agent's action's, which differs)."""
    for k, ((o1, _, i1), (o2, _, i2)) in enumerate(zip(a, b, strict=True)):
        for key in ("q_true", "qd_true", "tau", "q", "qd", "error"):
            np.testing.assert_array_equal(i1[key], i2[key], err_msg=f"{what}: {key} at step {k}")
        np.testing.assert_array_equal(o1, o2, err_msg=f"{what}: obs at step {k}")
        for key in ("reward_position", "reward_orientation"):
            assert i1[key] == i2[key], (what, k, key)


@pytest.mark.parametrize("d", [1, 3])
def test_an_action_delay_of_d_steps_is_the_undelayed_robot_with_shifted_commands(d):
    """action_delay = d: the states, applied torques and observations of an undelayed env commanded with the
    actions shifted by d steps (the first held for the first d: torque_delay's semantics), to the bit."""
    actions = wiggle(STEPS)
    late = run(make(BASE.replace(action_delay=d)), actions)
    assert_same_robot(late, run(make(BASE), shifted(actions, d)), f"action_delay {d}")
    assert not np.array_equal(late[10][2]["tau"], action_torque(actions[9]))  # the command of step 10 is not applied


def action_torque(a: np.ndarray) -> np.ndarray:
    return a.astype(np.float64) * EFFORT


def test_the_action_delay_adds_to_the_torque_delay():
    """action_delay = 1 step with torque_delay = 2 ms is a delay of 3 steps: the undelayed env with the commands
    shifted by 3, and the env of torque_delay = 3 ms alone, to the bit."""
    actions = wiggle(STEPS)
    both = run(make(BASE.replace(action_delay=1), torque_delay=0.002), actions)
    assert_same_robot(both, run(make(BASE), shifted(actions, 3)), "shifted by 3")
    assert_same_robot(both, run(make(BASE, torque_delay=0.003), actions), "torque_delay 3 ms")


# ---- encoders ----

@pytest.mark.parametrize("bits", [13, 20])
def test_the_measured_position_is_a_whole_number_of_encoder_counts(bits):
    """encoder_bits on a rigid drive, no delay: every info["q"][j] is a whole multiple of Δ_j = 2π/(2^bits k_r)
    (k_r = ``ScaraParams().gear_ratios``), within Δ_j/2 of q_true; the smallest step between the readings θ1
    takes is Δ_1 (for 13 bits 2π/(8192·50))."""
    quantum = np.array([2.0 * math.pi / (2.0 ** bits * k) for k in P.gear_ratios])
    out = run(make(Drive(encoder_bits=(bits,) * 4)), wiggle(400))
    q = np.array([info["q"] for *_, info in out])
    q_true = np.array([info["q_true"] for *_, info in out])
    counts = q / quantum
    assert np.abs(counts - np.rint(counts)).max() < 1e-6
    assert np.all(np.abs(q - q_true) <= 0.5 * quantum * (1.0 + 1e-9))
    assert np.abs(q - q_true).max() > 0.0
    steps = np.diff(np.unique(q[:, 0]))
    print(f"θ1 quantum {steps.min():.6e} vs {quantum[0]:.6e} rad")
    assert steps.min() == pytest.approx(quantum[0], rel=1e-9)
    if bits == 13:
        assert steps.min() == pytest.approx(2.0 * math.pi / (8192 * 50), rel=1e-9)


def test_the_measured_position_is_quantised_at_the_motor_under_a_preset():
    """Under ``industrial`` (elastic θ1, θ2, 1-step observation delay, 20-bit encoders) every reading is a whole
    number of counts of the motor encoder at the link, within Δ/2 of the motor hinges' MuJoCo qpos one step before
    (by joint name), and not of the link side: the elastic joints' deflections are many quanta."""
    quantum = np.array([2.0 * math.pi / (2.0 ** 20 * k) for k in P.gear_ratios])
    env = make("industrial")
    obs, info = env.reset(seed=0)
    model = env.unwrapped.model
    motor = [int(model.jnt_qposadr[model.joint(name).id]) for name in JOINT_NAMES]
    before = env.unwrapped.data.qpos[motor].copy()
    deflection = 0.0
    for _ in range(300):
        obs, _, term, _, info = env.step(pd_action(obs))
        assert not term
        counts = info["q"] / quantum
        assert np.abs(counts - np.rint(counts)).max() < 1e-6
        assert np.all(np.abs(info["q"] - before) <= 0.5 * quantum * (1.0 + 1e-9))
        before = env.unwrapped.data.qpos[motor].copy()
        deflection = max(deflection, float(np.abs(info["q_true"][:2] - before[:2]).min()))
    assert deflection > 100 * quantum[:2].max()


# ---- bad input ----

class PlantBuilt(AssertionError):
    pass


@pytest.fixture
def no_plant(monkeypatch):
    """The env must refuse its kwargs before it builds its MuJoCo plant (nothing runs)."""
    def refuse(*args, **kwargs):
        raise PlantBuilt("the plant was built before the drive was refused")

    monkeypatch.setattr(scara_gym.env, "Plant", refuse)


BAD = {
    "unknown preset": ({"drive": "brand-new"}, r"drive must be a Drive.*'brand-new'"),
    "unknown preset in a range": ({"drive_range": ("industrial", "brand-new")}, r"drive must be a Drive"),
    "drive and drive_range": ({"drive": "industrial", "drive_range": ("industrial", "worn")},
                              r"give drive or drive_range"),
    "negative coulomb": ({"drive": lambda: Drive(coulomb=(-1.0, 0.0, 0.0, 0.0))}, r"Drive\.coulomb"),
    "negative static": ({"drive": lambda: Drive(static=(0.0, -0.5, 0.0, 0.0))}, r"Drive\.static"),
    "negative stiffness": ({"drive": lambda: INDUSTRIAL.replace(stiffness=(-2.5e4, 5.7e3))}, r"Drive\.stiffness"),
    "negative hardening": ({"drive": lambda: INDUSTRIAL.replace(hardening=(2.4e9, -1.0))}, r"Drive\.hardening"),
    "too stiff": ({"drive": Drive(stiffness=(1e8, 0.0))}, r"Drive\.stiffness.*largest stiffness"),
    "too stiff in a range": ({"drive_range": (INDUSTRIAL, INDUSTRIAL.replace(stiffness=(2.5e4, 1e8)))},
                             r"Drive\.stiffness.*largest stiffness"),
    "fractional observation delay": ({"drive": lambda: Drive(observation_delay=1.5)}, r"Drive\.observation_delay"),
    "float observation delay": ({"drive": lambda: Drive(observation_delay=2.0)}, r"Drive\.observation_delay"),
    "fractional action delay": ({"drive": lambda: Drive(action_delay=0.5)}, r"Drive\.action_delay"),
    "7 encoder bits": ({"drive": lambda: Drive(encoder_bits=(7, 20, 20, 20))}, r"Drive\.encoder_bits"),
    "33 encoder bits": ({"drive": lambda: Drive(encoder_bits=(20, 20, 20, 33))}, r"Drive\.encoder_bits"),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_drives_are_refused_at_make_naming_the_field(case, no_plant):
    """Each a ValueError naming the field, raised by ``gym.make`` (or by building its ``Drive`` argument) before
    the env builds anything (its plant is replaced by one that fails the test)."""
    kwargs, match = BAD[case]
    with pytest.raises(ValueError, match=match):
        gym.make(ENV_ID, **{k: v() if callable(v) else v for k, v in kwargs.items()})
    with pytest.raises(ValueError, match=match):
        gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                     **{k: v() if callable(v) else v for k, v in kwargs.items()})


@pytest.mark.parametrize("joint", [0, 1])
def test_a_stiffness_too_high_for_the_step_is_refused_with_the_largest_that_can_be(joint):
    """The message's largest stiffness is (2/dt)²/(1/J_l + 1/J_m) with J_l the smallest link inertia over θ2's
    range without payload (the lightest arm an episode may have), from MuJoCo's mass matrix of the rigid model."""
    stiffness = (1e8, 0.0) if joint == 0 else (0.0, 1e8)
    with pytest.raises(ValueError, match=r"Drive\.stiffness") as exc:
        gym.make(ENV_ID, drive=Drive(stiffness=stiffness))
    match = re.search(r"largest stiffness that can be simulated is ([0-9.e+]+)", str(exc.value))
    assert match, str(exc.value)
    light = P.with_payload(0.0)
    grid = np.linspace(P.joint_lower[1], P.joint_upper[1], 1441)
    model = load_model(light)
    j_l, j_m = min(rigid_link_inertia(joint, np.array([0.0, t2, 0.6, 0.0]), light, model) for t2 in grid)
    expected = (2.0 / PHYSICS_DT) ** 2 / (1.0 / j_l + 1.0 / j_m)
    print(f"{JOINT_NAMES[joint]}: largest {float(match.group(1)):.4g} vs {expected:.4g} N m/rad")
    assert float(match.group(1)) == pytest.approx(expected, rel=1e-3)
    just = (0.9 * expected, 0.0) if joint == 0 else (0.0, 0.9 * expected)
    gym.make(ENV_ID, drive=Drive(stiffness=just)).reset(seed=0)  # below it: accepted


# ---- determinism and pickling ----

def drive_run(env, seed: int | None, steps: int = 100):
    """Reset with ``seed`` and run the PD: every (obs, reward, info)."""
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, info)]
    for _ in range(steps):
        obs, r, term, _, info = env.step(pd_action(obs))
        assert not term, info["termination"]
        out.append((obs, r, info))
    return out


def assert_same_run(a, b) -> None:
    """Two runs' observations, rewards and infos, bit for bit."""
    for k, ((o1, r1, i1), (o2, r2, i2)) in enumerate(zip(a, b, strict=True)):
        np.testing.assert_array_equal(o1, o2, err_msg=f"obs at step {k}")
        assert r1 == r2, k
        for key in [key for key, _ in INFO_KEYS] + list(DRIVE_INFO_KEYS):
            if isinstance(i1[key], np.ndarray):
                np.testing.assert_array_equal(i1[key], i2[key], err_msg=f"{key} at step {k}")
            else:
                assert i1[key] == i2[key], (k, key)


RANGE = DriveRange(INDUSTRIAL.replace(coulomb=(1.5, 0.8, 5.0, 0.15), static=(2.0, 1.0, 6.5, 0.2),
                                      stiffness=(2.0e4, 5.0e3), encoder_bits=(16, 16, 16, 16), observation_delay=0),
                   INDUSTRIAL.replace(encoder_bits=(20, 20, 20, 20), observation_delay=3))


@pytest.mark.parametrize("drive", ["worn", "range"])
def test_the_same_seed_draws_the_same_drive_and_gives_the_same_bits(drive):
    kwargs = {"drive_range": RANGE} if drive == "range" else {"drive": drive}
    a, b, c = (gym.make(ENV_ID, **FREE, **kwargs) for _ in range(3))
    first, again, other = drive_run(a, 5), drive_run(b, 5), drive_run(c, 6)
    assert_same_run(first, again)
    assert a.unwrapped.episode.drive.drive == b.unwrapped.episode.drive.drive
    assert first[0][2]["drive_friction"] != other[0][2]["drive_friction"]
    assert not np.array_equal(first[0][2]["drive_gain_error"], other[0][2]["drive_gain_error"])
    if drive == "range":
        assert a.unwrapped.episode.drive.drive != c.unwrapped.episode.drive.drive
    following = drive_run(a, None, 1)  # an unseeded reset goes on drawing
    assert following[0][2]["drive_friction"] != first[0][2]["drive_friction"]


def test_a_pickled_env_under_a_preset_goes_on_with_the_same_bits():
    env = ScaraTrackEnv(drive="industrial", **FREE)
    obs, _ = env.reset(seed=2)
    for _ in range(50):
        obs, *_ = env.step(pd_action(obs))
    clone = pickle.loads(pickle.dumps(env))
    out = []
    for e in (env, clone):
        o, run_ = obs.copy(), []
        for _ in range(100):
            o, r, term, _, info = e.step(pd_action(o))
            assert not term
            run_.append((o, r, info))
        out.append(run_)
    assert_same_run(*out)


def test_worn_is_not_the_ideal_robot():
    """(A guard for the tests above: the presets reach the simulation.)"""
    ideal, worn = drive_run(make(None), 0, 50), drive_run(make(WORN), 0, 50)
    assert not np.array_equal(ideal[-1][2]["q_true"], worn[-1][2]["q_true"])


def test_the_rollout_log_records_the_drawn_drive():
    """A rollout on a drive keeps the episode's drawn friction factor, gain errors and drive (what info reports);
    on the ideal robot it keeps none."""
    import scara_baselines
    from scara_evals.rollout import rollout

    kw = {"window": 0.02, "hold_time": 0.0}
    log = rollout(scara_baselines.make("pd_gravity"), seed=4, drive="industrial", **kw)
    env = gym.make("Scara-Track-v0", drive="industrial", **kw)
    _, info = env.reset(seed=4)
    assert log.drive["friction_factor"] == info["drive_friction"]
    assert log.drive["gain_error"] == info["drive_gain_error"].tolist()
    assert log.drive["drive"]["stiffness"] == INDUSTRIAL.stiffness
    assert rollout(scara_baselines.make("pd_gravity"), **kw).drive is None


@pytest.mark.parametrize("name", sorted(drives.RANGES))
def test_a_named_range_scales_the_industrial_preset_and_every_draw_stays_inside_it(name):
    r = drives.RANGES[name]
    for field, lo, hi in [("coulomb", *r.low.coulomb[:1], *r.high.coulomb[:1]),
                          ("stiffness", r.low.stiffness[0], r.high.stiffness[0])]:
        base = getattr(INDUSTRIAL, field)[0]
        assert lo < base < hi, field  # the preset itself lies inside its range
    env = gym.make(ENV_ID, **FREE, drive_range=name)
    for seed in range(8):
        env.reset(seed=seed)
        d = env.unwrapped.episode.drive.drive
        for f, lo, hi in drives._numeric_pairs(r.low, r.high):
            value = np.asarray(getattr(d, f), dtype=float)
            assert np.all(np.asarray(lo, dtype=float) <= value) and np.all(value <= np.asarray(hi, dtype=float)), f
        assert np.all(np.asarray(d.static) >= np.asarray(d.coulomb))
        assert d.action_delay == INDUSTRIAL.action_delay


def test_around_scales_each_named_field_by_its_factors_and_keeps_the_rest():
    r = drives.around(INDUSTRIAL, {"coulomb": (0.5, 2.0), "stiffness": (0.9, 1.1)}, observation_delay=(1, 2))
    assert r.low.coulomb == tuple(0.5 * c for c in INDUSTRIAL.coulomb)
    assert r.high.static == tuple(2.0 * s for s in INDUSTRIAL.static)
    assert r.high.stiffness == (1.1 * 2.5e4, 1.1 * 5.7e3)
    assert (r.low.observation_delay, r.high.observation_delay) == (1, 2)
    assert r.low.cogging == r.high.cogging == INDUSTRIAL.cogging


def test_an_unknown_range_name_is_refused_naming_drive_range_and_the_ranges():
    with pytest.raises(ValueError, match=r"drive_range must be one of \['industrial_train', 'industrial_wide'\]"):
        ScaraTrackEnv(drive_range="industrial_training")
