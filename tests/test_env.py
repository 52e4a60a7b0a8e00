"""Scara-Track-v0: checkers, determinism, physics agreement, rendering, vectorisation, bad input."""

import os
import pickle

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from gymnasium.utils.env_checker import check_env as gym_check_env  # noqa: E402

import scara_baselines  # noqa: E402
import scara_gym  # noqa: E402, F401
from scara_gym import dynamics  # noqa: E402
from scara_gym.env import INFO_KEYS, OBSERVATION_PARTS, REFERENCE_PARTS, ScaraTrackEnv  # noqa: E402
from scara_gym.trajectory import Trajectory  # noqa: E402

ENV_ID = "Scara-Track-v0"


def _hold_policy(env):
    """Gravity compensation of the quill only: keeps the episode alive without being a controller under test."""
    p = env.unwrapped.params.with_payload(env.unwrapped.payload_mass)
    g3 = -dynamics.gravity(np.zeros(4), p)[2]
    return np.array([0.0, 0.0, -g3 / p.effort_limits[2], 0.0], dtype=np.float32)


@pytest.mark.parametrize("control_dt", [0.001, 0.01])
def test_gymnasium_checker(control_dt):
    env = gym.make(ENV_ID, control_dt=control_dt)
    gym_check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("control_dt", [0.001, 0.01])
def test_stable_baselines3_checker(control_dt):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    sb3_check_env(ScaraTrackEnv(control_dt=control_dt), warn=True)


def test_registered_through_the_package_prefix():
    env = gym.make("scara_gym:Scara-Track-v0")
    assert isinstance(env.unwrapped, ScaraTrackEnv)


def test_observation_structure_and_info_keys():
    env = gym.make(ENV_ID)
    obs, info = env.reset(seed=0)
    u = env.unwrapped
    assert obs.dtype == np.float32 and obs.shape == (sum(n for _, n, _ in OBSERVATION_PARTS),)
    assert list(u.observation_structure) == [name for name, _, _ in OBSERVATION_PARTS]
    assert set(info) == {k for k, _ in INFO_KEYS}
    parts = u.observation_parts(obs)
    np.testing.assert_allclose(parts["q"], info["q"], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(parts["x_ref"], info["x_ref"], rtol=1e-6, atol=1e-7)
    ref = {name: info["reference"][a:b] for name, a, b in REFERENCE_PARTS}
    x, xd, xdd = u.task.trajectory.sample(0.0)
    np.testing.assert_array_equal(ref["x_ref"], x)
    np.testing.assert_array_equal(ref["xd_ref"], xd)
    # the episode starts on the reference at rest
    np.testing.assert_allclose(info["x"], x, atol=1e-12)
    assert info["position_error"] < 1e-12 and info["t"] == 0.0


def test_reward_terms_sum_to_the_reward_and_are_bounded():
    env = gym.make(ENV_ID, reward_weights={"position": 2.0, "orientation": 0.5, "effort": 0.1})
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(200):
        obs, r, term, trunc, info = env.step(rng.uniform(-1.2, 1.2, 4).astype(np.float32))
        assert r == info["reward_position"] + info["reward_orientation"] + info["reward_effort"]
        assert 0.0 <= info["reward_position"] <= 2.0 and 0.0 <= info["reward_orientation"] <= 0.5
        assert -0.1 <= info["reward_effort"] <= 0.0
        assert isinstance(r, float) and isinstance(term, bool) and isinstance(trunc, bool)
        if term or trunc:
            break


def test_out_of_range_actions_are_clipped_and_counted():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([2.0, -3.0, 0.0, 0.5], dtype=np.float32))
    assert info["clipped"] == 2 and info["clip_count"] == 2
    np.testing.assert_allclose(info["tau"][:2], [100.0, -50.0])
    _, _, _, _, info = env.step(np.array([1.5, 0.0, 0.0, 0.0], dtype=np.float32))
    assert info["clipped"] == 1 and info["clip_count"] == 3


def _pd(env, info):
    """A stiff joint PD on the env's joint reference with quill gravity compensation (a test helper)."""
    ref = info["reference"]
    eff = env.unwrapped.params.effort
    kp, kd = np.array([2000.0, 1000.0, 20000.0, 50.0]), np.array([200.0, 60.0, 2000.0, 2.0])
    tau = kp * (ref[12:16] - info["q"]) + kd * (ref[16:20] - info["qd"])
    tau[2] -= (env.unwrapped.params.quill_mass + env.unwrapped.params.wrist_mass + info["payload_mass"]) * 9.81
    return (tau / eff).astype(np.float32)


def _rollout(env, n, seed, policy=None):
    obs, info = env.reset(seed=seed)
    out = [(obs.copy(), None, dict(info))]
    for _ in range(n):
        a = policy(obs, info) if policy else _pd(env, info)
        obs, r, term, trunc, info = env.step(a)
        out.append((obs.copy(), r, dict(info)))
        if term or trunc:
            break
    return out


