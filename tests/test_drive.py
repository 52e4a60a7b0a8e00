"""The drive model: each effect alone, through MuJoCo (mj_step), against closed forms and MuJoCo's own arrays."""

import math
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from scara_gym import drive as dr
from scara_gym.drive import IDEAL, INDUSTRIAL, PRESETS, WORN, Drive, DriveRange
from scara_gym.mjcf import PHYSICS_DT, drive_layout, home_qpos, load_model, to_xml
from scara_gym.params import ScaraParams
from tests.test_mjcf import differing_fields, todays_scene

#: to_xml of main at 3d72f71 (before drives existed): the ideal drive must give these files, byte for byte.
FROZEN = Path(__file__).parent / "data" / "mjcf_3d72f71"
FROZEN_CASES = {"default.xml": (ScaraParams(), "implicitfast"),
                "rk4_no_payload.xml": (ScaraParams().with_payload(0.0), "RK4")}
P = ScaraParams()


def model_for(drive: Drive, params: ScaraParams = P, gravity: bool = False) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The scene with ``drive`` at the home pose, gravity off (every tested axis then carries no load)."""
    model = load_model(params, drive=drive)
    if not gravity:
        model.opt.gravity[:] = 0.0
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    return model, data


# ---- ideal = today's model ----

@pytest.mark.parametrize("name", sorted(FROZEN_CASES))
@pytest.mark.parametrize("drive", [None, "ideal", IDEAL, Drive(static=(0.0, 0.0, 0.0, 0.0))],
                         ids=["none", "name", "IDEAL", "explicit"])
def test_the_ideal_drive_writes_todays_xml_byte_for_byte(name, drive):
    params, integrator = FROZEN_CASES[name]
    assert to_xml(params, integrator, drive=drive) == todays_scene((FROZEN / name).read_text(), params)


@pytest.mark.parametrize("name", sorted(FROZEN_CASES))
def test_the_ideal_drive_compiles_todays_model_in_every_field(name):
    params, integrator = FROZEN_CASES[name]
    today = mujoco.MjModel.from_xml_string(todays_scene((FROZEN / name).read_text(), params))
    assert differing_fields(today, load_model(params, integrator, drive=IDEAL)) == []


def test_the_layout_of_the_ideal_model_is_the_identity():
    layout = drive_layout(load_model())
    assert layout.motor_qpos.tolist() == [0, 1, 2, 3] == layout.motor_dof.tolist()
    assert layout.elastic.size == layout.flex_qpos.size == 0


# ---- validation ----

BAD_FIELDS = [
    ("coulomb", {"coulomb": (-1.0, 0.0, 0.0, 0.0)}), ("static", {"coulomb": (2.0, 0, 0, 0), "static": (1.0, 0, 0, 0)}),
    ("static", {"static": (-0.1, 0.0, 0.0, 0.0)}), ("stribeck_velocity", {"stribeck_velocity": (0.0, 1, 1, 1)}),
    ("viscous_scale", {"viscous_scale": (1.0, -1.0, 1.0, 1.0)}), ("friction_drift", {"friction_drift": (1.2, 1.1)}),
    ("friction_drift", {"friction_drift": (0.0, 1.0)}), ("stiffness", {"stiffness": (-1.0, 0.0)}),
    ("hardening", {"stiffness": (1e4, 0.0), "hardening": (-1.0, 0.0)}),
    ("stiffness", {"stiffness": (0.0, 5.7e3), "hardening": (1e9, 0.0)}),
    ("elastic_damping_ratio", {"stiffness": (1e4, 0.0), "elastic_damping_ratio": (-0.1, 0.0)}),
    ("current_lag", {"current_lag": (0.0, -1e-3, 0.0, 0.0)}), ("gain_error", {"gain_error": (-1.0, 0, 0, 0)}),
    ("gain_error", {"gain_error": (-0.99, 0, 0, 0), "gain_error_range": (-0.02, 0.0)}),
    ("gain_error_range", {"gain_error_range": (0.02, -0.02)}), ("cogging", {"cogging": (-0.1, 0, 0, 0)}),
    ("cogging_periods", {"cogging_periods": (36.5, 36, 36, 36)}),
    ("cogging_periods", {"cogging_periods": (0, 1, 1, 1)}),
    ("encoder_bits", {"encoder_bits": (7, 20, 20, 20)}), ("encoder_bits", {"encoder_bits": (20, 33, 20, 20)}),
    ("encoder_bits", {"encoder_bits": (20.0, 20, 20, 20)}), ("encoder_bits", {"encoder_bits": 20}),
    ("velocity_filter_hz", {"velocity_filter_hz": 0.0}), ("velocity_filter_hz", {"velocity_filter_hz": math.inf}),
    ("observation_delay", {"observation_delay": 1.5}), ("observation_delay", {"observation_delay": -1}),
    ("observation_delay", {"observation_delay": 1.0}), ("action_delay", {"action_delay": True}),
    ("action_delay", {"action_delay": -2}), ("lost_motion", {"lost_motion": (2.9e-4, 0.0)}),
    ("coulomb", {"coulomb": (1.0, 1.0, 1.0)}), ("coulomb", {"coulomb": (math.nan, 0, 0, 0)}),
]


@pytest.mark.parametrize(("field", "changes"), BAD_FIELDS, ids=[f"{f}-{i}" for i, (f, _) in enumerate(BAD_FIELDS)])
def test_a_bad_field_is_refused_naming_it(field, changes):
    with pytest.raises(ValueError, match=rf"Drive\.{field}\b"):
        Drive(**changes)
    with pytest.raises(ValueError, match=rf"Drive\.{field}\b"):
        INDUSTRIAL.replace(**changes)


def test_unknown_preset_names_are_refused_listing_the_presets():
    with pytest.raises(ValueError, match=r"\['ideal', 'industrial', 'worn'\].*'Industrial'"):
        dr.resolve("Industrial")
    with pytest.raises(ValueError, match="industrial"):
        load_model(drive="factory")
    assert dr.resolve("worn") is WORN and dr.resolve(None) is IDEAL and dr.resolve(INDUSTRIAL) is INDUSTRIAL


def test_the_presets_are_valid_for_the_default_robot_and_build():
    assert list(PRESETS) == ["ideal", "industrial", "worn"] and IDEAL == Drive() and IDEAL.is_ideal
    for d in PRESETS.values():
        dr.check_for(d, P)
        dr.check_for(d, P.with_payload(0.0))
        model = load_model(P, drive=d)
        assert model.nq == model.nv == 4 + len(d.elastic)
        assert model.actuator_ctrlrange.tolist() == [[-e, e] for e in P.effort_limits]


def test_the_docs_show_the_presets_table_the_code_prints():
    text = (Path(__file__).resolve().parents[1] / "docs" / "model.md").read_text()
    block = re.search(r"<!-- drive-presets -->\n(.*?)<!-- /drive-presets -->", text, re.S)
    assert block is not None and block.group(1) == dr.preset_table()


# ---- friction: breakaway at F_s, sliding at F_c (θ4: a gravity-free axis of small inertia) ----

# the drive's scalar formulas over arrays (the plant's kernels loop them over arms and joints)
stribeck, cogging = np.vectorize(dr.stribeck_of), np.vectorize(dr.cogging_of)
quantise, filtered = np.vectorize(dr.quantise_of), np.vectorize(dr.filtered_velocity_of)

FRICTION = Drive(coulomb=(0.0, 0.0, 0.0, 0.2), static=(0.0, 0.0, 0.0, 0.26))


def run_friction(drive: Drive, joint: int, torque, steps: int) -> np.ndarray:
    """(steps, 2): commanded torque and joint velocity, the Stribeck level written before every step."""
    model, data = model_for(drive)
    layout = drive_layout(model)
    fc, fs, vs = (np.array([getattr(drive, name)]) for name in ("coulomb", "static", "stribeck_velocity"))
    level, out = np.zeros((1, 4)), np.zeros((steps, 2))
    for k in range(steps):
        level[:] = stribeck(data.qvel[None, layout.motor_dof], fc, fs, vs)
        model.dof_frictionloss[layout.motor_dof] = level[0]
        data.ctrl[joint] = torque(k * PHYSICS_DT)
        mujoco.mj_step(model, data)
        out[k] = data.ctrl[joint], data.qvel[layout.motor_dof[joint]]
    return out


def test_a_slowly_ramped_torque_breaks_away_at_the_static_level():
    record = run_friction(FRICTION, 3, lambda t: 0.05 * t, 7000)  # 0.05 N m/s
    moving = np.argmax(np.abs(record[:, 1]) > FRICTION.stribeck_velocity[3])
    assert moving > 0 and record[moving, 0] == pytest.approx(0.26, rel=0.02)


@pytest.mark.parametrize(("joint", "fs", "fc"), [(3, 0.26, 0.2), (0, 2.6, 2.0)])
def test_a_held_torque_sticks_below_the_static_level_and_slides_above(joint, fs, fc):
    drive = Drive(coulomb=tuple(fc if j == joint else 0.0 for j in range(4)),  # type: ignore[arg-type]
                  static=tuple(fs if j == joint else 0.0 for j in range(4)))  # type: ignore[arg-type]
    below = run_friction(drive, joint, lambda t: 0.98 * fs, 2000)
    above = run_friction(drive, joint, lambda t: 1.02 * fs, 2000)
    assert np.abs(below[:, 1]).max() < 0.01 * drive.stribeck_velocity[joint]
    assert abs(above[-1, 1]) > drive.stribeck_velocity[joint]


def test_the_sliding_friction_is_the_coulomb_level():
    tau = 0.4
    record = run_friction(FRICTION, 3, lambda t: tau, 2000)
    v = record[-1, 1]
    viscous = P.gear_ratios[3] ** 2 * P.motor_viscous[3]  # F_v of θ4 from the robot's numbers
    assert v > 10 * FRICTION.stribeck_velocity[3] and abs(record[-1, 1] - record[-50, 1]) < 1e-6  # steady
    assert tau - viscous * v == pytest.approx(0.2, rel=0.02)


def test_a_held_joint_creeps_less_than_a_micro_radian_per_second_at_joint_1():
    drive = Drive(coulomb=(2.0, 0.0, 0.0, 0.0))
    record = run_friction(drive, 0, lambda t: 0.8 * 2.0, 1000)
    assert np.abs(record[:, 1]).max() < 1e-6  # rad/s: ≈ 1 µm/s at the tool


# ---- the elastic joints ----

def link_inertia(joint: int, q: np.ndarray) -> tuple[float, float]:
    """(J_l, J_m) of ``joint`` at pose q from MuJoCo's mass matrix of the rigid model: J_l = 1/[(M − J_m e eᵀ)⁻¹]_jj
    (the link hinge with every other joint free), J_m = k_r² I_m from the robot's numbers."""
    model = load_model(P)
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    m = np.zeros((4, 4))
    mujoco.mj_fullM(model, data, m)
    j_m = P.gear_ratios[joint] ** 2 * P.rotor_inertias[joint]
    m[joint, joint] -= j_m
    return 1.0 / np.linalg.inv(m)[joint, joint], j_m


