"""Every id ``import scara_gym`` registers passes Gymnasium's env checker (the human render check aside: it needs a
display; rgb_array modes are checked by Gymnasium's passive render checker), and the training id
``Scara-ResidualTrain-v0`` is scara-train's training env under Gymnasium's default wrappers and a TimeLimit."""

import os
import warnings

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.utils.passive_env_checker import env_render_passive_checker  # noqa: E402

import scara_gym  # noqa: E402

IDS = sorted(i for i in gym.registry if i.startswith("Scara-"))
#: what check_env says of any env given with its wrappers (the residual ids' wrappers are their task), and of the
#: residual features' unbounded Box (scaled errors, clipped integral and history: docs/env.md#registered-ids)
KNOWN = {"Scara-Track-v0": (), "Scara-Residual-v0": ("is different from the unwrapped version", "infinity"),
         "Scara-ResidualTrain-v0": ("is different from the unwrapped version", "infinity"),
         "Scara-ResidualDriveTrain-v0": ("is different from the unwrapped version", "infinity")}
#: small kwargs that keep each id's check short (windows of 0.5 s; the training ids' pools of two paths; the drive
#: id's base on the nominal model, not identified: the identification's 25 s is the slow tests')
QUICK = {"Scara-Track-v0": {"window": 0.5}, "Scara-Residual-v0": {"window": 0.5},
         "Scara-ResidualTrain-v0": {"window": 0.5, "n_paths": 2},
         "Scara-ResidualDriveTrain-v0": {"window": 0.5, "n_paths": 2, "base_kwargs": {}}}


def test_the_package_registers_four_ids():
    assert IDS == sorted([scara_gym.ENV_ID, scara_gym.RESIDUAL_ENV_ID, scara_gym.TRAINING_ENV_ID,
                          scara_gym.DRIVE_TRAINING_ENV_ID])


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasiums_env_checker_passes_on_every_registered_id(env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make(env_id, **QUICK[env_id]), skip_render_check=True)
    assert [str(w.message) for w in caught if not any(k in str(w.message) for k in KNOWN[env_id])] == []
    for mode in gym.make(env_id, **QUICK[env_id]).metadata["render_modes"]:
        if mode == "human":
            continue  # MuJoCo's viewer needs a display (tests/test_viewer.py)
        env = gym.make(env_id, render_mode=mode, width=64, height=48, **QUICK[env_id])
        env.reset(seed=0)
        env_render_passive_checker(env)
        env.close()


def _episode(env, seed: int, steps: int, actions: np.ndarray):
    obs, info = env.reset(seed=seed)
    out = [(obs, info["t"], info["payload_mass"])]
    for k in range(steps):
        obs, reward, term, trunc, info = env.step(actions[k])
        out.append((obs, reward, term, trunc, info["t"]))
        if term or trunc:
            break
    return out


def test_the_training_id_is_scara_trains_env_with_its_default_config():
    """The same observations, rewards and flags as scara-train's own training env (TrainConfig's defaults: base,
    history, σ_p, window, torque delay, the path pool and its payloads), seeded alike, across episodes."""
    from scara_training.config import TrainConfig
    from scara_training.train import train_env_factory

    _same_episodes(gym.make(scara_gym.TRAINING_ENV_ID), train_env_factory(TrainConfig(), 0)())


def _same_episodes(mine, theirs) -> None:
    """Three episodes of the same seeds and random actions: the same observations, rewards, flags and times."""
    actions = np.random.default_rng(0).uniform(-1, 1, (40, 4)).astype(np.float32)
    for seed in (0, 1, 2):
        a, b = _episode(mine, seed, 40, actions), _episode(theirs, seed, 40, actions)
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x[0], y[0])
            assert x[1:] == y[1:]


def test_the_training_id_keeps_gymnasiums_wrappers_and_its_time_limit_is_the_window():
    from scara_training.config import TrainConfig

    config = TrainConfig()
    spec = gym.spec(scara_gym.TRAINING_ENV_ID)
    assert spec.max_episode_steps == scara_gym.TRAINING_EPISODE_STEPS == round(config.window / config.control_dt)
    assert not spec.disable_env_checker and spec.order_enforce
    env = gym.make(scara_gym.TRAINING_ENV_ID, n_paths=2)
    names = []
    wrapper = env
    while isinstance(wrapper, gym.Wrapper):
        names.append(type(wrapper).__name__)
        wrapper = wrapper.env
    assert names[:3] == ["TimeLimit", "OrderEnforcing", "PassiveEnvChecker"], names
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(4, np.float32))
    truncated_at = []
    for seed in range(6):
        env.reset(seed=seed)
        for k in range(1, 1000):
            _, _, term, trunc, _ = env.step(np.zeros(4, np.float32))
            if term or trunc:
                if trunc:
                    truncated_at.append(k)
                break
    assert truncated_at and set(truncated_at) == {scara_gym.TRAINING_EPISODE_STEPS}


@pytest.mark.slow  # the drive's identification (~25 s)
def test_the_drive_training_id_is_scara_trains_env_with_the_drive_config():
    """The same observations, rewards and flags as scara-train's training env of
    scara_training/configs/residual_drive.toml (`make train`), seeded alike, across episodes."""
    from scara_training.train import train_env_factory
    from scara_training.training_ids import drive_config

    _same_episodes(gym.make(scara_gym.DRIVE_TRAINING_ENV_ID), train_env_factory(drive_config(), 0)())


