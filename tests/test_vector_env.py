"""The native vector env (vector_entry_point): identity with the single env arm by arm (under disturbances and
drives too), determinism, autoreset, seeding, spaces, per-arm options, rendering, pickling and bad input."""

import os
import pickle

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import scara_baselines  # noqa: E402
import scara_gym  # noqa: E402, F401
from scara_gym.drive import INDUSTRIAL, DriveRange  # noqa: E402
from scara_gym.env import ScaraTrackEnv  # noqa: E402
from scara_gym.tracking import DRIVE_INFO_KEYS, INFO_KEYS, OBSERVATION_SLICES  # noqa: E402
from scara_gym.vector_env import ScaraTrackVectorEnv  # noqa: E402

ENV_ID = "Scara-Track-v0"
S = OBSERVATION_SLICES


def _pd_actions(obs: np.ndarray, payload: float = 3.0) -> np.ndarray:
    """A stiff joint PD on the observed joint reference, with quill gravity compensation (N, 4) or (4,)."""
    obs = np.atleast_2d(obs).astype(np.float64)
    kp, kd = np.array([2000.0, 1000.0, 20000.0, 50.0]), np.array([200.0, 60.0, 2000.0, 2.0])
    tau = kp * (obs[:, S["q_ref"]] - obs[:, S["q"]]) + kd * (obs[:, S["qd_ref"]] - obs[:, S["qd"]])
    tau[:, 2] -= (3.0 + payload) * 9.81
    return (tau / np.array([100.0, 50.0, 300.0, 10.0])).astype(np.float32)


def _single_run(kwargs: dict, seed: int, steps: int, options=None):
    env = ScaraTrackEnv(**kwargs)
    obs, info = env.reset(seed=seed, options=options)
    out = [(obs, 0.0, False, False, info)]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(_pd_actions(obs)[0])
        out.append((obs, r, term, trunc, info))
        if term or trunc:
            break
    return out


def _vector_run(kwargs: dict, n: int, seed: int, steps: int, options=None, **vec):
    venv = ScaraTrackVectorEnv(n, **vec, **kwargs)
    obs, info = venv.reset(seed=seed, options=options)
    out = [(obs, np.zeros(n), np.zeros(n, bool), np.zeros(n, bool), info)]
    for _ in range(steps):
        obs, r, term, trunc, info = venv.step(_pd_actions(obs))
        out.append((obs, r, term, trunc, info))
    return out


def _until_an_arm_ends(venv, action):
    """Step ``venv`` with ``action`` until an arm terminates; that step's (obs, reward, term, trunc, info)."""
    for _ in range(10_000):
        out = venv.step(action)
        if out[2].any():
            return out
    raise AssertionError("no arm terminated")


def _assert_arm_equals(single, vector, arm: int, rtol: float = 0.0):
    """Arm ``arm`` of the vector run equals the single run: obs and info bitwise, the reward (an exp of the
    error, which numpy's SIMD loop may round 1 ulp apart from libm's) within ``rtol``."""
    for k, ((o1, r1, t1, u1, i1), (o2, r2, t2, u2, i2)) in enumerate(zip(single, vector, strict=False)):
        np.testing.assert_array_equal(o1, o2[arm], err_msg=f"obs at step {k}")
        assert (t1, u1) == (bool(t2[arm]), bool(u2[arm])), k
        assert r1 == pytest.approx(float(r2[arm]), rel=rtol, abs=0.0), k
        for key, _ in INFO_KEYS:
            a, b = i1[key], i2[key][arm]
            if key.startswith("reward"):
                assert a == pytest.approx(float(b), rel=rtol, abs=1e-300), (k, key)
            elif isinstance(a, np.ndarray):
                np.testing.assert_array_equal(a, b, err_msg=f"{key} at step {k}")
            else:
                assert a == b, (k, key, a, b)


CASES = {
    "report": {},
    "random-paths-payload-friction": {"trajectory": "random", "payload_range": (0.0, 5.0),
                                      "friction_range": (0.8, 1.2), "init_noise": 1e-3},
    "noise-window-10ms": {"position_noise": 1e-5, "velocity_noise": 1e-4, "window": 2.0, "control_dt": 0.01},
}