def crossing_frequency(x: np.ndarray) -> float:
    """The frequency [Hz] of a sampled oscillation (1 ms samples) from its interpolated zero crossings."""
    s = np.flatnonzero(np.sign(x[:-1]) != np.sign(x[1:]))
    t = (s + x[s] / (x[s] - x[s + 1])) * PHYSICS_DT
    return (len(t) - 1) / (2.0 * (t[-1] - t[0]))


@pytest.mark.parametrize(("joint", "k"), [(0, 2.5e4), (1, 5.7e3)])
def test_the_free_two_mass_mode_has_the_closed_form_frequency(joint, k):
    stiffness = (k, 0.0) if joint == 0 else (0.0, k)
    model, data = model_for(Drive(stiffness=stiffness))
    layout = drive_layout(model)
    j_l, j_m = link_inertia(joint, home_qpos(P))
    data.qpos[layout.flex_qpos[0]] = 1e-4
    phi = np.empty(2000)
    for n in range(phi.size):
        mujoco.mj_step(model, data)
        phi[n] = data.qpos[layout.flex_qpos[0]]
    expected = math.sqrt(k * (1.0 / j_l + 1.0 / j_m)) / (2.0 * math.pi)
    assert 20.0 < expected < 60.0 and crossing_frequency(phi) == pytest.approx(expected, rel=0.02)


