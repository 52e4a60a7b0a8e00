"""Disturbances (scara_gym.disturbances) against oracles of their own: MuJoCo's model and data arrays (body_mass,
qfrc_bias, qfrc_actuator, xfrc_applied, mj_jac), statistics of the noise, the defaults' bits before the change."""

import hashlib
import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import scara_baselines  # noqa: E402
from scara_evals.scenarios import ROBUSTNESS_SCENARIOS, SCENARIOS  # noqa: E402
from scara_gym import disturbances  # noqa: E402
from scara_gym.env import ScaraTrackEnv  # noqa: E402
from scara_gym.params import ScaraParams  # noqa: E402
from scara_gym.tracking import OBSERVATION_SLICES as S  # noqa: E402
from scara_gym.trajectory import Trajectory  # noqa: E402
from scara_gym.vector_env import ScaraTrackVectorEnv  # noqa: E402

EFFORT = np.array(ScaraParams().effort_limits)
D3 = 2  # the quill's dof


def pd(obs: np.ndarray) -> np.ndarray:
    """A stiff joint PD on the observed joint reference with quill gravity compensation, as actions (N, 4)."""
    obs = np.atleast_2d(obs).astype(np.float64)
    kp, kd = np.array([2000.0, 1000.0, 20000.0, 50.0]), np.array([200.0, 60.0, 2000.0, 2.0])
    tau = kp * (obs[:, S["q_ref"]] - obs[:, S["q"]]) + kd * (obs[:, S["qd_ref"]] - obs[:, S["qd"]])
    tau[:, 2] -= 6.0 * 9.81
    return (tau / EFFORT).astype(np.float32)


def short_path() -> Trajectory:
    """Five stop points 1.5 s apart (stops at 1.5, 3.0, 4.5 s inside)."""
    pts = np.array([[0.5, -0.4, 0.2, 0.0], [0.6, 0.0, 0.3, 0.5], [0.4, 0.3, 0.2, 0.0], [0.3, -0.2, 0.4, 0.3],
                    [0.5, -0.4, 0.2, 0.0]])
    return Trajectory(pts, ["stop"] * 5, 1.5, 0.7)


# ---- defaults: the bits of before ----

#: sha256[:16] of rollouts computed on main (aaf6474) before the disturbances existed; see _digest.
GOLDEN = {("report", "single"): "a409fcea8de8935d", ("report", "vector"): "9fba6853af754cbe",
          ("open", "single"): "d484f17d8ca98aa2", ("open", "vector"): "86678ac0cf90852a",
          ("inner", "single"): "3de9d5bf8d313b43", ("inner", "vector"): "aac8a286121423e8"}
GOLDEN_KWARGS = {"report": {}, "open": {"trajectory": "random", "payload_range": (0.0, 5.0),
                                        "friction_range": (0.8, 1.2), "init_noise": 1e-3, "position_noise": 1e-5,
                                        "velocity_noise": 1e-4},
                 "inner": {"control_dt": 0.005, "payload_range": (1.0, 5.0)}}


def _digest(case: str, vector: bool, seed: int = 5, steps: int = 200, n: int = 3) -> str:
    """Hash of obs, reward, info['tau'] and info['q_true'] over a rollout (PD actions, or zero actions on the
    inverse-dynamics inner controller)."""
    kw = dict(GOLDEN_KWARGS[case])
    if case == "inner":
        kw["inner_controller"] = scara_baselines.make("inverse_dynamics")
    env = ScaraTrackVectorEnv(n, **kw) if vector else ScaraTrackEnv(**kw)
    obs, info = env.reset(seed=seed)
    h = hashlib.sha256()

    def add(obs, r, info):
        h.update(np.ascontiguousarray(obs).tobytes())
        h.update(np.float64(r).tobytes() if np.ndim(r) == 0 else np.asarray(r).tobytes())
        h.update(np.asarray(info["tau"]).tobytes())
        h.update(np.asarray(info["q_true"]).tobytes())

    add(obs, np.zeros(n) if vector else 0.0, info)
    for _ in range(steps):
        a = np.zeros((n, 4) if vector else 4, np.float32) if case == "inner" else pd(obs) if vector else pd(obs)[0]
        obs, r, _, _, info = env.step(a)
        add(obs, r, info)
    return h.hexdigest()[:16]