@pytest.mark.parametrize("case", CASES)
def test_each_arm_is_the_single_env_with_its_seed(case):
    kwargs, n, seed, steps = CASES[case], 3, 40, 300
    vector = _vector_run(kwargs, n, seed, steps)
    for arm in range(n):
        single = _single_run(kwargs, seed + arm, steps)
        _assert_arm_equals(single, vector[:len(single)], arm, rtol=1e-12)


def test_each_arm_equals_the_single_env_with_a_batched_inner_controller():
    kwargs = {"control_dt": 0.005, "residual_scale": 0.02, "payload_range": (1.0, 5.0)}
    n, seed, steps = 3, 7, 200
    venv = ScaraTrackVectorEnv(n, inner_controller=scara_baselines.make("adaptive"), **kwargs)
    obs, _ = venv.reset(seed=seed)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, n, 4)).astype(np.float32)
    vec = [venv.step(a) for a in actions]
    for arm in range(n):
        env = ScaraTrackEnv(inner_controller=scara_baselines.make("adaptive"), **kwargs)
        env.reset(seed=seed + arm)
        for k in range(steps):
            o1, r1, *_, i1 = env.step(actions[k, arm])
            o2, r2, *_, i2 = vec[k]
            np.testing.assert_allclose(o1, o2[arm], rtol=1e-12, atol=0, err_msg=f"arm {arm} step {k}")
            np.testing.assert_allclose(i1["tau"], i2["tau"][arm], rtol=1e-12, atol=1e-12)
            assert r1 == pytest.approx(r2[arm], rel=1e-12)


def test_per_arm_reset_options_equal_the_single_env_with_those_options():
    payloads = [0.0, 2.5, 6.0]
    vector = _vector_run({}, 3, 0, 100, options={"payload_mass": payloads})
    for arm, payload in enumerate(payloads):
        assert vector[0][4]["payload_mass"][arm] == payload
        _assert_arm_equals(_single_run({}, arm, 100, {"payload_mass": payload}), vector, arm, rtol=1e-12)


def test_same_seed_same_bits_and_after_pickle():
    kwargs = {"trajectory": "random", "payload_range": (1.0, 5.0), "position_noise": 1e-5, "velocity_noise": 1e-4}
    a, b = _vector_run(kwargs, 4, 3, 150), _vector_run(kwargs, 4, 3, 150)
    for (o1, r1, *_), (o2, r2, *_) in zip(a, b, strict=True):
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
    assert not np.array_equal(a[-1][0][0], a[-1][0][1])  # the arms got different seeds
    _assert_goes_on_after_pickle(ScaraTrackVectorEnv(2, **kwargs), 9, 50, 100, ())


def _assert_goes_on_after_pickle(venv, seed: int, before: int, after: int, keys) -> None:
    """``venv`` and its pickled copy, taken after ``before`` PD steps, give the same bits for ``after`` more steps
    (observations, rewards and the info ``keys``)."""
    obs, _ = venv.reset(seed=seed)
    for _ in range(before):
        obs, *_ = venv.step(_pd_actions(obs))
    clone = pickle.loads(pickle.dumps(venv))
    o1, o2 = obs, obs.copy()
    for k in range(after):
        o1, r1, *_, i1 = venv.step(_pd_actions(o1))
        o2, r2, *_, i2 = clone.step(_pd_actions(o2))
        np.testing.assert_array_equal(o1, o2, err_msg=f"obs at step {k}")
        np.testing.assert_array_equal(r1, r2)
        for key in keys:
            np.testing.assert_array_equal(i1[key], i2[key], err_msg=f"{key} at step {k}")


def test_make_vec_uses_the_vector_entry_point_and_passes_every_kwarg():
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", control_dt=0.01,
                        payload_range=(1.0, 2.0), position_scale=0.002)
    assert isinstance(venv.unwrapped, ScaraTrackVectorEnv)
    assert venv.unwrapped.dt == 0.01 and venv.metadata["render_fps"] == 50
    assert venv.unwrapped.arm.tracking.position_scale == 0.002
    obs, info = venv.reset(seed=0)
    assert obs.shape == (2, 41) and obs.dtype == np.float32 and venv.observation_space.contains(obs)
    assert venv.single_observation_space == ScaraTrackEnv().observation_space
    assert venv.action_space.shape == (2, 4) and venv.single_action_space.shape == (4,)
    assert set(k for k in info if not k.startswith("_")) == {k for k, _ in INFO_KEYS}
    assert all(info["_" + k].all() for k, _ in INFO_KEYS)
    assert 1.0 <= info["payload_mass"].min() and info["payload_mass"].max() <= 2.0