def test_the_transmission_damping_gives_its_ratio_where_the_link_is_heaviest():
    zeta = 0.05
    grid = np.linspace(P.joint_lower[1], P.joint_upper[1], 91)
    q = max((np.array([0.0, t2, 0.6, 0.0]) for t2 in grid), key=lambda q: link_inertia(0, q)[0])
    model, data = model_for(Drive(stiffness=(2.5e4, 0.0), elastic_damping_ratio=(zeta, 0.0),
                                  viscous_scale=(0.0, 0.0, 0.0, 0.0)))
    layout = drive_layout(model)
    data.qpos[layout.motor_qpos] = q
    data.qpos[layout.flex_qpos[0]] = 1e-4
    phi = np.empty(300)
    for n in range(phi.size):
        mujoco.mj_step(model, data)
        phi[n] = data.qpos[layout.flex_qpos[0]]
    peaks = np.flatnonzero((phi[1:-1] > phi[:-2]) & (phi[1:-1] >= phi[2:])) + 1
    decay = -np.polyfit(peaks * PHYSICS_DT, np.log(phi[peaks]), 1)[0]  # ζω_n [1/s]
    omega_d = 2.0 * math.pi * crossing_frequency(phi)
    assert len(peaks) >= 5 and decay / math.hypot(decay, omega_d) == pytest.approx(zeta, rel=0.03)