def _same(a, b):
    assert len(a) == len(b)
    for (o1, r1, i1), (o2, r2, i2) in zip(a, b, strict=True):
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2
        for k in i1:
            np.testing.assert_array_equal(i1[k], i2[k])


RANDOMISED = {"payload_range": (1.0, 5.0), "friction_range": (0.8, 1.2), "init_noise": 1e-3,
              "position_noise": 1e-5, "velocity_noise": 1e-4}


#: the same randomisation without measurement noise (the observation then reuses the true pose)
NOISELESS = {k: v for k, v in RANDOMISED.items() if not k.endswith("_noise") or k == "init_noise"}


@pytest.mark.parametrize("kwargs", [RANDOMISED, NOISELESS], ids=["noise", "no-noise"])
def test_same_seed_same_bits_over_2000_steps(kwargs):
    env1, env2 = gym.make(ENV_ID, **kwargs), gym.make(ENV_ID, **kwargs)
    a, b = _rollout(env1, 2000, seed=3), _rollout(env2, 2000, seed=3)
    assert len(a) == 2001
    _same(a, b)
    c = _rollout(env1, 50, seed=4)
    assert c[0][2]["payload_mass"] != a[0][2]["payload_mass"]
    assert not np.array_equal(c[5][0], a[5][0])


def test_pickle_round_trip_continues_bit_identically():
    env = ScaraTrackEnv(**RANDOMISED)
    first = _rollout(env, 300, seed=5)
    clone = pickle.loads(pickle.dumps(env))
    info_a = info_b = first[-1][2]
    rest_a, rest_b = [], []
    for _ in range(700):
        rest_a.append(env.step(_pd(env, info_a)))
        rest_b.append(clone.step(_pd(clone, info_b)))
        info_a, info_b = rest_a[-1][4], rest_b[-1][4]
    for (o1, r1, t1, u1, i1), (o2, r2, t2, u2, i2) in zip(rest_a, rest_b, strict=True):
        np.testing.assert_array_equal(o1, o2)
        assert (r1, t1, u1) == (r2, t2, u2)
        np.testing.assert_array_equal(i1["q"], i2["q"])
    # and a fresh env pickled before its first reset replays the same episode
    fresh = pickle.loads(pickle.dumps(ScaraTrackEnv(**RANDOMISED)))
    _same(first, _rollout(fresh, 300, seed=5))


def _kernel_signatures() -> int:
    """How many (kernel, argument types) numba holds compiled or loaded in this process: numba's own record."""
    import sys

    kernels = {id(v): v for name, mod in list(sys.modules.items()) if name.startswith(("scara_gym", "scara_baselines"))
               for v in vars(mod).values() if hasattr(v, "signatures") and hasattr(v, "stats")}
    return sum(len(k.signatures) for k in kernels.values())


@pytest.mark.parametrize("kwargs", [{}, {"drive": "industrial"}], ids=["ideal", "industrial"])
def test_an_unpickled_env_steps_on_the_kernels_already_loaded(kwargs):
    """A pickle restores numpy arrays writable; the read-only ones the kernels read (the reference rows, the task's
    and the dynamics' constants, the path's points) come back read-only, so the clone needs no new compile."""
    env = gym.make(ENV_ID, inner_controller=scara_baselines.make("inverse_dynamics"), **kwargs).unwrapped
    _rollout(env, 5, seed=1)
    before = _kernel_signatures()
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(5):
        clone.step(np.zeros(4, dtype=np.float32))
    clone.reset(seed=2)
    assert _kernel_signatures() == before
    for a in (clone.episode.reference, clone.tracking.constants, dynamics.constants(clone.params),
              clone.settings.trajectory.points):
        assert not a.flags.writeable


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_env_is_deterministic(mode):
    def run():
        venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode, payload_range=(1.0, 5.0))
        obs, _ = venv.reset(seed=11)
        hold = np.tile(_hold_policy(gym.make(ENV_ID)), (2, 1))
        trace = [obs]
        for _ in range(100):
            obs, r, term, trunc, info = venv.step(hold + np.float32(0.01) * obs[:, :4])
            trace.append(obs)
        venv.close()
        return np.array(trace), info

    (a, info), (b, _) = run(), run()
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a[:, 0], a[:, 1])  # the two sub-envs got different seeds / payloads
    assert info["payload_mass"].shape == (2,)