def _without_avx512() -> dict[str, str]:
    """The environment for numpy without its AVX-512 loops. The goldens were taken on machines without AVX-512, and
    numpy's AVX-512 sin/cos/exp round differently in the last bit (seen: the vector digests change, the same bits
    again with these loops off): the CPU's math library is not what this test is about."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # numpy 1.x
        from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    off = [f for f in __cpu_dispatch__ if __cpu_features__.get(f) and (f == "X86_V4" or f.startswith("AVX512"))]
    return {**os.environ, "NPY_DISABLE_CPU_FEATURES": " ".join(off)}


@pytest.fixture(scope="module")
def digests() -> dict[str, str]:
    """Every golden case's digest, computed in a fresh interpreter whose numpy has no AVX-512 loops."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    code = ("import json, sys; sys.path.insert(0, sys.argv[1]); import test_disturbances as t; "
            "print(json.dumps({f'{c}/{k}': t._digest(c, k == 'vector') for c, k in t.GOLDEN}))")
    out = subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent)], env=_without_avx512(),
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("case, kind", list(GOLDEN))
def test_defaults_off_leave_every_number_as_before_the_disturbances(case, kind, digests):
    assert digests[f"{case}/{kind}"] == GOLDEN[(case, kind)]


def test_defaults_draw_nothing_and_carry_always():
    env = ScaraTrackEnv()
    assert not env.disturbances.per_physics_step and env.plant.channel is None
    _, info = env.reset(seed=0)
    assert info["carrying"] is True and env.episode.carry is None and env.episode.robot is None


# ---- validation ----

@pytest.mark.parametrize("kwargs, match", [
    ({"torque_delay": -0.001}, "torque_delay"), ({"torque_delay": 0.06}, "torque_delay must be at most 0.05"),
    ({"torque_delay": 0.0025}, "torque_delay must be a whole multiple"), ({"torque_delay": "3ms"}, "torque_delay"),
    ({"torque_noise": -0.1}, "torque_noise"), ({"torque_noise": 0.6}, "torque_noise must be at most 0.5"),
    ({"param_randomization": 0.7}, "param_randomization must be at most 0.5"),
    ({"param_randomization": float("nan")}, "param_randomization"),
    ({"force_pulse": (1.0, 0.1)}, "force_pulse must be None or"), ({"force_pulse": "push"}, "force_pulse"),
    ({"force_pulse": (1.0, 0.0, (1, 0, 0))}, "force_pulse duration"),
    ({"force_pulse": (-1.0, 0.1, (1, 0, 0))}, "force_pulse t_start"),
    ({"force_pulse": (1.0, 0.1, (1, 0))}, "the force must be 3 finite numbers"),
    ({"force_pulse": (1.0, 0.1, (2000, 0, 0))}, "‖F‖ <= 1000 N"),
    ({"force_pulse": (1.0005, 0.1, (1, 0, 0))}, "t_start must be a whole multiple"),
    ({"pick_place": (13, 3)}, "0 <= pick < place"), ({"pick_place": (1, 3)}, "point 1 is not a stop point"),
    ({"pick_place": (3, 99)}, "point 99 is not a stop point"), ({"pick_place": (True, 3)}, "pick_place must be"),
    ({"pick_place": "somewhere"}, "pick_place must be"),
    ({"pick_place": (3, 13), "trajectory": "random"}, "pick_place='random'"),
])
def test_bad_disturbance_kwargs_are_refused_naming_the_argument_and_bound(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ScaraTrackEnv(**kwargs)
    with pytest.raises(ValueError, match=match):
        ScaraTrackVectorEnv(2, **kwargs)


def test_a_reset_path_without_the_stop_points_is_refused_before_anything_changes():
    env = ScaraTrackEnv(pick_place=(3, 13))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="point 13 is not a stop point"):
        env.reset(options={"trajectory": short_path()})
    venv = ScaraTrackVectorEnv(2, pick_place=(3, 13))
    venv.reset(seed=0)
    before = venv.plant.batch.state.copy()
    with pytest.raises(ValueError, match="point 13 is not a stop point"):
        venv.reset(options={"trajectory": [None, short_path()]})
    np.testing.assert_array_equal(venv.plant.batch.state, before)