@pytest.mark.parametrize(("tau", "k1", "c"), [(6.1, 2.5e4, 0.0), (60.0, 2.5e4, 2.4e9), (30.0, 5.7e3, 6.8e7)])
def test_a_held_torque_deflects_the_link_by_the_secant_of_the_hardening_curve(tau, k1, c):
    joint = 0 if tau != 30.0 else 1
    stiffness, hardening, zeta = ((k1, 0.0), (c, 0.0), (0.1, 0.0)) if joint == 0 else ((0.0, k1), (0.0, c), (0.0, 0.1))
    model, data = model_for(Drive(stiffness=stiffness, hardening=hardening, elastic_damping_ratio=zeta))
    layout = drive_layout(model)
    link = model.body(("link1", "link2")[joint]).id
    # the motor pushes, an external torque on the link holds it (ramped: a quasi-static load)
    for n in range(2000):
        held = tau * min(1.0, n / 500)
        data.ctrl[joint] = held
        data.xfrc_applied[link, 5] = -held
        if joint == 1:  # joint 2's motor reacts on link 1: hold that too
            data.xfrc_applied[model.body("link1").id, 5] = held
        mujoco.mj_step(model, data)
    phi = -data.qpos[layout.flex_qpos[0]]  # the motor leads the link
    roots = np.roots([c, 0.0, k1, -tau]) if c else np.array([tau / k1])
    expected = float(roots[np.abs(roots.imag) < 1e-12].real.max())
    assert phi == pytest.approx(expected, rel=0.02)
    assert tau / phi == pytest.approx(k1 + c * expected ** 2, rel=0.02)  # the secant stiffness


@pytest.mark.parametrize("c", [1e-3, 1.0, 6.8e7, 2.4e9, 1e14])
def test_the_deflection_under_a_torque_is_the_real_root_of_the_cubic(c):
    for tau in (1e-3, 6.1, 100.0):
        roots = np.roots([c, 0.0, 2.5e4, -tau])
        real = float(roots[np.abs(roots.imag) <= 1e-9 * np.abs(roots).max()].real.max())
        assert dr.deflection_at(tau, 2.5e4, c) == pytest.approx(real, rel=1e-9)


# ---- torque generation ----

@pytest.mark.parametrize("lag", [2e-3, 2e-4, 1e-3])
def test_the_current_loops_step_response_has_the_lags_time_constant(lag):
    model, data = model_for(Drive(current_lag=(lag, lag, lag, lag)))
    u = np.array([10.0, 5.0, 30.0, 1.0])
    data.ctrl[:] = u
    force = np.empty((8, 4))
    for n in range(8):
        mujoco.mj_step(model, data)
        force[n] = data.actuator_force
    t = (np.arange(8) + 1) * PHYSICS_DT  # actearly: the first step already applies the filter's next state
    keep = (1.0 - force / u) > 1e-9
    for j in range(4):
        slope = np.polyfit(t[keep[:, j]], np.log(1.0 - force[keep[:, j], j] / u[j]), 1)[0]
        assert -1.0 / slope == pytest.approx(lag, rel=0.02)


def test_the_drive_gain_error_scales_the_applied_torque_and_is_writable_per_episode():
    model, data = model_for(Drive(gain_error=(0.05, 0.0, -0.03, 0.0)))
    u = np.array([10.0, -5.0, 30.0, 1.0])
    data.ctrl[:] = u
    mujoco.mj_forward(model, data)
    applied = np.array([1.05, 1.0, 0.97, 1.0]) * u
    assert data.actuator_force == pytest.approx(applied, rel=1e-12)
    assert data.qfrc_actuator == pytest.approx(applied, rel=1e-12)
    model.actuator_gainprm[:, 0] = 1.0 + np.array([0.1, -0.1, 0.0, 0.02])
    mujoco.mj_forward(model, data)
    assert data.qfrc_actuator == pytest.approx(np.array([1.1, 0.9, 1.0, 1.02]) * u, rel=1e-12)
    assert model.actuator_ctrlrange[:, 1].tolist() == list(P.effort_limits)