def test_stable_baselines3_vec_envs():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    for cls, kw in ((DummyVecEnv, {}), (SubprocVecEnv, {"start_method": "forkserver"})):
        venv = make_vec_env("scara_gym:" + ENV_ID, n_envs=2, seed=0, vec_env_cls=cls, vec_env_kwargs=kw,
                            env_kwargs={"control_dt": 0.01})
        obs = venv.reset()
        assert obs.shape == (2, 41)
        obs, r, done, infos = venv.step(np.zeros((2, 4), dtype=np.float32))
        assert r.shape == (2,) and len(infos) == 2
        venv.close()


def test_computed_torque_with_the_exact_model_tracks_the_report_path():
    """u = B(q)(q̈_d + K_D ė + K_P e) + n(q, q̇) with the true model: env, model and reference agree."""
    env = gym.make(ENV_ID, payload_mass=3.0)
    obs, info = env.reset(seed=0)
    u = env.unwrapped
    p = u.params.with_payload(3.0)
    eff = p.effort
    kp, kd = 400.0, 40.0
    worst = 0.0
    while True:
        ref = info["reference"]
        q, qd = info["q"], info["qd"]
        y = ref[20:24] + kd * (ref[16:20] - qd) + kp * (ref[12:16] - q)
        tau = dynamics.inverse_dynamics(q, qd, y, p)
        obs, _, term, trunc, info = env.step((tau / eff).astype(np.float32))
        assert not term, info["termination"]
        worst = max(worst, info["position_error"])
        if trunc:
            break
    assert info["t"] == pytest.approx(u.task.trajectory.duration + u.hold_time)
    assert worst <= 1e-4, f"max position error {worst:.3g} m"


def test_truncation_at_path_end_plus_hold_for_any_control_period():
    for control_dt, hold in ((0.01, 0.5), (0.005, 1.0)):
        env = gym.make(ENV_ID, control_dt=control_dt, hold_time=hold)
        env.reset(seed=0)
        n = 0
        _, info = env.reset(seed=0)
        while True:
            _, _, term, trunc, info = env.step(_pd(env, info))
            n += 1
            if term or trunc:
                break
        assert trunc and not term, info["termination"]
        assert n == round((40.0 + hold) / control_dt)
        assert info["t"] == pytest.approx(40.0 + hold)
        with pytest.raises(RuntimeError, match="reset"):
            env.step(_hold_policy(env))


def test_termination_on_tracking_error():
    env = gym.make(ENV_ID, max_position_error=0.02)
    env.reset(seed=0)
    for _ in range(5000):
        _, _, term, trunc, info = env.step(np.zeros(4, dtype=np.float32))  # the quill falls under gravity
        if term:
            break
    assert term and info["termination"] == "position_error" and not info["diverged"]
    assert info["position_error"] > 0.02


@pytest.mark.parametrize("copied", [False, True], ids=["env", "unpickled"])
def test_divergence_terminates_with_a_flag_not_an_exception(copied):
    env = ScaraTrackEnv()
    if copied:  # the env reads MuJoCo's warning counters through views: they must follow the copy's own data
        env = pickle.loads(pickle.dumps(env))
    env.reset(seed=0)
    env.data.qfrc_applied[:] = 1e40  # an impossible force: MuJoCo flags a bad acceleration and resets
    obs, r, term, trunc, info = env.step(np.zeros(4, dtype=np.float32))
    assert term and info["diverged"] and info["termination"] == "diverged"
    assert np.isfinite(obs).all() and env.observation_space.contains(obs)
    env.data.qfrc_applied[:] = 0.0
    env.reset(seed=0)
    _, _, term, _, info = env.step(_hold_policy(env))
    assert not term and not info["diverged"]


def test_inner_controller_runs_at_every_physics_step():
    calls = []

    class Recorder:
        def reset(self, task):
            calls.append(("reset", task.dt))

        def __call__(self, t, q, qd):
            calls.append(t)
            return np.array([0.0, 0.0, -60.0, 0.0])

    env = gym.make(ENV_ID, control_dt=0.01, inner_controller=Recorder(), residual_scale=0.2)
    env.reset(seed=0)
    assert calls == [("reset", 0.001)]
    _, _, _, _, info = env.step(np.array([0.5, 0.0, 0.0, 0.0], dtype=np.float32))
    assert len(calls) == 11
    np.testing.assert_allclose(calls[1:], 0.001 * np.arange(10), atol=1e-12)
    np.testing.assert_allclose(info["tau"], [0.5 * 0.2 * 100.0, 0.0, -60.0, 0.0])


def test_rgb_array_frames_are_not_blank():
    env = gym.make(ENV_ID, render_mode="rgb_array", width=320, height=240)
    env.reset(seed=0)
    for _ in range(100):
        env.step(_hold_policy(env))
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    background = np.median(frame.reshape(-1, 3), axis=0)
    differs = np.abs(frame.astype(int) - background).sum(axis=2) > 60
    assert differs.mean() > 0.02  # the robot, the path and the trace cover part of the picture
    env.close()


