"""The residual features' history (``history=H``): the last H control periods' errors, each frame computed here from
the observations by their table, padded at the episode's start with its first frame; carried by the residual env,
a policy file and a training config, and refused where it has no meaning."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import scara_baselines
import scara_gym
from scara_gym.tracking import OBSERVATION_SLICES
from scara_gym.trajectory import random_path
from scara_policies.features import Features
from scara_policies.residual_env import TASK_DEFAULTS
from scara_policies.sidecar import PolicyEnv

S = OBSERVATION_SLICES


def frame(obs: np.ndarray) -> np.ndarray:
    """One period's history entry, from the observation table: ×1e3 of x_d − x, q_d − q, q̇_d − q̇, clipped to ±50."""
    f = np.concatenate([obs[S["error"]], obs[S["q_ref"]] - obs[S["q"]], obs[S["qd_ref"]] - obs[S["qd"]]])
    return np.clip(1e3 * f.astype(np.float64), -50, 50)


def observations(steps: int, seed: int = 0, **kwargs) -> list[np.ndarray]:
    """The base observations of an episode of the residual task driven by a varying residual."""
    env = gym.make("Scara-Track-v0", inner_controller=scara_baselines.make("inverse_dynamics"),
                   **{**TASK_DEFAULTS, **kwargs})
    obs, _ = env.reset(seed=seed)
    out, rng = [obs], np.random.default_rng(seed)
    for _ in range(steps):
        obs, *_ = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
        out.append(obs)
    return out


@pytest.mark.parametrize("history", [1, 3, 7])
def test_history_holds_the_past_periods_frames_newest_first(history):
    obs = observations(40, payload_mass=4.0, trajectory=random_path(np.random.default_rng(3)), position_noise=1e-5)
    with_h, without = Features(history=history), Features()
    for k, o in enumerate(obs):
        got, plain = with_h(o, step=k > 0), without(o, step=k > 0)
        assert got.shape == (without.size + 12 * history,) == (with_h.size,)
        assert np.array_equal(got[:without.size], plain)  # the history only adds
        past = [frame(obs[max(k - 1 - j, 0)]) for j in range(history)]  # the first frame pads the start
        np.testing.assert_allclose(got[without.size:], np.concatenate(past).astype(np.float32), rtol=1e-6, atol=1e-6)
    assert np.abs(got[without.size:]).max() > 0.1  # the frames are not all zero: the comparison means something


def test_a_new_episode_forgets_the_history():
    obs = observations(10)
    feats = Features(history=2)
    for k, o in enumerate(obs):
        feats(o, step=k > 0)
    first = feats.size - 24
    feats.reset()
    again = feats(obs[0], step=False)
    np.testing.assert_allclose(again[first:], np.tile(frame(obs[0]), 2).astype(np.float32), rtol=1e-6, atol=1e-6)


def test_the_residual_env_with_history_is_the_track_env_and_those_features():
    kwargs = {"payload_mass": 2.0, "window": 0.5}
    env = gym.make(scara_gym.RESIDUAL_ENV_ID, base="computed_torque_integral", history=4, **kwargs)
    track = gym.make("Scara-Track-v0", inner_controller=scara_baselines.make("computed_torque_integral"),
                     **{**TASK_DEFAULTS, **kwargs})
    feats = Features(history=4)
    assert env.observation_space.shape == (feats.size,) == (Features().size + 48,)
    o, _ = env.reset(seed=5)
    t, _ = track.reset(seed=5)
    assert np.array_equal(o, feats(t, step=False))
    a = np.full(4, 0.3, np.float32)
    for _ in range(30):
        o, r, term, trunc, _ = env.step(a)
        t, rt, *_ = track.step(a)
        assert np.array_equal(o, feats(t)) and r == rt
    check_env(gym.make(scara_gym.RESIDUAL_ENV_ID, history=3, window=0.5), skip_render_check=True)


def test_a_policy_file_records_the_history_and_reads_it_back():
    spec = Features(history=5).spec()
    assert spec["history"] == 5 and Features.from_spec(spec).size == Features(history=5).size
    assert "history" not in Features().spec()  # files of the first version are unchanged
    env = PolicyEnv(scara_gym.RESIDUAL_ENV_ID, {"history": 5, "base": "adaptive"})
    assert env.features().size == Features(history=5).size and "history" not in env.spec()


@pytest.mark.parametrize("value", [-1, 51, 2.0, True, "3", None])
def test_a_bad_history_is_refused_everywhere_naming_it(value):
    from scara_training.config import TrainConfig

    with pytest.raises(ValueError, match="history"):
        Features.from_spec({**Features().spec(), "history": value})
    with pytest.raises(ValueError, match="history"):
        gym.make(scara_gym.RESIDUAL_ENV_ID, history=value)
    with pytest.raises(ValueError, match="history"):
        PolicyEnv(scara_gym.RESIDUAL_ENV_ID, {"history": value})
    with pytest.raises(ValueError, match="history"):
        TrainConfig(history=value)


def test_history_belongs_to_residual_features_only():
    from scara_training.config import TrainConfig

    with pytest.raises(ValueError, match="history .*base none"):
        TrainConfig(base="none", history=2)
    with pytest.raises(ValueError, match="history is a Scara-Residual-v0 kwarg"):
        PolicyEnv(scara_gym.ENV_ID, {"history": 2})


def test_the_residual_scale_setting_reaches_the_training_env_and_the_policy_file(tmp_path):
    """--residual-scale is the env's ρ in training and in the exported policy's env (the evaluation's)."""
    import json

    import scara_policies
    from scara_training import train
    from scara_training.config import TrainConfig

    rho = (0.05, 0.04, 0.3, 0.03)
    cfg = TrainConfig(residual_scale=rho, history=2, steps=30, learning_starts=1000, eval_every=10_000,
                      checkpoint_every=10_000, quick_eval=True, n_train_paths=1, window=0.5, buffer_size=1000,
                      batch_size=16, net=[8])
    env = train.train_env_factory(cfg, 0)()
    assert env.unwrapped.residual_scale == rho and env.observation_space.shape == (Features(history=2).size,)
    train.train(cfg, tmp_path / "run", progress=False)
    policy = scara_policies.load(tmp_path / "run")
    assert json.loads((tmp_path / "run" / "policy.json").read_text())["env"]["residual_scale"] == list(rho)
    assert policy.env_kwargs()["residual_scale"] == rho and policy.features.history == 2
    with pytest.raises(ValueError, match="residual_scale .*base none"):
        TrainConfig(base="none", residual_scale=rho)
    with pytest.raises(ValueError, match="residual_scale"):
        TrainConfig(residual_scale=(0.1, 0.0, 0.1, 0.1))