# ---- pick and place ----

def _mass_and_gravity(env: ScaraTrackEnv, scratch: mujoco.MjData) -> tuple[float, float]:
    """(MuJoCo's payload body mass, MuJoCo's qfrc_bias of d3 after mj_forward on a copy of the state)."""
    mujoco.mj_copyData(scratch, env.model, env.data)
    mujoco.mj_forward(env.model, scratch)
    return float(env.model.body_mass[env.model.body("payload").id]), float(scratch.qfrc_bias[D3])


def test_the_pick_place_scenario_changes_mujocos_mass_and_quill_gravity_at_the_stated_times():
    """SCENARIOS['pick_place']: 3 kg from point 4 (t = 6 s) to point 14 (t = 26 s). MuJoCo's own body_mass of the
    payload body and its gravity force on the quill joint (qfrc_bias[d3] = −m_tip·g: the slide points down, and
    d3's row of B is constant, so no velocity term) follow the schedule, with a jump of m·g at each change."""
    spec = SCENARIOS["pick_place"].env
    assert spec["pick_place"] == (3, 13) and spec["payload_mass"] == 3.0
    env = ScaraTrackEnv(**spec, control_dt=0.01)
    p, g = env.params, env.params.gravity
    bare = p.quill_mass + p.wrist_mass
    assert env.episode is None and env.task is None
    obs, info = env.reset(seed=0)
    assert env.task.params.payload_mass == 0.0  # unknown to the controllers
    np.testing.assert_array_equal(env.episode.trajectory.knot_times[[3, 13]], [6.0, 26.0])
    scratch = mujoco.MjData(env.model)
    rows = []
    while info["t"] < 26.5:
        mass, bias = _mass_and_gravity(env, scratch)
        rows.append((info["t"], info["carrying"], mass, bias))
        obs, _, term, trunc, info = env.step(pd(obs)[0])
        assert not term
    t, carrying, mass, bias = (np.array(c) for c in zip(*rows, strict=True))
    during = (t >= 6.0 - 1e-9) & (t < 26.0 - 1e-9)
    np.testing.assert_array_equal(carrying, during)
    np.testing.assert_array_equal(mass, np.where(during, 3.0, 0.0))
    np.testing.assert_allclose(bias, -(bare + mass) * g, rtol=1e-12)
    for change, sign in ((6.0, -1.0), (26.0, 1.0)):
        k = int(np.argmin(np.abs(t - change)))
        assert bias[k] - bias[k - 1] == pytest.approx(sign * 3.0 * g, rel=1e-12)


def test_random_pick_and_place_draws_interior_stop_points_per_episode_and_seed():
    env = ScaraTrackEnv(trajectory="random", pick_place="random", hold_time=0.0)
    seen = []
    for seed in (0, 1, 2):
        env.reset(seed=seed)
        ep = env.episode
        pick, place = (int(np.argmin(np.abs(ep.trajectory.knot_times * 1000 - c))) for c in ep.carry)
        stops = ep.trajectory.stop_indices
        assert pick in stops[1:-1] and place in stops[1:-1] and pick < place
        seen.append(ep.carry)
    assert len(set(seen)) > 1
    again = ScaraTrackEnv(trajectory="random", pick_place="random", hold_time=0.0)
    again.reset(seed=1)
    assert again.episode.carry == seen[1]


def test_a_window_that_starts_while_carrying_starts_with_the_payload():
    env = ScaraTrackEnv(trajectory=short_path(), pick_place=(1, 3), window=0.5, hold_time=0.0, payload_mass=2.0)
    for seed in range(40):
        _, info = env.reset(seed=seed)
        n0 = env.episode.first_step
        assert info["carrying"] == (1500 <= n0 < 4500)
        assert env.model.body_mass[env.model.body("payload").id] == (2.0 if info["carrying"] else 0.0)


# ---- actuator delay and noise ----