def _top_view(env) -> dict[str, float]:
    """What the ``top`` camera's frame shows: the env's own frame, and which geom each pixel is (MuJoCo's
    segmentation rendering of the same camera: the oracle of which pixels are floor, robot or sky)."""
    frame = env.render()
    model, data = env.unwrapped.model, env.unwrapped.data
    seg_renderer = mujoco.Renderer(model, frame.shape[0], frame.shape[1])
    seg_renderer.enable_segmentation_rendering()
    seg_renderer.update_scene(data, camera="top")
    geom = seg_renderer.render()[..., 0]
    seg_renderer.close()
    lum = (0.2126 * frame[..., 0] + 0.7152 * frame[..., 1] + 0.0722 * frame[..., 2]) / 255.0  # Rec. 709
    floor = geom == mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    robot = (geom >= 0) & ~floor
    return {"near_white": float((lum > 0.95).mean()), "floor_near_white": float((lum[floor] > 0.95).mean()),
            "floor": float(np.median(lum[floor])), "floor_std": float(lum[floor].std()),
            "robot": float(np.median(lum[robot])), "robot_share": float(robot.mean()), "sky": float((geom < 0).mean()),
            "std": float(lum.std())}


def _reads_well(view: dict[str, float]) -> bool:
    return (view["near_white"] < 0.01 and view["floor"] < 0.9 and view["floor_std"] > 0.03  # the checker shows
            and abs(view["floor"] - view["robot"]) > 0.1 and view["std"] > 0.08  # the arm stands out of it
            and view["robot_share"] > 0.02 and view["sky"] == 0.0)  # the arm in view, the floor fills the frame


def test_the_top_camera_frame_is_not_washed_out_by_the_floor():
    env = gym.make(ENV_ID, render_mode="rgb_array", camera="top")
    env.reset(seed=0)
    view = _top_view(env)
    print(f"\ntop camera: {view}")
    assert _reads_well(view), view
    # the scene before: a floor with MuJoCo's default specular 0.5 and shininess 0.5 under the default headlight
    # (diffuse 0.4, specular 0.5), the camera 2.2 m above the base at x = 0.3 m: more than half the frame near-white
    model = env.unwrapped.model
    floor_material = model.geom_matid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")]
    model.mat_specular[floor_material] = model.mat_shininess[floor_material] = 0.5
    model.vis.headlight.diffuse[:], model.vis.headlight.specular[:] = 0.4, 0.5
    model.cam_pos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "top")] = (0.3, 0.0, 1.0 + 2.2)
    mujoco.mj_forward(model, env.unwrapped.data)
    before = _top_view(env)
    assert before["near_white"] > 0.5 and before["floor_near_white"] > 0.5 and not _reads_well(before), before
    env.close()


def test_png_of_a_configuration_and_video_of_an_episode(tmp_path):
    from scara_gym.manipulability import REPORT_CONFIGURATIONS
    from scara_gym.rendering import record_episode, render_configuration

    png = tmp_path / "config.png"
    image = render_configuration(REPORT_CONFIGURATIONS[1], filename=png, width=200, height=150)
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and image.shape == (150, 200, 3)
    import imageio.v3 as iio

    np.testing.assert_array_equal(iio.imread(png), image)
    other = render_configuration(REPORT_CONFIGURATIONS[2], width=200, height=150)
    assert np.abs(other.astype(int) - image).sum() > 0  # a different configuration is a different picture
    env = gym.make(ENV_ID, render_mode="rgb_array", width=160, height=128, control_dt=0.01, hold_time=0.0)
    for suffix in (".gif", ".mp4"):
        out = record_episode(env, lambda o, i: _pd(env, i), tmp_path / f"ep{suffix}", fps=25, max_frames=10)
        frames = iio.imread(out, index=None)
        assert frames.shape == (10, 128, 160, 3)