def test_cogging_repeats_n_p_times_per_motor_revolution():
    q = np.linspace(0.001, 0.999, 100001)[:, None] * (2.0 * math.pi / np.array([P.gear_ratios]))  # one motor turn
    wave = np.array([[36.0 * k for k in P.gear_ratios]]) * np.ones_like(q)
    out = cogging(q, np.full_like(q, 0.4), wave)
    crossings = (np.sign(out[:-1]) != np.sign(out[1:])).sum(axis=0)
    assert crossings.tolist() == [2 * 36 - 1] * 4 and np.abs(out).max() == pytest.approx(0.4, rel=1e-6)


# ---- measurement ----

@pytest.mark.parametrize("bits", [8, 13, 20, 32])
def test_the_encoder_quantum_at_the_link_is_two_pi_over_counts_times_gear(bits):
    quantum = dr.encoder_quantum(Drive(encoder_bits=(bits,) * 4), P)
    expected = np.array([2.0 * math.pi / (2 ** bits * k) for k in P.gear_ratios])
    assert quantum == pytest.approx(expected, rel=1e-15)
    q = np.linspace(0.3, 0.3 + 20.0 * expected, 4001)  # (4001, 4): 20 quanta per joint
    out = quantise(q, quantum)
    for j in range(4):
        steps = np.diff(np.unique(out[:, j]))
        assert steps == pytest.approx(expected[j], rel=1e-6) and 19 <= len(steps) <= 21
    assert np.all(np.abs(out - q).max(axis=0) <= 0.5 * expected * (1 + 1e-9))


def test_quantisation_rounds_halves_to_the_even_count_and_is_exact_without_an_encoder():
    d = 0.25  # a power of two: the halves are exact
    q = np.array([[0.5 * d, 1.5 * d, -0.5 * d, 2.5 * d]])
    assert quantise(q, np.full(4, d)).tolist() == [[0.0, 2 * d, 0.0, 2 * d]]
    assert quantise(q, np.zeros(4)).tolist() == q.tolist()


@pytest.mark.parametrize("hz", [300.0, 1000.0])
def test_the_velocity_filter_is_a_first_order_low_pass_of_the_difference(hz):
    v = np.array([[0.5, -0.25, 0.125, 1.0]])
    alpha = 1.0 - math.exp(-2.0 * math.pi * hz * PHYSICS_DT)  # ZOH discretisation of 1/(1 + s/(2π f_c))
    previous, velocity = np.zeros((1, 4)), np.zeros((1, 4))
    for k in range(1, 30):
        velocity = filtered(velocity, v * k * PHYSICS_DT, previous, dr.filter_coefficient(hz), PHYSICS_DT)
        previous = v * k * PHYSICS_DT
        assert velocity == pytest.approx(v * (1.0 - (1.0 - alpha) ** k), rel=1e-9)


# ---- the step's stability limit ----

def lightest_pose(joint: int) -> np.ndarray:
    """The pose of smallest J_l over θ2's range, from MuJoCo's mass matrix."""
    grid = np.linspace(P.joint_lower[1], P.joint_upper[1], 181)
    poses = [np.array([0.0, t2, 0.6, 0.0]) for t2 in grid]
    return min(poses, key=lambda q: link_inertia(joint, q)[0])


@pytest.mark.parametrize("joint", [0, 1])
def test_the_largest_stiffness_refused_is_where_mujoco_starts_to_diverge(joint):
    def stiffness(k):
        return (k, 0.0) if joint == 0 else (0.0, k)

    with pytest.raises(ValueError, match=r"Drive\.stiffness.*largest stiffness that can be simulated is ([0-9.e+]+)"):
        load_model(P, drive=Drive(stiffness=stiffness(1e8)))
    try:
        dr.check_for(Drive(stiffness=stiffness(1e8)), P)
    except ValueError as exc:
        match = re.search(r"can be simulated is ([0-9.e+]+)", str(exc))
        assert match
        k_max = float(match.group(1))
    q = lightest_pose(joint)
    growth = {}
    for factor in (0.97, 1.03):
        drive = Drive(stiffness=stiffness(0.97 * k_max), viscous_scale=(0.0, 0.0, 0.0, 0.0))
        model = load_model(P, drive=drive)  # accepted at 0.97; 1.03 only by writing the compiled model
        model.opt.gravity[:] = 0.0
        layout = drive_layout(model)
        flex = model.joint(("theta1", "theta2")[joint] + "_flex").id
        model.jnt_stiffness[flex] = factor * k_max
        data = mujoco.MjData(model)
        data.qpos[layout.motor_qpos] = q
        data.qpos[layout.flex_qpos[0]] = 1e-6
        peak = 0.0
        for _ in range(300):
            mujoco.mj_step(model, data)
            peak = max(peak, abs(data.qpos[layout.flex_qpos[0]]))
        growth[factor] = peak / 1e-6
    with pytest.raises(ValueError, match="Drive.stiffness"):
        dr.check_for(Drive(stiffness=stiffness(1.03 * k_max)), P)
    assert growth[0.97] < 10.0 and not growth[1.03] < 1e3, growth