def test_next_step_autoreset_returns_the_first_observation_with_zero_reward():
    venv = ScaraTrackVectorEnv(2, max_position_error=2e-4, payload_mass=6.0)
    obs, info0 = venv.reset(seed=1)
    zero = np.zeros((2, 4), np.float32)
    ended_at = None
    for k in range(200):
        obs, r, term, trunc, info = venv.step(zero)
        if term.any():
            ended_at = k
            assert info["termination"][term][0] == "position_error"
            break
    assert ended_at is not None
    arm = int(np.flatnonzero(term)[0])
    obs2, r2, term2, trunc2, info2 = venv.step(np.full((2, 4), 2.0, np.float32))  # the ended arm's is ignored
    assert r2[arm] == 0.0 and not term2[arm] and not trunc2[arm]
    assert info2["t"][arm] == 0.0 and info2["clip_count"][arm] == 0
    fresh = ScaraTrackVectorEnv(2, max_position_error=2e-4, payload_mass=6.0).reset(seed=1)[0]
    np.testing.assert_array_equal(obs2[arm], fresh[arm])  # the path and payload are fixed: the same start


def test_disabled_autoreset_holds_ended_arms_until_a_masked_reset():
    venv = ScaraTrackVectorEnv(2, autoreset_mode="disabled", max_position_error=2e-4, payload_mass=6.0)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.DISABLED
    venv.reset(seed=1)
    zero = np.zeros((2, 4), np.float32)
    obs, r, term, trunc, info = _until_an_arm_ends(venv, zero)
    arm = int(np.flatnonzero(term)[0])
    t_end = info["t"][arm]
    obs2, r2, term2, _, info2 = venv.step(zero)
    assert info2["t"][arm] == t_end and r2[arm] == 0.0 and not term2[arm]  # stands still
    mask = np.zeros(2, bool)
    mask[arm] = True
    other = 1 - arm
    t_other = info2["t"][other]
    obs3, info3 = venv.reset(options={"reset_mask": mask})
    assert info3["t"][arm] == 0.0 and info3["t"][other] == t_other


def test_reset_seeding_conventions():
    venv = ScaraTrackVectorEnv(3, trajectory="random")
    a, _ = venv.reset(seed=5)
    b, _ = venv.reset(seed=[5, 6, 7])
    np.testing.assert_array_equal(a, b)
    c, _ = venv.reset(seed=[7, 6, 5])
    np.testing.assert_array_equal(c[0], a[2])
    d, _ = venv.reset()  # unseeded: each arm's generator goes on
    assert not np.array_equal(d, a)
    with pytest.raises(ValueError, match="one seed per arm"):
        venv.reset(seed=[1, 2])


def test_rgb_array_renders_arm_0():
    venv = ScaraTrackVectorEnv(2, render_mode="rgb_array", width=96, height=72)
    obs, _ = venv.reset(seed=0)
    for _ in range(20):
        obs, *_ = venv.step(_pd_actions(obs))
    frame = venv.render()
    assert frame.shape == (72, 96, 3) and frame.std() > 1.0
    venv.close()


@pytest.mark.parametrize("kwargs, match", [
    ({"control_dt": 0.0015}, "control_dt"), ({"payload_range": (3.0, 1.0)}, "payload_range"),
    ({"reward_weights": {"speed": 1.0}}, "reward_weights"), ({"render_mode": "human"}, "human"),
    ({"inner_controller": type("PerArm", (), {"reset": lambda s, t: None, "__call__": lambda s, t, q, qd: q})()},
     "batched inner controller"),
])
def test_bad_kwargs_are_refused_like_the_single_env(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ScaraTrackVectorEnv(2, **kwargs)


@pytest.mark.parametrize("num_envs", [0, -1, 2.5, True, "4"])
def test_bad_num_envs(num_envs):
    with pytest.raises(ValueError, match="num_envs"):
        ScaraTrackVectorEnv(num_envs)


def test_bad_actions_and_options_raise_before_anything_changes():
    venv = ScaraTrackVectorEnv(2)
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((2, 4)))
    obs, info = venv.reset(seed=0)
    for bad in (np.zeros(4), np.zeros((3, 4)), np.full((2, 4), np.nan), "go"):
        with pytest.raises(ValueError, match="action"):
            venv.step(bad)
    with pytest.raises(ValueError, match="one value per arm"):
        venv.reset(options={"payload_mass": [1.0, 2.0, 3.0]})
    with pytest.raises(ValueError, match="unknown reset options"):
        venv.reset(options={"payload": 1.0})
    obs2, *_ = venv.step(_pd_actions(obs))  # still usable
    assert np.isfinite(obs2).all()