def test_the_applied_torque_is_the_one_commanded_d_physics_steps_before():
    """MuJoCo's qfrc_actuator of each 1 ms step equals the command of 3 steps before (the first command for the
    first 3 steps)."""
    env = ScaraTrackEnv(torque_delay=0.003)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    commands, applied = [], []
    for _ in range(200):
        a = np.clip(pd(obs)[0] + rng.normal(0.0, 0.05, 4).astype(np.float32), -1, 1)
        commands.append(a.astype(np.float64) * EFFORT)
        obs, _, _, _, info = env.step(a)
        applied.append(env.data.qfrc_actuator.copy())
        np.testing.assert_array_equal(info["tau"], applied[-1])
    commands, applied = np.array(commands), np.array(applied)
    np.testing.assert_array_equal(applied[3:], commands[:-3])
    np.testing.assert_array_equal(applied[:3], np.repeat(commands[:1], 3, axis=0))


class Recorder:
    """A per-arm inner controller: a joint PD on the task's reference plus a ripple, every output recorded."""

    def __init__(self) -> None:
        self.sent: list[np.ndarray] = []

    def reset(self, task) -> None:
        self.task, self.sent = task, []

    def __call__(self, t, q, qd):
        q_ref, qd_ref, _ = self.task.trajectory.sample_joint(t, self.task.params)
        tau = np.array([2000.0, 1000.0, 20000.0, 50.0]) * (q_ref - q) + np.array([200.0, 60.0, 2000.0, 2.0]) * (
            qd_ref - qd) + np.array([0.0, 0.0, -6.0 * 9.81, 0.0]) + np.sin(len(self.sent) * np.array([1, 2, 3, 4]))
        self.sent.append(tau)
        return tau


def test_the_delay_holds_for_an_inner_controller_over_several_substeps():
    """control_dt = 5 ms, delay 2 ms: the last physics step of control step k applies the inner controller's torque
    of physics step 5k + 4 − 2 (inner torque + zero residual, within the limits)."""
    inner = Recorder()
    env = ScaraTrackEnv(torque_delay=0.002, control_dt=0.005, inner_controller=inner)
    env.reset(seed=0)
    for k in range(60):
        _, _, term, _, info = env.step(np.zeros(4, np.float32))
        assert not term
        np.testing.assert_array_equal(env.data.qfrc_actuator, inner.sent[5 * k + 2])
        np.testing.assert_array_equal(info["tau"], env.data.qfrc_actuator)


def _noise_samples(seed: int, steps: int = 3000, noise: float = 0.02) -> np.ndarray:
    env = ScaraTrackEnv(torque_noise=noise)
    obs, _ = env.reset(seed=seed)
    out = []
    for _ in range(steps):
        a = pd(obs)[0]
        obs, _, term, _, info = env.step(a)
        assert not term
        command = np.clip(a, -1, 1).astype(np.float64) * EFFORT
        assert (np.abs(env.data.qfrc_actuator) < EFFORT).all()  # never clipped: applied − command is the noise
        out.append(env.data.qfrc_actuator - command)
    return np.array(out)


def test_torque_noise_has_the_stated_std_zero_mean_and_the_seeds_bits():
    n, noise = 3000, 0.02
    z = _noise_samples(0, n, noise)
    std = noise * EFFORT
    # the sample std of n Gaussians is within 5 standard errors (σ/√(2n)) of σ, the mean within 5 σ/√n of 0
    np.testing.assert_allclose(z.std(axis=0), std, rtol=5.0 / math.sqrt(2 * n))
    assert (np.abs(z.mean(axis=0)) < 5.0 * std / math.sqrt(n)).all()
    assert abs(np.corrcoef(z[:-1, 0], z[1:, 0])[0, 1]) < 5.0 / math.sqrt(n)  # fresh at every step
    np.testing.assert_array_equal(_noise_samples(0, 300, noise), z[:300])
    assert not np.array_equal(_noise_samples(1, 300, noise), z[:300])