# ---- per-episode draws ----

def test_an_ideal_drive_draws_no_random_numbers():
    rng = np.random.default_rng(3)
    state = rng.bit_generator.state
    drawn = dr.draw(IDEAL, rng)
    assert rng.bit_generator.state == state
    assert drawn.friction_factor == 1.0 and drawn.gain.tolist() == [1.0] * 4


def test_a_drives_drift_and_gain_error_are_drawn_in_their_ranges():
    draws = [dr.draw(WORN, np.random.default_rng(s)) for s in range(200)]
    factors = np.array([d.friction_factor for d in draws])
    gains = np.array([d.gain_error for d in draws])
    assert 0.7 <= factors.min() < 0.8 and 1.4 < factors.max() <= 1.5
    assert -0.07 <= gains.min() < -0.065 and -0.035 < gains.max() <= -0.03
    assert draws[0].coulomb == pytest.approx(np.array(WORN.coulomb) * factors[0])
    assert draws[0].viscous(P) == pytest.approx(P.viscous * 2.0 * factors[0])
    again = dr.draw(WORN, np.random.default_rng(0))
    assert again.friction_factor == factors[0] and again.gain_error.tolist() == gains[0].tolist()


def test_a_drive_range_draws_every_field_between_its_drives():
    low = INDUSTRIAL.replace(coulomb=(1.0, 0.5, 3.0, 0.1), static=(1.5, 0.8, 4.0, 0.15), observation_delay=0)
    high = INDUSTRIAL.replace(stiffness=(3e4, 6e3), observation_delay=3, encoder_bits=(22, 20, 20, 20))
    r = DriveRange(low, high)
    drawn = [dr.draw(r, np.random.default_rng(s)).drive for s in range(50)]
    for d in drawn:
        assert all(lo <= x <= hi for lo, x, hi in zip(low.coulomb, d.coulomb, high.coulomb, strict=True))
        assert 2.5e4 <= d.stiffness[0] <= 3e4 and d.stiffness[0] != 2.5e4
        assert type(d.observation_delay) is int and 0 <= d.observation_delay <= 3
        assert d.encoder_bits is not None and 20 <= d.encoder_bits[0] <= 22 and d.encoder_bits[1:] == (20, 20, 20)
        assert d.current_lag == INDUSTRIAL.current_lag
    assert {d.observation_delay for d in drawn} == {0, 1, 2, 3}
    with pytest.raises(ValueError, match="DriveRange.stiffness"):
        DriveRange(IDEAL, INDUSTRIAL)
    with pytest.raises(ValueError, match="DriveRange.coulomb"):
        DriveRange(high.replace(coulomb=(3.0, 1.0, 6.0, 0.2), static=(3.0, 1.3, 7.8, 0.26)), high)


def test_the_layout_gives_the_link_pose_mujoco_computes():
    """The elastic model's tool site at motor + flex angles equals the rigid model's at the link angles."""
    rigid, elastic = load_model(P), load_model(P, drive=INDUSTRIAL)
    layout = drive_layout(elastic)
    assert layout.elastic.tolist() == [0, 1] and layout.motor_qpos.tolist() == [0, 2, 4, 5]
    assert layout.flex_qpos.tolist() == [1, 3] and elastic.nq == 6
    rd, ed = mujoco.MjData(rigid), mujoco.MjData(elastic)
    ed.qpos[:] = [0.3, 0.01, -1.2, -0.02, 0.6, 0.4]
    ed.qvel[:] = [0.1, 0.2, -0.3, 0.4, 0.05, 0.6]
    rd.qpos[:], rd.qvel[:] = ed.qpos[layout.motor_qpos], ed.qvel[layout.motor_dof]
    rd.qpos[layout.elastic] += ed.qpos[layout.flex_qpos]  # link angle = motor + flex
    rd.qvel[layout.elastic] += ed.qvel[layout.flex_dof]
    assert rd.qpos.tolist() == pytest.approx([0.31, -1.22, 0.6, 0.4]) and rd.qvel[0] == pytest.approx(0.3)
    for m, d in ((rigid, rd), (elastic, ed)):
        mujoco.mj_forward(m, d)
    assert ed.site_xpos == pytest.approx(rd.site_xpos, abs=1e-12)
    assert ed.cvel[-1] == pytest.approx(rd.cvel[-1], abs=1e-12)