def test_laws_on_numpy_columns_equal_the_per_arm_float_form():
    """Above 4 arms a law runs on (N,) columns, below on each arm's floats: the same formula, the same bits."""
    kwargs = {"control_dt": 0.005, "payload_range": (1.0, 5.0)}
    n, seed, steps = 6, 3, 60
    for name in ("pd_gravity", "inverse_dynamics", "robust", "os_inverse_dynamics"):
        venv = ScaraTrackVectorEnv(n, inner_controller=scara_baselines.make(name), **kwargs)
        venv.reset(seed=seed)
        vec = [venv.step(np.zeros((n, 4), np.float32)) for _ in range(steps)]
        for arm in (0, n - 1):
            env = ScaraTrackEnv(inner_controller=scara_baselines.make(name), **kwargs)
            env.reset(seed=seed + arm)
            for k in range(steps):
                o1, *_, i1 = env.step(np.zeros(4, np.float32))
                np.testing.assert_array_equal(i1["tau"], vec[k][4]["tau"][arm], err_msg=f"{name} arm {arm} step {k}")
                np.testing.assert_array_equal(o1, vec[k][0][arm])


def test_the_first_reset_resets_every_arm():
    venv = ScaraTrackVectorEnv(2)
    with pytest.raises(ValueError, match="first reset"):
        venv.reset(seed=0, options={"reset_mask": np.array([True, False])})
    venv.reset(seed=0)  # still usable


@pytest.mark.parametrize("seed", [1.5, [0, "a"], [0, -1], "7", [True, 1]])
def test_bad_seeds_are_refused_before_any_arm_changes(seed):
    venv = ScaraTrackVectorEnv(2, window=1.0)  # each reset draws its window's start from the arm's generator
    first, _ = venv.reset(seed=4)
    with pytest.raises(ValueError, match="seed"):
        venv.reset(seed=seed)
    again, _ = venv.reset()  # no arm was re-seeded by the refused call: the generators go on as after seed=4
    assert not np.array_equal(again, first)
    expected = ScaraTrackVectorEnv(2, window=1.0)
    expected.reset(seed=4)
    np.testing.assert_array_equal(again, expected.reset()[0])


def test_an_arm_standing_still_keeps_its_last_outcome():
    """Disabled autoreset: an ended arm earns nothing, keeps its termination and its last noisy measurement."""
    venv = ScaraTrackVectorEnv(2, autoreset_mode="disabled", max_position_error=2e-4, payload_mass=6.0,
                               position_noise=1e-3, velocity_noise=1e-3)
    venv.reset(seed=1)
    zero = np.zeros((2, 4), np.float32)
    obs, r, term, trunc, info = _until_an_arm_ends(venv, zero)
    arm = int(np.flatnonzero(term)[0])
    obs2, r2, _, _, info2 = venv.step(zero)
    np.testing.assert_array_equal(obs2[arm], obs[arm])  # the same (noisy) observation, not the true state
    assert not np.array_equal(obs2[arm][S["q"]], info2["q_true"][arm].astype(np.float32))
    assert info2["termination"][arm] == "position_error"
    assert r2[arm] == 0.0 and info2["reward_position"][arm] == 0.0 and info2["reward_orientation"][arm] == 0.0


def _short_path():
    """Five stop points 1.5 s apart: picks and places inside a few seconds."""
    from scara_gym.trajectory import Trajectory

    pts = np.array([[0.5, -0.4, 0.2, 0.0], [0.6, 0.0, 0.3, 0.5], [0.4, 0.3, 0.2, 0.0], [0.3, -0.2, 0.4, 0.3],
                    [0.5, -0.4, 0.2, 0.0]])
    return Trajectory(pts, ["stop"] * 5, 1.5, 0.7)


#: Every disturbance at once (scara_gym.disturbances), on a 6.5 s episode at 10 ms control.
DISTURBED = {"trajectory": _short_path(), "hold_time": 0.5, "control_dt": 0.01, "payload_range": (1.0, 4.0),
             "torque_delay": 0.003, "torque_noise": 0.02, "param_randomization": 0.2,
             "force_pulse": (0.5, 0.2, (20.0, -10.0, 30.0)), "pick_place": "random"}


