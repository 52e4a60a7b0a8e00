"""The SB3 VecEnv over the native vector env (scara_training.vec_env): SB3's VecEnv contract, and the same bits as
SB3's own DummyVecEnv over single training envs made the same way (TrainingPaths(make_env(...))) on the same seeds."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.vec_env import DummyVecEnv, VecCheckNan, VecEnv, VecMonitor

from scara_training import train
from scara_training.config import TrainConfig
from scara_training.residual import TrainingPaths, TrainingPool, make_env
from scara_training.vec_env import ScaraVecEnv

N = 3
POOL = TrainingPool.seeded(3, 1000, payload_range=(1.0, 5.0))
#: short windows, so that a few hundred steps hold several auto-resets of every arm
PLAIN = dict(window=0.3, position_scale=2e-4)


def dummy(base: str, pool: TrainingPool, n: int = N, **kw) -> DummyVecEnv:
    """SB3's DummyVecEnv over n single training envs, as scara-train builds them without --vector-env."""
    return DummyVecEnv([lambda: TrainingPaths(make_env(base, **kw), pool) for _ in range(n)])


def actions(rng: np.random.Generator, n: int = N, scale: float = 1.0) -> np.ndarray:
    return (scale * rng.uniform(-1.0, 1.0, (n, 4))).astype(np.float32)


def assert_same_steps(ours: VecEnv, theirs: VecEnv, steps: int, scale: float, seed: int = 7) -> tuple[int, int]:
    """Step both on the same actions from the same seed; every observation, reward, done and info key equal to the
    bit; (terminated, truncated) episode ends seen."""
    ours.seed(seed)
    theirs.seed(seed)
    assert np.array_equal(ours.reset(), theirs.reset())
    rng = np.random.default_rng(0)
    ends = [0, 0]
    for k in range(steps):
        a = actions(rng, ours.num_envs, scale)
        mine, sb3 = ours.step(a), theirs.step(a)
        for name, x, y in zip(("obs", "reward", "done"), mine[:3], sb3[:3], strict=True):
            assert x.dtype == y.dtype and np.array_equal(x, y), (k, name)
        for i, (d1, d2) in enumerate(zip(mine[3], sb3[3], strict=True)):
            assert d1.keys() == d2.keys(), (k, i, d1.keys() ^ d2.keys())
            for key in d1:
                assert np.array_equal(d1[key], d2[key]), (k, i, key)
            if "terminal_observation" in d1:
                ends[d1["TimeLimit.truncated"]] += 1
    return ends[0], ends[1]


def test_plain_rl_is_dummyvecenv_of_single_envs_bit_for_bit():
    ours = ScaraVecEnv.make(N, POOL, "none", **PLAIN)
    terminated, truncated = assert_same_steps(ours, dummy("none", POOL, **PLAIN), 300, scale=1.0)
    assert terminated > 0 and truncated > 0  # both kinds of episode end and their auto-resets were compared


def test_plain_rl_on_drawn_industrial_drives_is_dummyvecenv_bit_for_bit():
    kw = dict(PLAIN, drive_range="industrial_train")
    ours = ScaraVecEnv.make(N, POOL, "none", **kw)
    _, truncated = assert_same_steps(ours, dummy("none", POOL, **kw), 200, scale=0.02)
    assert truncated > 0


def test_residual_features_batched_are_the_single_envs_wrapper_bit_for_bit():
    # one Features per arm against ResidualFeatures of each single env: the integral and history over resets
    kw = dict(PLAIN, history=2, residual_scale=(0.02, 0.02, 0.2, 0.02))
    ours = ScaraVecEnv.make(N, POOL, "adaptive", **kw)
    assert ours.observation_space.shape == (make_env("adaptive", **kw).observation_space.shape[0],)
    _, truncated = assert_same_steps(ours, dummy("adaptive", POOL, **kw), 200, scale=1.0)
    assert truncated > 0


def test_the_vecenv_contract():
    venv = ScaraVecEnv.make(4, POOL, "none", **PLAIN)
    assert isinstance(venv, VecEnv) and venv.num_envs == 4
    checked = VecCheckNan(VecMonitor(venv), raise_exception=True)  # SB3's own wrappers on top
    checked.seed(3)
    obs = checked.reset()
    space = venv.observation_space
    assert obs.shape == (4, *space.shape) and obs.dtype == space.dtype
    assert all(space.contains(o) for o in obs) and len(venv.reset_infos) == 4
    rng = np.random.default_rng(1)
    episodes = 0
    for _ in range(80):
        obs, reward, done, infos = checked.step(actions(rng, 4, 0.05))
        assert obs.shape == (4, *space.shape) and obs.dtype == space.dtype
        assert reward.shape == (4,) and reward.dtype == np.float32 and done.shape == (4,) and done.dtype == bool
        assert len(infos) == 4 and all(isinstance(d, dict) for d in infos)
        for i, d in enumerate(infos):
            assert d["TimeLimit.truncated"] is bool(done[i] and d["termination"] == "")
            assert ("terminal_observation" in d) == bool(done[i]) == ("episode" in d)
            if done[i]:
                assert space.contains(d["terminal_observation"])
                assert not np.array_equal(d["terminal_observation"], obs[i])  # obs is the new episode's first
                assert d["episode"]["l"] == 30  # a 0.3 s window at 10 ms
                episodes += 1
    assert episodes == 8  # each arm twice in 80 steps of 30-step episodes
    assert venv.get_attr("control_dt") == [0.01] * 4 and venv.get_attr("render_mode", [1]) == [None]
    eps = venv.get_attr("episode", [0, 2])
    assert [e.trajectory.key for e in eps] == [venv.arms.episodes[i].trajectory.key for i in (0, 2)]
    assert venv.env_is_wrapped(VecMonitor) == [False] * 4
    with pytest.raises(NotImplementedError, match="fixed"):
        venv.set_attr("control_dt", 0.02)
    with pytest.raises(NotImplementedError, match="not envs"):
        venv.env_method("reset")
    checked.close()