def test_an_elastic_joint_needs_a_rotor_inertia():
    with pytest.raises(ValueError, match=r"Drive\.stiffness of theta1 needs a rotor inertia"):
        load_model(P.replace(rotor_inertias=(0.0, 1e-4, 2.18e-4, 2e-5)), drive=Drive(stiffness=(2.5e4, 0.0)))


@pytest.mark.parametrize("name", ["industrial", "worn"])
def test_every_effect_at_once_steps_stably_under_a_motor_side_pd(name):
    """The presets' models with the per-step kernels, 2 s of a stiff PD on the quantised motor positions."""
    drive = PRESETS[name]
    model, data = model_for(drive, gravity=True)
    layout = drive_layout(model)
    start = data.qpos[layout.motor_qpos].copy()
    fc, fs, vs = (np.array([getattr(drive, f)]) for f in ("coulomb", "static", "stribeck_velocity"))
    wave = np.array([[n * k for n, k in zip(drive.cogging_periods, P.gear_ratios, strict=True)]])
    quantum, alpha = dr.encoder_quantum(drive, P), dr.filter_coefficient(drive.velocity_filter_hz)
    kp, kd = np.array([2000.0, 1000.0, 2e4, 100.0]), np.array([100.0, 30.0, 2000.0, 3.0])
    level = np.zeros((1, 4))
    measured = quantise(start[None], quantum)
    previous, velocity = measured.copy(), np.zeros((1, 4))
    peak, saturated = np.zeros(2), np.zeros(4, dtype=bool)
    for k in range(2000):
        level[:] = stribeck(data.qvel[None, layout.motor_dof], fc, fs, vs)
        model.dof_frictionloss[layout.motor_dof] = level[0]
        data.qfrc_applied[layout.motor_dof] = cogging(data.qpos[None, layout.motor_qpos], np.array([drive.cogging]),
                                                      wave)[0]
        measured = quantise(data.qpos[None, layout.motor_qpos], quantum)
        velocity, previous = filtered(velocity, measured, previous, alpha, PHYSICS_DT), measured
        target = start + 0.05 * np.sin(2.0 * math.pi * k * PHYSICS_DT) * np.array([1.0, 1.0, 0.1, 1.0])
        gravity = np.array([0.0, 0.0, -P.tip_mass * P.gravity, 0.0])
        data.ctrl[:] = np.clip(kp * (target - measured[0]) - kd * velocity[0] + gravity, -P.effort, P.effort)
        mujoco.mj_step(model, data)
        peak = np.maximum(peak, np.abs(data.qpos[layout.flex_qpos]))
        saturated |= np.abs(data.ctrl) >= P.effort
    assert np.isfinite(data.qpos).all() and not data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
    limit = [dr.deflection_at(P.effort_limits[i], drive.stiffness[i], drive.hardening[i]) for i in drive.elastic]
    assert np.all(0.0 < peak) and np.all(peak < limit) and not saturated.any()


def test_a_range_needs_one_lag_pattern_and_one_action_delay():
    """The arms of a range share the model's actuator dynamics and one torque delay line."""
    from scara_gym.drive import INDUSTRIAL, DriveRange

    with pytest.raises(ValueError, match="DriveRange.current_lag"):
        DriveRange(INDUSTRIAL, INDUSTRIAL.replace(current_lag=(2e-4, 0.0, 2e-4, 2e-4)))
    with pytest.raises(ValueError, match="DriveRange.action_delay"):
        DriveRange(INDUSTRIAL, INDUSTRIAL.replace(action_delay=2, observation_delay=2))
    DriveRange(INDUSTRIAL, INDUSTRIAL.replace(observation_delay=3))  # the observation delay may differ per arm


def test_replacing_the_coulomb_level_keeps_no_stribeck_peak():
    from scara_gym.drive import Drive

    d = Drive(coulomb=(1.0, 1.0, 1.0, 1.0)).replace(coulomb=(0.5, 0.5, 0.5, 0.5))
    assert d.static == d.coulomb == (0.5, 0.5, 0.5, 0.5)
    peaked = Drive(coulomb=(1.0,) * 4, static=(2.0,) * 4).replace(coulomb=(0.5,) * 4)
    assert peaked.static == (2.0,) * 4