def test_each_arm_is_the_single_env_with_its_seed_under_every_disturbance():
    n, seed, steps = 3, 4, 650
    vector = _vector_run(DISTURBED, n, seed, steps)
    carrying = np.array([info["carrying"] for *_, info in vector])
    assert carrying.any(axis=0).all() and (~carrying).any(axis=0).all()  # every arm picks and places
    assert vector[-1][3].all()  # the episode ran whole
    for arm in range(n):
        single = _single_run(DISTURBED, seed + arm, steps)
        assert len(single) == steps + 1
        _assert_arm_equals(single, vector, arm, rtol=1e-12)


def test_each_arm_equals_the_single_env_under_disturbances_with_a_batched_inner_controller():
    kwargs = {**DISTURBED, "residual_scale": 0.02}
    n, seed, steps = 3, 11, 300
    venv = ScaraTrackVectorEnv(n, inner_controller=scara_baselines.make("inverse_dynamics"), **kwargs)
    venv.reset(seed=seed)
    actions = np.random.default_rng(1).uniform(-1, 1, (steps, n, 4)).astype(np.float32)
    vec = [venv.step(a) for a in actions]
    for arm in range(n):
        env = ScaraTrackEnv(inner_controller=scara_baselines.make("inverse_dynamics"), **kwargs)
        env.reset(seed=seed + arm)
        for k in range(steps):
            o1, *_, i1 = env.step(actions[k, arm])
            np.testing.assert_array_equal(o1, vec[k][0][arm], err_msg=f"arm {arm} step {k}")
            np.testing.assert_array_equal(i1["tau"], vec[k][4]["tau"][arm])
            assert i1["carrying"] == vec[k][4]["carrying"][arm]


def test_an_arm_reset_alone_under_disturbances_equals_the_single_env_reset_then():
    """Arm 1 starts a new episode at step 120 (reset_mask; its generator goes on): from then on the arms are
    driven apart (their own delay FIFO counts, noise rows, pulse windows and pick times)."""
    n, seed = 2, 8
    venv = ScaraTrackVectorEnv(n, **DISTURBED)
    obs, _ = venv.reset(seed=seed)
    singles = [ScaraTrackEnv(**DISTURBED) for _ in range(n)]
    s_obs = [env.reset(seed=seed + i)[0] for i, env in enumerate(singles)]
    for k in range(300):
        if k == 120:
            obs, _ = venv.reset(options={"reset_mask": np.array([False, True])})
            s_obs[1], _ = singles[1].reset()
            np.testing.assert_array_equal(obs[1], s_obs[1])
        obs, _, _, _, info = venv.step(_pd_actions(obs))
        for i, env in enumerate(singles):
            s_obs[i], _, _, _, s_info = env.step(_pd_actions(s_obs[i])[0])
            np.testing.assert_array_equal(obs[i], s_obs[i], err_msg=f"arm {i} step {k}")
            np.testing.assert_array_equal(info["tau"][i], s_info["tau"])
    assert venv.plant.channel._together is None


def test_a_disturbed_vector_env_goes_on_with_the_same_bits_after_pickle():
    venv = ScaraTrackVectorEnv(2, **DISTURBED)
    obs, _ = venv.reset(seed=3)
    for _ in range(160):  # past the force pulse and the first stop point
        obs, *_ = venv.step(_pd_actions(obs))
    clone = pickle.loads(pickle.dumps(venv))
    o1, o2 = obs, obs.copy()
    for _ in range(200):
        o1, r1, *_, i1 = venv.step(_pd_actions(o1))
        o2, r2, *_, i2 = clone.step(_pd_actions(o2))
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(i1["carrying"], i2["carrying"])
    np.testing.assert_array_equal(venv.plant.batch.expanded("dof_armature"), clone.plant.batch.expanded("dof_armature"))


# ---- drives (issue 26): every preset and a drive_range, arm for arm ----

#: Two drives of industrial's structure apart in friction, stiffness, encoder bits and observation delay.
DRIVE_RANGE = DriveRange(
    INDUSTRIAL.replace(coulomb=(1.5, 0.8, 5.0, 0.15), static=(2.0, 1.0, 6.5, 0.2), stiffness=(2.0e4, 5.0e3),
                       encoder_bits=(16, 16, 16, 16), observation_delay=0),
    INDUSTRIAL.replace(encoder_bits=(20, 20, 20, 20), observation_delay=3))