def test_the_drive_of_arms_apart_equals_each_arm_alone():
    """Arms stepped in different subsets and reset at different times get, arm by arm, the bits of a drive of
    one arm: the vector env's drive after an autoreset or an ended arm."""
    n, rng = 4, np.random.default_rng(3)
    std = 0.05 * EFFORT
    many = disturbances.TorqueChannel(n, 2, std, EFFORT)
    alone = [disturbances.TorqueChannel(1, 2, std, EFFORT) for _ in range(n)]
    many.reset(np.arange(n), [10, 11, 12, 13])
    for i in range(n):
        alone[i].reset(np.zeros(1, np.int64), [10 + i])
    for step in range(700):
        cmd = rng.uniform(-50, 50, (n, 4))
        if step == 300:  # arm 2 alone starts a new episode
            many.reset(np.array([2]), [99])
            alone[2].reset(np.zeros(1, np.int64), [99])
        ids = np.arange(n) if step < 100 or step % 3 else np.flatnonzero(rng.random(n) < 0.6)
        out = many(cmd, None if len(ids) == n and step < 100 else ids)
        for i in range(n):
            if i in ids:
                np.testing.assert_array_equal(out[i], alone[i](cmd[i:i + 1])[0], err_msg=f"{step} {i}")
            else:
                np.testing.assert_array_equal(out[i], cmd[i])


# ---- randomised parameters ----

