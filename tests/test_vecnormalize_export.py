"""An SB3 model trained under ``VecNormalize``: ``python -m scara_training.export`` folds its statistics file into
the policy folder's normaliser, so the safe policy acts as SB3 does on what VecNormalize feeds it — SB3's own
``model.predict(vecnorm.normalize_obs(obs), deterministic=True)`` is the oracle."""

import json
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

import scara_gym
import scara_policies
from scara_policies import loading
from scara_training import export
from scara_training.residual import make_env
from tests.test_policies import against_sb3

TOLERANCE = 1e-6  #: |Δaction| between the numpy forward pass and SB3 (both float32)


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> tuple[Path, object, object]:
    """(a folder with model.zip and vecnormalize.pkl, the model, its VecNormalize): a SAC on the residual env
    whose observation statistics are set by hand far from (0, 1), and whose actor's output is scaled up so that
    its actions vary over the whole range."""
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    folder = tmp_path_factory.mktemp("vecnorm")
    venv = VecNormalize(DummyVecEnv([lambda: make_env(window=0.5)]), norm_obs=True, norm_reward=False,
                        clip_obs=3.0, epsilon=1e-4)
    rng = np.random.default_rng(0)
    size = venv.observation_space.shape[0]
    venv.obs_rms.mean = rng.normal(0.0, 2.0, size)
    venv.obs_rms.var = rng.uniform(0.05, 20.0, size)
    model = SAC("MlpPolicy", venv, policy_kwargs={"net_arch": [16, 16]}, seed=0, device="cpu")
    with torch.no_grad():
        model.actor.mu.weight.mul_(20.0)
    model.save(folder / "model.zip")
    venv.save(str(folder / "vecnormalize.pkl"))
    return folder, model, venv


def _observations(venv, n: int = 4000) -> np.ndarray:
    """Observations about the statistics' mean, a few standard deviations out (so that some are clipped)."""
    rng = np.random.default_rng(1)
    std = np.sqrt(venv.obs_rms.var)
    return (venv.obs_rms.mean + std * rng.normal(0.0, 2.0, (n, std.size))).astype(np.float32)


def _worst(policy, model, venv, obs: np.ndarray) -> float:
    """max |the safe policy's action (its normaliser, its numpy actor) − SB3's on VecNormalize's observation|."""
    safe = np.array([policy.actor(policy.normalizer(o)) for o in obs])
    sb3 = model.predict(venv.normalize_obs(obs), deterministic=True)[0]
    return float(np.abs(safe - sb3).max())


def test_an_exported_zip_with_its_statistics_acts_as_sb3_on_normalised_observations(trained, tmp_path):
    folder, model, venv = trained
    plain = shutil.copy(folder / "model.zip", tmp_path / "mine.zip")
    stats = shutil.copy(folder / "vecnormalize.pkl", tmp_path / "stats.pkl")
    assert export.main([str(plain), "--trust-pickle", "--env-id", scara_gym.RESIDUAL_ENV_ID, "--env-kwargs", "{}",
                        "--vecnormalize", str(stats)]) == 0
    meta = json.loads((tmp_path / "policy.json").read_text())
    assert meta["normalize"]["mean"] == venv.obs_rms.mean.tolist()
    assert meta["normalize"]["var"] == venv.obs_rms.var.tolist()
    assert (meta["normalize"]["epsilon"], meta["normalize"]["clip"]) == (1e-4, 3.0)
    policy = scara_policies.load(tmp_path)
    obs = _observations(venv)
    clipped = np.abs(venv.normalize_obs(obs)) == 3.0
    assert 0.01 < clipped.mean() < 0.5  # the comparison covers clipping, and not only clipping
    worst = _worst(policy, model, venv, obs)
    actions = model.predict(venv.normalize_obs(obs), deterministic=True)[0]
    print(f"\nmax |Δaction| = {worst:.2e} over {len(obs)} observations")
    assert worst <= TOLERANCE
    assert np.ptp(actions, axis=0).min() > 0.5  # the actions vary on every joint: not a comparison of constants