DRIVES = {"industrial": {"drive": "industrial"}, "worn": {"drive": "worn"}, "range": {"drive_range": DRIVE_RANGE}}
#: the inner controller of the drive cases (gains a motor-side loop keeps stable on the elastic joints)
DRIVE_GAINS = {"kd": (30, 30, 250, 100), "kp": (225, 225, 2000, 1250)}


def _assert_drive_infos_equal(single, vector, arm: int) -> None:
    """The drawn drive of the single run (info["drive_friction"], ["drive_gain_error"]) is arm ``arm``'s."""
    for k, ((*_, i1), (*_, i2)) in enumerate(zip(single, vector, strict=False)):
        for key in DRIVE_INFO_KEYS:
            np.testing.assert_array_equal(i1[key], i2[key][arm], err_msg=f"{key} at step {k}")


@pytest.mark.parametrize("case", DRIVES)
def test_each_arm_is_the_single_env_with_its_seed_under_a_drive(case):
    """A stiff PD on the observation (the encoders' delayed motor-side reading) at 1 ms: obs, rewards and infos
    (the drawn drive's too) bit for bit, arm i seeded s + i; each arm draws its own drive."""
    kwargs, n, seed, steps = {**DRIVES[case], "hold_time": 0.0, "window": 0.4}, 3, 21, 400
    vector = _vector_run(kwargs, n, seed, steps)
    assert len({float(f) for f in vector[0][4]["drive_friction"]}) == n  # each arm drew its own drive
    for arm in range(n):
        single = _single_run(kwargs, seed + arm, steps)
        assert len(single) == steps + 1 and not single[-1][2]  # it ran whole, no termination
        _assert_arm_equals(single, vector, arm, rtol=1e-12)
        _assert_drive_infos_equal(single, vector, arm)


@pytest.mark.parametrize("case", DRIVES)
def test_each_arm_equals_the_single_env_under_a_drive_with_an_inner_controller(case):
    """inverse_dynamics at every physics step (2 ms control) on the encoders' delayed motor-side reading, random
    residuals: obs and infos bit for bit, arm i seeded s + i."""
    kwargs = {**DRIVES[case], "hold_time": 0.0, "window": 0.6, "control_dt": 0.002, "residual_scale": 0.02}
    n, seed, steps = 3, 13, 300
    venv = ScaraTrackVectorEnv(n, inner_controller=scara_baselines.make("inverse_dynamics", **DRIVE_GAINS), **kwargs)
    obs, info = venv.reset(seed=seed)
    actions = np.random.default_rng(2).uniform(-1, 1, (steps, n, 4)).astype(np.float32)
    vector = [(obs, np.zeros(n), np.zeros(n, bool), np.zeros(n, bool), info)] + [venv.step(a) for a in actions]
    for arm in range(n):
        env = ScaraTrackEnv(inner_controller=scara_baselines.make("inverse_dynamics", **DRIVE_GAINS), **kwargs)
        obs, info = env.reset(seed=seed + arm)
        single = [(obs, 0.0, False, False, info)]
        for k in range(steps):
            single.append(env.step(actions[k, arm]))
            if single[-1][2] or single[-1][3]:
                break
        # (under the range, arm 0 draws a 3 ms observation delay and loses the path at step 174, position_error:
        # the identity then covers its termination too)
        assert len(single) > 150, single[-1][4]["termination"]
        _assert_arm_equals(single, vector, arm, rtol=1e-12)
        _assert_drive_infos_equal(single, vector, arm)


def test_a_vector_env_under_a_preset_goes_on_with_the_same_bits_after_pickle():
    _assert_goes_on_after_pickle(ScaraTrackVectorEnv(2, drive="industrial"), 3, 60, 150,
                                 ("q_true", "qd_true", "tau", *DRIVE_INFO_KEYS))


SAME_STEP_KWARGS = {"window": 0.1, "control_dt": 0.01, "payload_range": (0.0, 6.0), "max_position_error": 0.002,
                    "position_noise": 1e-5}