def _model_arrays(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    links = [model.body(b).id for b in ("link1", "link2", "quill", "wrist")]
    return {"mass": model.body_mass[links].copy(), "inertia": model.body_inertia[links].copy(),
            "armature": model.dof_armature.copy(), "damping": model.dof_damping.copy()}


def _nominal() -> dict[str, np.ndarray]:
    p = ScaraParams()
    return {"mass": np.array([p.link1_mass, p.link2_mass, p.quill_mass, p.wrist_mass]),
            "inertia": np.array([p.link1_inertia, p.link2_inertia, p.quill_inertia, p.wrist_inertia]),
            "armature": p.armature, "damping": p.viscous}


def test_randomised_parameters_are_in_mujocos_model_within_20_percent_per_episode_and_arm():
    nominal, r = _nominal(), 0.2
    env = ScaraTrackEnv(param_randomization=r)
    draws = []
    for seed in (0, 1):
        env.reset(seed=seed)
        got = _model_arrays(env.model)
        for k, v in got.items():
            ratio = v / nominal[k]
            assert ((ratio >= 1 - r - 1e-12) & (ratio <= 1 + r + 1e-12)).all(), k
            assert np.ptp(ratio) > 0.01, k  # drawn, not one factor for all
        ratio = got["inertia"] / nominal["inertia"]
        np.testing.assert_allclose(ratio, ratio[:, :1].repeat(3, axis=1), rtol=1e-12)  # one factor per body
        draws.append(got)
        assert env.task.params == ScaraParams().with_payload(0.0)  # the controllers' model stays nominal
    assert not np.array_equal(draws[0]["mass"], draws[1]["mass"])  # per episode
    venv = ScaraTrackVectorEnv(3, param_randomization=r)
    venv.reset(seed=0)
    arms = [_model_arrays(venv.plant.batch.get_model(i)) for i in range(3)]
    for k in nominal:
        np.testing.assert_array_equal(arms[0][k], draws[0][k])  # arm 0, seed 0 = the single env, seed 0
        np.testing.assert_array_equal(arms[1][k], draws[1][k])
        assert not np.array_equal(arms[1][k], arms[2][k])  # per arm
    assert all(ep.task.params == ScaraParams().with_payload(0.0) for ep in venv.episodes)


def test_randomisation_composes_with_the_friction_factor():
    env = ScaraTrackEnv(param_randomization=0.1, friction_range=(2.0, 2.0))
    env.reset(seed=0)
    np.testing.assert_array_equal(env.model.dof_damping, env.episode.robot.viscous * 2.0)
    ratio = env.model.dof_damping / (2.0 * ScaraParams().viscous)
    assert ((ratio >= 0.9 - 1e-12) & (ratio <= 1.1 + 1e-12)).all()


# ---- force pulse ----

def test_the_force_pulse_is_in_xfrc_applied_exactly_during_its_window_and_pushes_the_tool_its_way():
    force = np.array([30.0, -20.0, 40.0])
    env = ScaraTrackEnv(force_pulse=(0.05, 0.02, tuple(force)))
    wrist = env.model.body("wrist").id
    obs, _ = env.reset(seed=0)
    assert not env.data.xfrc_applied.any()
    scratch, jacp = mujoco.MjData(env.model), np.zeros((3, env.model.nv))
    for k in range(100):  # physics step k runs from k ms to k+1 ms
        obs, *_ = env.step(pd(obs)[0])
        on = 50 <= k < 70
        np.testing.assert_array_equal(env.data.xfrc_applied[wrist], [*force, 0, 0, 0] if on else np.zeros(6))
        assert np.count_nonzero(env.data.xfrc_applied) == (3 if on else 0)
        if k in (49, 50, 60, 69, 70):  # MuJoCo's generalised force of it equals Jᵀ F (mj_jac at the wrist COM)
            mujoco.mj_copyData(scratch, env.model, env.data)
            mujoco.mj_forward(env.model, scratch)
            with_force, qacc = scratch.qfrc_smooth.copy(), scratch.qacc.copy()
            tool_acc = _tool_acc(env.model, scratch)
            scratch.xfrc_applied[:] = 0.0
            mujoco.mj_forward(env.model, scratch)
            mujoco.mj_jac(env.model, scratch, jacp, None, scratch.xipos[wrist], wrist)
            np.testing.assert_allclose(with_force - scratch.qfrc_smooth, jacp.T @ force if on else 0.0,
                                       atol=1e-9)
            if on:  # the tool accelerates along the force: F · J M⁻¹ Jᵀ F > 0
                assert np.dot(tool_acc - _tool_acc(env.model, scratch), force) > 0.0
                assert not np.array_equal(qacc, scratch.qacc)


def _tool_acc(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The tool site's linear acceleration J q̈ + J̇ q̇ from MuJoCo (mj_objectAcceleration, world frame)."""
    acc = np.zeros(6)
    mujoco.mj_rnePostConstraint(model, data)
    mujoco.mj_objectAcceleration(model, data, mujoco.mjtObj.mjOBJ_SITE, model.site("tool").id, acc, 0)
    return acc[3:]


def test_the_vector_env_pushes_every_arm_in_its_own_xfrc_applied_row():
    venv = ScaraTrackVectorEnv(2, force_pulse=(0.0, 0.002, (10.0, 0.0, 0.0)))
    obs, _ = venv.reset(seed=0)
    wrist = venv.arm.model.body("wrist").id
    xfrc = venv.plant.batch.bind("xfrc_applied")
    venv.step(pd(obs))
    np.testing.assert_array_equal(xfrc[:, wrist, 0], [10.0, 10.0])
    venv.reset(options={"reset_mask": np.array([False, True])})  # arm 1 starts over, its push is again ahead
    assert xfrc[1].sum() == 0.0
    venv.step(pd(obs))
    venv.step(pd(obs))
    np.testing.assert_array_equal(xfrc[:, wrist, 0], [0.0, 10.0])


# ---- scenarios ----

def test_the_robustness_scenarios_are_described_data_outside_the_default():
    from scara_evals import cli

    assert cli.parse_args([]).scenarios == "report"
    for name in ROBUSTNESS_SCENARIOS:
        spec = SCENARIOS[name]
        assert spec.description and spec.mode == "inner"
        ScaraTrackEnv(**spec.env)  # valid kwargs
    assert SCENARIOS["latency"].env["torque_delay"] == 0.003
    assert SCENARIOS["randomized"].env["param_randomization"] == 0.2 and SCENARIOS["randomized"].seeds > 1
    assert SCENARIOS["pick_place_random"].env["trajectory"] == "random"


def test_a_disturbed_env_passes_both_env_checkers_and_goes_on_with_the_same_bits_after_pickle():
    import pickle

    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    kwargs = {"trajectory": short_path(), "hold_time": 0.5, "control_dt": 0.01, "torque_delay": 0.003,
              "torque_noise": 0.02, "param_randomization": 0.2, "force_pulse": (0.5, 0.2, (20.0, -10.0, 30.0)),
              "pick_place": "random"}
    check_env(ScaraTrackEnv(**kwargs), skip_render_check=True)
    sb3_check_env(ScaraTrackEnv(**kwargs))
    env = ScaraTrackEnv(**kwargs)
    obs, _ = env.reset(seed=2)
    for _ in range(200):
        obs, *_ = env.step(pd(obs)[0])
    clone = pickle.loads(pickle.dumps(env))
    o1, o2 = obs, obs.copy()
    for _ in range(200):
        o1, *_, i1 = env.step(pd(o1)[0])
        o2, *_, i2 = clone.step(pd(o2)[0])
        np.testing.assert_array_equal(o1, o2)
        assert i1["carrying"] == i2["carrying"]