def test_the_drive_training_id_has_the_drive_configs_window_and_gymnasiums_wrappers():
    from scara_training.training_ids import drive_config

    config = drive_config()
    spec = gym.spec(scara_gym.DRIVE_TRAINING_ENV_ID)
    assert spec.max_episode_steps == round(config.window / config.control_dt)
    assert not spec.disable_env_checker and spec.order_enforce
    assert config.base == "computed_torque_integral_identified" and config.drive_range == "industrial_train"


@pytest.mark.parametrize("kwargs, match", [
    ({"n_paths": 0}, "n_paths must be an integer >= 1"),
    ({"path_seed": -1}, "path_seed must be an integer >= 0"),
    ({"payload_range": (3.0, 1.0)}, r"payload_range must be \(low, high\)"),
    ({"payload_range": (-1.0, 1.0)}, r"payload_range must be \(low, high\)"),
    ({"zero_payload_fraction": 1.5}, r"zero_payload_fraction must be in \[0, 1\]"),
    ({"report_weight": -0.1}, "report_weight must be a finite non-negative number"),
    ({"base": "nope"}, "base must be one of"),
])
def test_bad_training_id_kwargs_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(scara_gym.TRAINING_ENV_ID, **kwargs)


@pytest.mark.slow  # real training
def test_sb3_sac_trains_on_the_training_id_as_gym_make_gives_it():
    """SB3's SAC on ``gym.make("Scara-ResidualTrain-v0")`` with its wrappers on: it learns (the actor moves), and its
    replay buffer holds every episode end as the TimeLimit and the env report it — a window's end at exactly 300
    steps as a timeout (SB3 bootstraps it), an early end as a termination."""
    import torch
    from stable_baselines3 import SAC

    torch.set_num_threads(1)
    env = gym.make(scara_gym.TRAINING_ENV_ID, n_paths=2)
    model = SAC("MlpPolicy", env, seed=0, device="cpu", learning_starts=300, batch_size=64,
                policy_kwargs={"net_arch": [32, 32]})
    before = [p.detach().clone() for p in model.actor.parameters()]
    model.learn(1500)
    assert any(not torch.equal(a, b) for a, b in zip(before, model.actor.parameters(), strict=True))
    n = model.replay_buffer.pos
    dones, timeouts = model.replay_buffer.dones[:n, 0], model.replay_buffer.timeouts[:n, 0]
    ends = np.flatnonzero(dones)
    lengths = np.diff(np.concatenate([[-1], ends]))
    assert len(ends) >= 3 and set(np.flatnonzero(timeouts)) <= set(ends.tolist())
    for end, length in zip(ends, lengths, strict=True):
        assert (length == scara_gym.TRAINING_EPISODE_STEPS) == bool(timeouts[end]), (end, length)
    assert timeouts.any() and (dones > timeouts).any()  # both kinds of end occurred
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert action.shape == (4,) and np.isfinite(action).all() and np.abs(action).max() <= 1.0


def _window_rms(env, act, seeds) -> tuple[float, int]:
    """(mean RMS ‖e_p‖ [mm], early ends) of ``act(obs)`` over the windows of ``seeds``."""
    errors, early = [], 0
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        e, done, term = [], False, False
        while not done:
            obs, _, term, trunc, info = env.step(act(obs))
            e.append(info["position_error"])
            done = term or trunc
        errors.append(float(np.sqrt(np.mean(np.square(e)))) * 1e3)
        early += int(term)
    return float(np.mean(errors)), early


@pytest.mark.slow  # real training: 25 000 SAC steps (~4-8 min here)
def test_sb3_sac_on_the_drive_training_id_beats_its_base():
    """SB3's SAC with the method's settings (``scara_training.train.make_model`` of the drive config: its network,
    learning rate, γ, warm-up and the zero output layer) on ``gym.make("Scara-ResidualDriveTrain-v0")``, seed 0,
    25 000 steps, against its base (the zero residual) on 16 windows of seeds the training never reset with.
    Measured once (2026-12-21, docs/measurements/training_id_sac.md): 2.53 mm → 1.01 mm mean RMS (15 000 steps:
    2.36; 20 000: 1.31), no early end; asserted with margin: at most 0.75 × the base's, no more early ends."""
    import torch

    from scara_training.train import make_model
    from scara_training.training_ids import drive_config

    torch.set_num_threads(1)
    env = gym.make(scara_gym.DRIVE_TRAINING_ENV_ID)
    model = make_model(drive_config(), env, None)
    model.learn(25_000)
    held_out = range(100, 116)  # SB3 resets the training env with seed 0 once; later resets draw on from it
    base = _window_rms(gym.make(scara_gym.DRIVE_TRAINING_ENV_ID), lambda o: np.zeros(4, np.float32), held_out)
    trained = _window_rms(gym.make(scara_gym.DRIVE_TRAINING_ENV_ID),
                          lambda o: model.predict(o, deterministic=True)[0], held_out)
    print(f"\nbase {base}, SAC 25 000 steps {trained}")
    assert trained[0] <= 0.75 * base[0] and trained[1] <= base[1], (base, trained)