def test_same_seed_same_bits_and_a_new_seed_other_episodes():
    def run(seed):
        venv = ScaraVecEnv.make(2, POOL, "none", info_keys=(), **PLAIN)
        venv.seed(seed)
        out = [venv.reset()]
        rng = np.random.default_rng(0)
        for _ in range(40):
            obs, reward, _, infos = venv.step(actions(rng, 2, 0.05))
            assert all(d.keys() <= {"TimeLimit.truncated", "terminal_observation"} for d in infos)
            out += [obs, reward]
        return np.concatenate([o.ravel() for o in out])

    assert np.array_equal(run(5), run(5))
    assert not np.array_equal(run(5), run(6))


def test_episodes_draw_from_the_pool():
    pool = TrainingPool.seeded(2, 1000, report_weight=0.0, payload_range=(2.0, 3.0), zero_payload_fraction=0.0)
    venv = ScaraVecEnv.make(4, pool, "none", **PLAIN)
    venv.seed(0)
    venv.reset()
    keys = {p.key for p in pool.paths}
    for _ in range(3):
        assert all(e.trajectory.key in keys and 2.0 <= e.payload_mass <= 3.0 for e in venv.arms.episodes)
        for _ in range(30):
            venv.step(np.zeros((4, 4), np.float32))


@pytest.mark.parametrize("algo", [PPO, SAC])
def test_ppo_and_sac_learn_on_it(algo):
    venv = VecMonitor(ScaraVecEnv.make(4, POOL, "none", info_keys=(), **PLAIN))
    kw = {"n_steps": 64, "batch_size": 64} if algo is PPO else {"learning_starts": 100, "batch_size": 32}
    model = algo("MlpPolicy", venv, seed=0, device="cpu", policy_kwargs={"net_arch": [16, 16]}, **kw)
    model.learn(total_timesteps=400)
    assert model.num_timesteps >= 400 and len(model.ep_info_buffer) > 0  # episodes ended and were counted


def test_scara_trains_vector_env_is_its_worker_envs_on_the_shipped_settings():
    # the shipped method (the adaptive base, 4 frames of history, a 3 ms torque delay) made by make_venv both ways
    cfg = TrainConfig(vector_env=True, n_envs=2, window=0.3, n_train_paths=2)
    ours = train.make_venv(cfg)
    theirs = DummyVecEnv([train.train_env_factory(cfg, r) for r in range(2)])
    ours.seed(4)
    theirs.seed(4)
    assert np.array_equal(ours.reset(), theirs.reset())
    rng = np.random.default_rng(2)
    ends = 0
    for _ in range(70):
        a = actions(rng, 2)
        mine, sb3 = ours.step(a), theirs.step(a)
        for x, y in zip(mine[:3], sb3[:3], strict=True):
            assert np.array_equal(x, y)
        for d1, d2 in zip(mine[3], sb3[3], strict=True):
            assert d1["TimeLimit.truncated"] == d2["TimeLimit.truncated"]
            assert ("terminal_observation" in d1) == ("terminal_observation" in d2)
            if "terminal_observation" in d1:
                assert np.array_equal(d1["terminal_observation"], d2["terminal_observation"])
                # SB3's VecMonitor sums the float32 rewards, its Monitor the float64 ones (rounded to 1e-6)
                assert d1["episode"]["r"] == pytest.approx(d2["episode"]["r"], rel=1e-6)
                assert d1["episode"]["l"] == d2["episode"]["l"]
                ends += 1
    assert ends >= 4


def test_scara_train_vector_env_trains_plain_rl(tmp_path):
    cfg = TrainConfig(algo="ppo", base="none", history=0, vector_env=True, n_envs=4, steps=256, eval_every=10_000,
                      checkpoint_every=10_000, eval_at_start=False, quick_eval=True, n_train_paths=2, window=0.3,
                      net=(16, 16), drive="industrial", drive_range="industrial_train", payload_range=(1.0, 5.0),
                      zero_payload_fraction=0.0)
    venv = train.make_venv(cfg)
    assert isinstance(venv, VecMonitor) and isinstance(venv.venv, ScaraVecEnv) and venv.num_envs == 4
    venv.close()
    summary = train.train(cfg, tmp_path / "run", progress=False)
    assert summary["complete"] and summary["steps"] >= 256


def test_the_speed_benchmark_runs_quick():
    # the in-process modes only (this suite starts no worker processes); the lead times all three on a quiet machine
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=str(root), OMP_NUM_THREADS="1")
    out = subprocess.run([sys.executable, str(root / "benchmarks" / "vec_env_speed.py"), "--quick", "--modes",
                          "vector,dummy"], check=True, capture_output=True, text=True, env=env, timeout=110).stdout
    rows = [line.split("|")[1:-1] for line in out.splitlines() if line.startswith("| vector") or
            line.startswith("| dummy")]
    assert [r[0].strip() for r in rows] == ["vector", "dummy"]
    assert all(float(r[1]) > 0 for r in rows) and float(rows[0][2]) == 1.0