def test_a_range_without_friction_at_its_low_end_gets_the_stiff_friction_constraint():
    """The friction constraint's softness is the model's: a range whose low end has no friction draws friction on
    the same constraint as a drive with it (review finding: it was MuJoCo's default, 100x softer)."""
    import gymnasium as gym

    import scara_gym  # noqa: F401
    from scara_gym.drive import Drive

    friction = Drive(coulomb=(2.0, 1.0, 6.0, 0.2))
    ranged = gym.make("Scara-Track-v0", drive_range=(Drive(), friction)).unwrapped.model
    direct = gym.make("Scara-Track-v0", drive=friction).unwrapped.model
    np.testing.assert_array_equal(ranged.dof_solref, direct.dof_solref)
    np.testing.assert_array_equal(ranged.dof_solimp, direct.dof_solimp)
    assert ranged.dof_solref[0, 0] == 0.002


def _tangent(k1: float, c: float, joint: int, params: ScaraParams) -> float:
    """K_t at the effort limit, found by bisection on K1 φ + c φ³ = τ (not the closed form the check uses)."""
    tau, lo, hi = params.effort_limits[joint], 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if k1 * mid + c * mid**3 < tau else (lo, mid)
    return k1 + 3.0 * c * lo * lo


#: a range whose two ends can be simulated, but whose corner "low's soft K1, high's hard c" cannot: joint 1 from a
#: soft spring without hardening to a stiff one with a large cubic term
SOFT_END = INDUSTRIAL.replace(stiffness=(100.0, 5.7e3), hardening=(0.0, 6.8e7))
HARD_END = INDUSTRIAL.replace(stiffness=(1e6, 5.7e3), hardening=(1.5e13, 6.8e7))


def test_a_range_whose_ends_are_stable_but_whose_corner_is_not_is_refused():
    light = ScaraParams().with_payload(0.0)
    limit = dr.largest_stiffness(INDUSTRIAL, light)[0]
    # the oracle: a bisection's K_t at each end and at the corner, against the stability limit
    assert _tangent(100.0, 0.0, 0, light) < limit and _tangent(1e6, 1.5e13, 0, light) < limit
    assert _tangent(100.0, 1.5e13, 0, light) > limit
    dr.check_for(SOFT_END, light)
    dr.check_for(HARD_END, light)  # each end alone is a robot that can be simulated
    r = DriveRange(SOFT_END, HARD_END)
    with pytest.raises(ValueError, match=r"DriveRange\.stiffness: a drive it draws \(low's stiffness with high's "
                                         r"hardening\) cannot be simulated: .*ω·dt = .* >= 2"):
        dr.check_range_for(r, light)
    import gymnasium as gym

    with pytest.raises(ValueError, match=r"DriveRange\.stiffness"):
        gym.make("Scara-Track-v0", drive=r)
    # and the draws near that corner are the unstable ones the check stands for
    near = [dr.draw(r, np.random.default_rng(s)).drive for s in range(400)]
    assert any(_tangent(d.stiffness[0], d.hardening[0], 0, light) > limit for d in near)


def test_the_two_stiffest_corners_bound_every_draw_of_a_box():
    """The claim behind stiffest(): over [K1_lo, K1_hi] × [c_lo, c_hi], K_t is largest at (K1_lo, c_hi) or
    (K1_hi, c_hi). Tried on 40 random boxes against a 21 × 21 grid of bisected K_t (not the closed form), spanning
    the soft-spring-hard-cubic corner where K_t is not monotone in K1."""
    light = ScaraParams().with_payload(0.0)
    rng = np.random.default_rng(0)
    for _ in range(40):
        k1 = np.sort(10 ** rng.uniform(1, 6.5, 2))
        c = np.sort(10 ** rng.uniform(6, 14, 2))
        r = DriveRange(INDUSTRIAL.replace(stiffness=(k1[0], 5.7e3), hardening=(c[0], 6.8e7)),
                       INDUSTRIAL.replace(stiffness=(k1[1], 5.7e3), hardening=(c[1], 6.8e7)))
        corners = max(_tangent(d.stiffness[0], d.hardening[0], 0, light) for d in dr.stiffest(r))
        grid = max(_tangent(a, b, 0, light) for a in np.linspace(*k1, 21) for b in np.linspace(*c, 21))
        assert grid <= corners * (1 + 1e-9)


def test_every_draw_of_a_range_that_passes_can_be_simulated():
    light = ScaraParams().with_payload(0.0)
    r = DriveRange(INDUSTRIAL.replace(stiffness=(100.0, 2e3), hardening=(0.0, 0.0)),
                   INDUSTRIAL.replace(stiffness=(1e6, 5.7e3), hardening=(1e13, 6.8e7)))
    dr.check_range_for(r, light)
    for s in range(300):
        dr.check_for(dr.draw(r, np.random.default_rng(s)).drive, light)