@pytest.mark.parametrize("kwargs, match", [
    ({"control_dt": 0.0015}, "control_dt"),
    ({"control_dt": -0.01}, "control_dt"),
    ({"hold_time": -1.0}, "hold_time"),
    ({"payload_mass": float("nan")}, "payload_mass"),
    ({"payload_range": (5.0, 1.0)}, "payload_range"),
    ({"reward_weights": {"speed": 1.0}}, "reward_weights"),
    ({"reward_weights": {"position": -1.0}}, "reward_weights"),
    ({"max_position_error": 0.0}, "max_position_error"),
    ({"render_mode": "ascii"}, "render_mode"),
    ({"camera": "nope"}, "camera"),
    ({"trajectory": 42}, "trajectory"),
    ({"trajectory": "no/such/file.toml"}, "cannot be read"),
    ({"inner_controller": object()}, "inner_controller"),
    ({"control_dt": 1000.0}, "control_dt"),  # not one control step in an episode
    ({"window": 0.0005}, "window"),
    ({"hold_time": 1e6}, "hold_time"),  # a reference table that would exhaust memory
    ({"payload_known": "no"}, "payload_known"),
    ({"payload_range": "12"}, "payload_range"),
    ({"reward_weights": {"position": 1e308}}, "reward_weights"),
    ({"width": 0.5}, "width"),
    ({"height": 5000}, "height"),
    ({"residual_scale": (0.1, 0.1)}, "residual_scale"),
    ({"residual_scale": "0.1"}, "residual_scale"),
])
@pytest.mark.filterwarnings("ignore:.*render_mode.*:UserWarning")  # gymnasium's own warning before our error
def test_bad_kwargs_raise_value_errors_naming_the_argument(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(ENV_ID, **kwargs)


def test_unreachable_user_path_is_rejected(tmp_path):
    f = tmp_path / "far.toml"
    f.write_text("[[points]]\nx = 0.5\ny = 0.0\nz = 0.2\n[[points]]\nx = 1.5\ny = 0.0\nz = 0.2\n")
    with pytest.raises(ValueError, match="point 2 .*not reachable"):
        gym.make(ENV_ID, trajectory=str(f))


@pytest.mark.parametrize("action, match", [
    (np.array([np.nan, 0, 0, 0], dtype=np.float32), "finite"),
    (np.array([0, np.inf, 0, 0], dtype=np.float32), "finite"),
    (np.zeros(3, dtype=np.float32), "shape"),
    (np.zeros((4, 1), dtype=np.float32), "shape"),
    ([0.0, 0.0, "a", 0.0], "action"),
])
def test_bad_actions_raise_and_leave_the_env_usable(action, match):
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    env.step(_hold_policy(env))
    with pytest.raises(ValueError, match=match):
        env.step(action)
    _, _, term, _, info = env.step(_hold_policy(env))  # still steps
    assert not term and info["t"] == pytest.approx(0.002)
    obs, info = env.reset(seed=0)
    assert info["t"] == 0.0


def test_user_trajectory_object_and_random_paths():
    traj = Trajectory(np.array([[0.5, 0.0, 0.2, 0.0], [0.6, 0.2, 0.3, 0.5]]), ["stop", "stop"], segment_time=1.0,
                      blend_time=0.3)
    env = gym.make(ENV_ID, trajectory=traj, hold_time=0.5, control_dt=0.01)
    env.reset(seed=0)
    assert env.unwrapped.task.duration == 1.5
    env = gym.make(ENV_ID, trajectory="random", control_dt=0.01)
    _, i1 = env.reset(seed=1)
    _, i2 = env.reset(seed=2)
    assert not np.array_equal(i1["x_ref"], i2["x_ref"])
    _, i3 = env.reset(seed=1)
    np.testing.assert_array_equal(i1["x_ref"], i3["x_ref"])


def test_windows_start_on_the_reference_at_random_times():
    env = gym.make(ENV_ID, window=2.0, control_dt=0.01)
    starts = set()
    for seed in range(5):
        _, info = env.reset(seed=seed)
        starts.add(info["t"])
        assert info["position_error"] < 1e-9
        n = 0
        while True:
            *_, term, trunc, info = env.step(_pd(env, info))
            n += 1
            if term or trunc:
                break
        assert n <= 200
    assert len(starts) == 5


def test_info_is_never_a_view_of_mujoco_buffers():
    env = ScaraTrackEnv()
    _, info = env.reset(seed=0)
    for key, value in info.items():
        if isinstance(value, np.ndarray):
            for buf in (env.data.qpos, env.data.qvel, env.data.ctrl, env.data.site_xpos):
                assert not np.shares_memory(value, buf), key
    env.step(_hold_policy(env))
    q_before = info["q"].copy()
    env.step(_hold_policy(env))
    np.testing.assert_array_equal(info["q"], q_before)  # an old info does not change under later steps


def test_payload_known_changes_the_nominal_model_only():
    a, b = ScaraTrackEnv(payload_known=False), ScaraTrackEnv(payload_known=True)
    a.reset(seed=0)
    b.reset(seed=0)
    assert a.task.params.payload_mass == 0.0 and b.task.params.payload_mass == 3.0
    assert mujoco.mj_getTotalmass(a.model) == mujoco.mj_getTotalmass(b.model)


@pytest.mark.parametrize("dt, every, fps", [(0.001, 20, 50), (0.002, 10, 50), (0.01, 2, 50), (0.04, 1, 25),
                                            (0.003, 7, 1 / 0.021)])
def test_render_fps_is_one_frame_every_few_control_periods_near_50_fps(dt, every, fps):
    env = gym.make(ENV_ID, control_dt=dt)
    assert env.unwrapped.dt == dt and env.unwrapped.render_every == every
    assert env.metadata["render_fps"] == pytest.approx(fps, rel=1e-12)


def test_rgb_array_list_renders_every_few_steps_so_record_video_plays_in_real_time(tmp_path):
    """Gymnasium's RecordVideo on the default 1 ms env (render_mode="rgb_array_list"): a frame at the reset and every
    20th step, written at render_fps = 50: from its first frame to its last the video plays the simulated time."""
    import imageio.v2 as imageio
    from gymnasium.wrappers import RecordVideo

    import scara_baselines

    env = gym.make(ENV_ID, render_mode="rgb_array_list", window=1.0, width=160, height=128,
                   inner_controller=scara_baselines.make("computed_torque_integral"))
    video = RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda e: e == 0, disable_logger=True)
    _, info = video.reset(seed=0)
    t0, steps, done = info["t"], 0, False
    while not done:
        _, _, term, trunc, info = video.step(np.zeros(4, np.float32))
        steps, done = steps + 1, term or trunc
    frames_kept = len(video.recorded_frames)
    video.close()
    assert steps == 1000 and frames_kept == 1 + steps // 20
    (path,) = (tmp_path / "videos").glob("*.mp4")
    reader = imageio.get_reader(path)
    meta, n_frames = reader.get_meta_data(), reader.count_frames()
    reader.close()
    assert meta["fps"] == 50 and n_frames == frames_kept
    assert (n_frames - 1) / meta["fps"] == pytest.approx(info["t"] - t0, rel=1e-9)  # first to last frame: real time