def _final_obs_equal(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype == object and all(
        (x is None and y is None) or (x is not None and y is not None and np.array_equal(x, y))
        for x, y in zip(a, b, strict=True))


def test_same_step_autoreset_equals_gymnasiums_sync_vector_env_over_single_envs():
    """The oracle: Gymnasium's SyncVectorEnv(autoreset_mode=SAME_STEP) over single envs, seeded alike — the same
    obs, rewards, flags, info, final_obs and final_info (keys, masks, dtypes, values) at every step."""
    from gymnasium.vector import AutoresetMode, SyncVectorEnv

    n = 3
    venv = ScaraTrackVectorEnv(n, autoreset_mode="same_step", **SAME_STEP_KWARGS)
    sync = SyncVectorEnv([lambda: ScaraTrackEnv(**SAME_STEP_KWARGS) for _ in range(n)],
                         autoreset_mode=AutoresetMode.SAME_STEP)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    obs, _ = venv.reset(seed=4)
    np.testing.assert_array_equal(obs, sync.reset(seed=4)[0])
    rng = np.random.default_rng(0)
    ends = {"terminated": 0, "truncated": 0, "some_arms": 0}
    for k in range(60):
        action = _pd_actions(obs) + rng.normal(0.0, 0.3, (n, 4)).astype(np.float32)  # some windows end early
        mine, theirs = venv.step(action), sync.step(action)
        for a, b, what in zip(mine[:4], theirs[:4], ("obs", "reward", "terminated", "truncated"), strict=True):
            np.testing.assert_array_equal(a, b, err_msg=f"{what} at step {k}")
        info, oracle = mine[4], theirs[4]
        assert set(info) == set(oracle), k
        ended = mine[2] | mine[3]
        ends["terminated"] += int(mine[2].sum())
        ends["truncated"] += int(mine[3].sum())
        ends["some_arms"] += int(0 < ended.sum() < n)
        for key in oracle:
            if key == "final_obs":
                assert _final_obs_equal(info[key], oracle[key]), k
            elif key == "final_info":
                assert set(info[key]) == set(oracle[key])
                for sub, value in oracle[key].items():
                    assert info[key][sub].dtype == value.dtype, (k, sub)
                    np.testing.assert_array_equal(info[key][sub], value, err_msg=f"final_info[{sub}] at step {k}")
            else:
                np.testing.assert_array_equal(info[key], oracle[key], err_msg=f"{key} at step {k}")
        assert ("final_obs" in info) == bool(ended.any()), k
        obs = mine[0]
    assert ends["terminated"] and ends["truncated"] and ends["some_arms"], ends  # every case met


def test_a_cleanrl_loop_bootstraps_from_final_obs_under_same_step():
    """CleanRL's off-policy loop on the native vector env: at a truncation the transition's next observation is
    ``infos["final_obs"][i]``. Every stored transition then advances the path by one control period (phase + dt /
    duration), the truncated ones too; the returned observation after an end is a new episode's."""
    n, dt = 4, 0.01
    kwargs = {"trajectory": "report", "hold_time": 0.0, "window": 0.05, "control_dt": dt}
    duration = ScaraTrackEnv(**kwargs).settings.trajectory.duration
    envs = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode="same_step",
                        **kwargs)
    rng, gamma, w = np.random.default_rng(1), 0.95, np.linspace(-1.0, 1.0, 41)
    obs, _ = envs.reset(seed=7)
    buffer, truncations_seen = [], 0
    for _ in range(25):
        actions = rng.uniform(-0.05, 0.05, (n, 4)).astype(np.float32)
        next_obs, rewards, terminations, truncations, infos = envs.step(actions)
        real_next_obs = next_obs.copy()
        for idx, trunc in enumerate(truncations):
            if trunc:
                real_next_obs[idx] = infos["final_obs"][idx]
                truncations_seen += 1
        target = rewards + gamma * (1.0 - terminations) * (real_next_obs @ w)  # a linear critic's TD target
        buffer.append((obs, real_next_obs, rewards, terminations, target))
        obs = next_obs
    assert truncations_seen >= n
    phase = S["phase"].start
    for o, o_next, _, term, target in buffer:
        assert not term.any() and np.isfinite(target).all()
        np.testing.assert_allclose(o_next[:, phase] - o[:, phase], dt / duration, rtol=1e-3)
    assert any(not np.allclose(o2[:, phase] - o1[:, phase], dt / duration, rtol=1e-3)
               for (o1, *_), (o2, *_) in zip(buffer, buffer[1:], strict=False))  # next_obs itself jumps to a new window
