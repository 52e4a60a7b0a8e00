"""``Scara-Residual-v0``: the residual task as a registered id, equal to the track env with the baseline inside and
the features applied by hand; both env checkers pass; bad kwargs are refused before an env is built."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import scara_baselines
import scara_gym
from scara_gym.trajectory import random_path
from scara_policies.features import Features
from scara_policies.residual_env import RESIDUAL_SCALE, TASK_DEFAULTS


def _by_hand(base: str, **kwargs):
    """The residual task composed from its parts: the track env, the baseline inside, the features outside."""
    settings = {**TASK_DEFAULTS, **kwargs}
    return gym.make("Scara-Track-v0", inner_controller=scara_baselines.make(base), **settings), \
        Features(settings["control_dt"])


@pytest.mark.parametrize("base, kwargs", [
    ("inverse_dynamics", {"payload_mass": 4.0}),
    ("pd_gravity", {"trajectory": random_path(np.random.default_rng(7)), "window": 1.5, "position_noise": 1e-5}),
    ("robust", {"control_dt": 0.005, "payload_range": (0.0, 5.0), "init_noise": 1e-3}),
])
def test_residual_id_equals_the_track_env_with_the_base_inside_and_the_features(base, kwargs):
    env = gym.make(scara_gym.RESIDUAL_ENV_ID, base=base, **kwargs)
    track, features = _by_hand(base, **kwargs)
    obs, info = env.reset(seed=3)
    raw, raw_info = track.reset(seed=3)
    assert np.array_equal(obs, features(raw, step=False)) and info["t"] == raw_info["t"]
    rng = np.random.default_rng(0)
    for _ in range(60):
        action = rng.uniform(-1, 1, 4).astype(np.float32)
        obs, reward, term, trunc, info = env.step(action)
        raw, raw_reward, raw_term, raw_trunc, raw_info = track.step(action)
        assert np.array_equal(obs, features(raw)) and reward == raw_reward and (term, trunc) == (raw_term, raw_trunc)
        assert np.array_equal(info["tau"], raw_info["tau"])
        if term or trunc:
            break


def test_zero_residual_is_the_base_controller_at_the_residual_period():
    env = gym.make(scara_gym.RESIDUAL_ENV_ID, hold_time=0.0, window=0.5)
    base = gym.make("Scara-Track-v0", inner_controller=scara_baselines.make("inverse_dynamics"), control_dt=0.01,
                    hold_time=0.0, window=0.5)
    env.reset(seed=1)
    base.reset(seed=1)
    zero = np.zeros(4, np.float32)
    for _ in range(50):
        info = env.step(zero)[-1]
        base_info = base.step(zero)[-1]
        assert np.array_equal(info["q_true"], base_info["q_true"])


def test_residual_env_defaults_are_the_residual_task():
    env = gym.make(scara_gym.RESIDUAL_ENV_ID)
    track = env.unwrapped
    assert track.dt == 0.01 and np.array_equal(track.residual_scale, np.array(RESIDUAL_SCALE))
    assert type(track.inner_controller).__name__ == "InverseDynamics"
    assert env.observation_space.shape == (Features().size,) and env.action_space.shape == (4,)


def test_both_env_checkers_pass_on_the_residual_env():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    gym_check_env(gym.make(scara_gym.RESIDUAL_ENV_ID, window=0.5), skip_render_check=True)
    sb3_check_env(gym.make(scara_gym.RESIDUAL_ENV_ID, window=0.5))


@pytest.mark.parametrize("kwargs, match", [
    ({"base": "nope"}, "base must be one of"),
    ({"base": 3}, "base must be one of"),
    ({"inner_controller": None}, "name the controller with base="),
    ({"control_dt": 0.0105}, "control_dt"),
])
def test_bad_residual_kwargs_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(scara_gym.RESIDUAL_ENV_ID, **kwargs)


def test_same_seed_same_bits_on_the_residual_env():
    runs = []
    for _ in range(2):
        env = gym.make(scara_gym.RESIDUAL_ENV_ID, payload_range=(0.0, 5.0), window=1.0, velocity_noise=1e-3)
        obs = [env.reset(seed=11)[0]]
        obs += [env.step(np.full(4, 0.3, np.float32))[0] for _ in range(20)]
        runs.append(np.stack(obs))
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.parametrize("mode", ["next_step", "same_step", "disabled"])
def test_each_arm_of_the_residual_vector_env_is_the_residual_env_with_its_seed(mode):
    """gym.make_vec(..., vectorization_mode="vector_entry_point"): arm i equals Scara-Residual-v0 reset with seed
    s + i — features (history included), rewards and flags — through an autoreset, Gymnasium's way for each mode."""
    n, kwargs = 3, {"window": 0.1, "payload_range": (0.0, 5.0), "history": 2, "base": "adaptive"}
    venv = gym.make_vec(scara_gym.RESIDUAL_ENV_ID, num_envs=n, vectorization_mode="vector_entry_point",
                        autoreset_mode=mode, **kwargs)
    singles = [gym.make(scara_gym.RESIDUAL_ENV_ID, **kwargs) for _ in range(n)]
    obs, _ = venv.reset(seed=5)
    assert venv.single_observation_space.shape == singles[0].observation_space.shape
    expected = [s.reset(seed=5 + i)[0] for i, s in enumerate(singles)]
    np.testing.assert_array_equal(obs, np.stack(expected))
    rng, ended, resets, last = np.random.default_rng(2), np.zeros(n, bool), 0, obs
    for k in range(25):
        actions = rng.uniform(-1, 1, (n, 4)).astype(np.float32)
        obs, reward, term, trunc, info = venv.step(actions)
        for i, single in enumerate(singles):
            if ended[i] and mode == "next_step":  # this step reset arm i
                want, r, t, u = single.reset()[0], 0.0, False, False
                resets += 1
            elif ended[i] and mode == "disabled":  # the arm stands still, its features held
                want, r, t, u = last[i], 0.0, False, False
            else:
                want, r, t, u, _ = single.step(actions[i])
                if (t or u) and mode == "same_step":
                    np.testing.assert_array_equal(info["final_obs"][i], want, err_msg=f"final_obs {i} at {k}")
                    want = single.reset()[0]
                    resets += 1
            np.testing.assert_array_equal(obs[i], want, err_msg=f"arm {i} at step {k}")
            assert (float(reward[i]), bool(term[i]), bool(trunc[i])) == (r, t, u), (i, k)
        ended = ended | term | trunc if mode == "disabled" else term | trunc
        last = obs
    assert resets >= n or (mode == "disabled" and ended.all())