def test_rgb_array_list_returns_the_frames_since_the_last_render():
    env = ScaraTrackEnv(render_mode="rgb_array_list", control_dt=0.01, width=64, height=48)
    assert env.render() == []  # before any reset
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.zeros(4, np.float32))
    frames = env.render()  # the reset's and steps 2 and 4
    assert len(frames) == 3 and all(f.shape == (48, 64, 3) and f.dtype == np.uint8 for f in frames)
    assert not np.array_equal(frames[0], frames[2])  # the arm moved (it falls without torque)
    assert env.render() == []


def test_the_payload_lives_in_one_place():
    from scara_gym.params import ScaraParams

    env = ScaraTrackEnv(params=ScaraParams(payload_mass=5.0))
    _, info = env.reset(seed=0)
    assert info["payload_mass"] == 5.0
    assert env.model.body_mass[env.model.body("payload").id] == 5.0  # the simulated one, not a kwarg default
    assert ScaraTrackEnv(payload_mass=1.5).reset(seed=0)[1]["payload_mass"] == 1.5
    assert ScaraTrackEnv(params=ScaraParams(payload_mass=5.0), payload_mass=5.0).payload_mass == 5.0
    with pytest.raises(ValueError, match="payload_mass.*one place"):
        ScaraTrackEnv(params=ScaraParams(payload_mass=5.0), payload_mass=3.0)


class _Returns:
    """A per-arm inner controller that returns a fixed value (a test helper)."""

    def __init__(self, value):
        self.value = value

    def reset(self, task):
        pass

    def __call__(self, t, q, qd):
        return self.value


def test_a_non_finite_inner_torque_ends_the_episode_as_diverged():
    for bad in ([np.nan, 0.0, 0.0, 0.0], [0.0, 0.0, np.inf, 0.0]):
        env = ScaraTrackEnv(inner_controller=_Returns(np.array(bad)))
        env.reset(seed=0)
        obs, _, terminated, truncated, info = env.step(np.zeros(4, np.float32))
        assert terminated and not truncated and info["diverged"] and info["termination"] == "nonfinite_torque"
        assert np.isfinite(info["tau"]).all() and np.isfinite(obs).all()
        assert env.data.time == 0.0  # MuJoCo was never handed the torque
        with pytest.raises(RuntimeError, match="reset"):
            env.step(np.zeros(4, np.float32))


@pytest.mark.parametrize("value", [[1.0, 2.0, 3.0], [1.0] * 5, ["a", "b", "c", "d"], None, [[1.0] * 4] * 2])
def test_an_inner_torque_that_is_not_four_reals_is_a_value_error(value):
    env = ScaraTrackEnv(inner_controller=_Returns(value))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="inner controller"):
        env.step(np.zeros(4, np.float32))


def test_a_failed_reset_leaves_the_env_needing_a_reset():
    env = ScaraTrackEnv()
    env.reset(seed=0)
    env.step(np.zeros(4, np.float32))
    with pytest.raises(ValueError, match="trajectory"):
        env.reset(options={"trajectory": "not a path"})
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(4, np.float32))

    class Broken(_Returns):
        def reset(self, task):
            raise RuntimeError("controller failed")

    env = ScaraTrackEnv(inner_controller=Broken(np.zeros(4)))
    with pytest.raises(RuntimeError, match="controller failed"):
        env.reset(seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(4, np.float32))