def test_without_the_statistics_the_export_would_act_otherwise(trained, tmp_path):
    """The oracle can fail: the same zip exported without --vecnormalize is far from SB3 on VecNormalize's input."""
    folder, model, venv = trained
    plain = shutil.copy(folder / "model.zip", tmp_path / "mine.zip")
    assert export.main([str(plain), "--trust-pickle", "--env-id", scara_gym.RESIDUAL_ENV_ID]) == 0
    policy = scara_policies.load(tmp_path)
    assert policy.normalizer is None
    obs = _observations(venv, 500)
    sb3 = model.predict(venv.normalize_obs(obs), deterministic=True)[0]
    assert float(np.abs(np.array([policy.actor(o) for o in obs]) - sb3).max()) > 0.1


def test_a_run_folder_takes_the_vecnormalize_pkl_beside_its_model_in_export_and_scara_eval(trained, tmp_path):
    """A scara-train style folder (model.zip, config.json) with a vecnormalize.pkl: the export and the pickle load
    (scara-eval --trust-pickle) both normalise; the exported folder acts as SB3 in whole episodes of the env."""
    folder, model, venv = trained
    run = shutil.copytree(folder, tmp_path / "run")
    (run / "config.json").write_text(json.dumps({"algo": "sac", "base": "inverse_dynamics"}))
    assert export.main([str(run), "--trust-pickle"]) == 0
    policy = scara_policies.load(run)
    assert _worst(policy, model, venv, _observations(venv, 1000)) <= TOLERANCE
    pickled, _ = loading.load_sb3_run(run)
    np.testing.assert_array_equal(pickled.normalizer.mean, policy.normalizer.mean)

    class Normalised:  # SB3's model on VecNormalize's observation: what SB3 runs in the training loop
        def predict(self, obs, deterministic):
            return model.predict(venv.normalize_obs(obs), deterministic=deterministic)

    worst, actions = against_sb3(Normalised(), policy, episodes=1, window=1.0)
    assert len(actions) >= 100 and worst <= TOLERANCE


def test_statistics_that_do_not_fit_are_refused_naming_what_is_wrong(trained, tmp_path, capsys):
    folder, _, venv = trained
    plain = str(shutil.copy(folder / "model.zip", tmp_path / "mine.zip"))
    args = [plain, "--trust-pickle", "--env-id", scara_gym.RESIDUAL_ENV_ID]
    assert export.main([*args, "--vecnormalize", str(tmp_path / "none.pkl")]) == 1
    assert "no such file" in capsys.readouterr().err
    other = tmp_path / "other.pkl"
    other.write_bytes(pickle.dumps({"mean": [0.0]}))
    assert export.main([*args, "--vecnormalize", str(other)]) == 1
    assert "not SB3's VecNormalize" in capsys.readouterr().err
    small = tmp_path / "small.pkl"
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    VecNormalize(DummyVecEnv([lambda: __import__("gymnasium").make("Pendulum-v1")])).save(str(small))
    assert export.main([*args, "--vecnormalize", str(small)]) == 1
    assert "statistics are of observations (3,)" in capsys.readouterr().err
    assert export.main([plain, "--trust-pickle"]) == 1  # a zip says nothing of its env
    assert "does not record the env" in capsys.readouterr().err
    assert not (tmp_path / "policy.json").exists()


def test_a_zoo_run_keeps_its_own_statistics_and_onnx_takes_none(trained, tmp_path, capsys):
    folder, _, _ = trained
    zoo = tmp_path / "Scara-Residual-v0_1"
    (zoo / "Scara-Residual-v0").mkdir(parents=True)
    (zoo / "Scara-Residual-v0" / "args.yml").write_text("{}\n")
    assert export.main([str(zoo), "--trust-pickle", "--vecnormalize", str(folder / "vecnormalize.pkl")]) == 1
    assert "its statistics are its own <env>/vecnormalize.pkl" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        export.main(["--onnx", str(folder), "--vecnormalize", str(folder / "vecnormalize.pkl")])
    assert "--vecnormalize, --env-id and --env-kwargs are for the export" in capsys.readouterr().err