def test_effort_limits_that_mujoco_would_zero_are_refused():
    """A huge effort limit lets τ = a·τ_max reach values MuJoCo zeroes silently (the arm would fall, not diverge)."""
    from scara_gym.params import MAX_EFFORT, ScaraParams

    with pytest.raises(ValueError, match="effort_limits.*at most"):
        ScaraParams(effort_limits=(1e300, 50.0, 300.0, 10.0))
    ScaraParams(effort_limits=(MAX_EFFORT, 50.0, 300.0, 10.0))  # the bound itself is a robot


@pytest.mark.parametrize("name", ["position_noise", "velocity_noise"])
def test_measurement_noise_is_bounded_so_the_measured_state_stays_in_the_observation_space(name):
    from scara_gym.env import MAX_MEASUREMENT_NOISE

    with pytest.raises(ValueError, match=name):
        ScaraTrackEnv(**{name: 2 * MAX_MEASUREMENT_NOISE})
    env = ScaraTrackEnv(**{name: MAX_MEASUREMENT_NOISE}, hold_time=0.0, window=0.2)
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        assert env.observation_space.contains(obs)
        while True:
            obs, _, term, trunc, _ = env.step(_hold_policy(env))
            assert env.observation_space.contains(obs)
            if term or trunc:
                break


def test_payloads_are_drawn_by_one_randomiser_with_the_training_episodes_share_of_empty_ones():
    """episode.draw_payload: uniform in the range (the env's payload_range), and with a zero fraction f that share
    of 0 kg episodes — over 2000 draws within 4 σ of the binomial f, the others inside the range with the uniform's
    mean; without f no draw of its own (the stream of payload_range users is as before)."""
    from scara_gym.episode import draw_payload

    rng = np.random.default_rng(5)
    draws = np.array([draw_payload(rng, (1.0, 5.0), 0.25) for _ in range(2000)])
    zeros = np.mean(draws == 0.0)
    assert abs(zeros - 0.25) < 4 * np.sqrt(0.25 * 0.75 / 2000)
    rest = draws[draws != 0.0]
    assert rest.min() >= 1.0 and rest.max() <= 5.0 and abs(rest.mean() - 3.0) < 4 * (4 / np.sqrt(12)) / np.sqrt(
        len(rest))
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    assert [draw_payload(a, (0.0, 6.0)) for _ in range(5)] == [float(b.uniform(0.0, 6.0)) for _ in range(5)]


def test_a_per_arm_inner_controller_pickles_and_copies_with_the_env():
    """A plain (not batched) inner controller travels with the env: a deepcopy steps its own copy, a pickle round
    trip continues bit-identically."""
    import copy
    import pickle

    env = gym.make("Scara-Track-v0", inner_controller=_Counting()).unwrapped
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(4, dtype=np.float32))
    clone, thawed = copy.deepcopy(env), pickle.loads(pickle.dumps(env))
    calls = env.inner_controller.calls
    outs = [e.step(np.zeros(4, dtype=np.float32))[0] for e in (env, clone, thawed)]
    assert env.inner_controller.calls == calls + 1 and clone.inner_controller.calls == calls + 1
    assert np.array_equal(outs[0], outs[1]) and np.array_equal(outs[0], outs[2])


class _Counting:
    """A per-arm inner controller (gravity compensation of the quill) that counts its calls."""

    def __init__(self):
        self.calls = 0

    def reset(self, task):
        self.weight = task.params.tip_mass * task.params.gravity

    def __call__(self, t, q, qd):
        self.calls += 1
        return np.array([0.0, 0.0, -self.weight, 0.0])


@pytest.mark.parametrize("dtype", [np.float16, np.longdouble, np.dtype(">f8"), np.int64])
def test_actions_of_any_real_dtype_are_taken_as_float64(dtype):
    env = gym.make("Scara-Track-v0")
    env.reset(seed=0)
    a = np.array([0.5, -0.25, 0.0, 1.0]).astype(dtype) if dtype is not np.int64 else np.array([1, 0, 0, -1])
    ref = gym.make("Scara-Track-v0")
    ref.reset(seed=0)
    assert np.array_equal(env.step(a)[0], ref.step(np.asarray(a, dtype=np.float64))[0])


def test_times_given_as_float32_are_whole_multiples_of_the_physics_step():
    env = gym.make("Scara-Track-v0", torque_delay=np.float32(0.003), control_dt=np.float32(0.002))
    assert env.unwrapped.substeps == 2 and env.unwrapped.disturbances.delay_steps == 3
    with pytest.raises(ValueError, match="control_dt must be a whole multiple of the physics step 0.001 s, got "
                                         "0.0015"):
        gym.make("Scara-Track-v0", control_dt=0.0015)


def test_compiled_step_equals_the_general_step_to_the_bit():
    """The one-call step (no inner controller, no noise) and the general path give the same bits, and a
    non-finite action raises before anything is simulated."""
    fast, slow = gym.make("Scara-Track-v0"), gym.make("Scara-Track-v0")
    assert fast.unwrapped._native
    slow.unwrapped._native = False
    rng = np.random.default_rng(5)
    for env in (fast, slow):
        env.reset(seed=3)
    for k in range(300):
        a = rng.uniform(-1.5, 1.5, 4)
        a = a.astype(np.float32) if k % 2 else a
        out_fast, out_slow = fast.step(a), slow.step(a)
        np.testing.assert_array_equal(out_fast[0], out_slow[0])
        assert out_fast[1:4] == out_slow[1:4]
        assert out_fast[4].keys() == out_slow[4].keys()
        for key, value in out_fast[4].items():
            np.testing.assert_array_equal(value, out_slow[4][key], err_msg=key)
    time_before = fast.unwrapped.data.time
    with pytest.raises(ValueError, match="finite"):
        fast.step(np.array([0.0, np.nan, 0.0, 0.0]))
    assert fast.unwrapped.data.time == time_before


def test_a_strided_action_takes_the_general_step_with_the_same_bits():
    """An action that is a view with strides (a column of a matrix, every other entry) is not handed to the
    compiled step, which reads contiguous rows: the same numbers as its contiguous copy."""
    strided, plain = gym.make("Scara-Track-v0"), gym.make("Scara-Track-v0")
    for env in (strided, plain):
        env.reset(seed=1)
    rng = np.random.default_rng(2)
    for _ in range(20):
        rows = rng.uniform(-1.2, 1.2, (4, 3))
        a, b = strided.step(rows[:, 1]), plain.step(np.ascontiguousarray(rows[:, 1]))
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1] == b[1]


@pytest.mark.parametrize("drive", [None, "industrial"])
def test_set_state_and_state_vector_are_mujocos_arrays(drive):
    """As Gymnasium's MujocoEnv: set_state writes data.qpos/qvel and runs mj_forward (every derived array equals a
    fresh MjData's forward pass at that state); state_vector is (qpos, qvel), a copy."""
    env = ScaraTrackEnv(drive=drive)
    env.reset(seed=0)
    m, d = env.model, env.data
    rng = np.random.default_rng(3)
    qpos = d.qpos + rng.normal(0.0, 0.01, m.nq)
    qvel = rng.normal(0.0, 0.1, m.nv)
    env.set_state(qpos, qvel)
    oracle = mujoco.MjData(m)
    oracle.qpos[:], oracle.qvel[:], oracle.time = qpos, qvel, d.time
    mujoco.mj_forward(m, oracle)
    for name in ("qpos", "qvel", "xpos", "xquat", "site_xpos", "qfrc_bias", "qacc"):
        np.testing.assert_array_equal(getattr(d, name), getattr(oracle, name), err_msg=name)
    vector = env.state_vector()
    assert vector.shape == (m.nq + m.nv,)
    np.testing.assert_array_equal(vector, np.concatenate([oracle.qpos, oracle.qvel]))
    vector[:] = 0.0
    assert np.array_equal(d.qpos, qpos)  # not a view


def test_set_state_puts_the_arm_where_another_run_was_and_its_next_steps_follow():
    a, b = ScaraTrackEnv(control_dt=0.01), ScaraTrackEnv(control_dt=0.01)
    a.reset(seed=2)
    b.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(10):
        a.step(rng.uniform(-0.2, 0.2, 4).astype(np.float32))
        b.step(rng.uniform(-0.2, 0.2, 4).astype(np.float32))
    state = a.state_vector()
    b.set_state(state[:4], state[4:])
    for _ in range(5):
        action = rng.uniform(-0.2, 0.2, 4).astype(np.float32)
        obs_a, r_a, *_ = a.step(action)
        obs_b, r_b, *_ = b.step(action)
        np.testing.assert_array_equal(obs_a, obs_b)
        assert r_a == r_b


@pytest.mark.parametrize("qpos, qvel, match", [
    (np.zeros(3), np.zeros(4), r"qpos must have shape \(4,\)"),
    (np.zeros(4), np.zeros(5), r"qvel must have shape \(4,\)"),
    (np.array([0.0, np.nan, 0.5, 0.0]), np.zeros(4), "qpos must be finite"),
    ("abcd", np.zeros(4), "qpos must"),
])
def test_set_state_refuses_bad_arrays(qpos, qvel, match):
    env = ScaraTrackEnv()
    env.reset(seed=0)
    before = env.state_vector()
    with pytest.raises(ValueError, match=match):
        env.set_state(qpos, qvel)
    np.testing.assert_array_equal(env.state_vector(), before)  # nothing written
