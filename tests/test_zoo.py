"""RL Zoo on scara-gym's ids, and any SB3 policy evaluated in the env and at the period it was trained in.

A short ``rl_zoo3.train`` run (2000 steps on ``Scara-Residual-v0``, observations normalised) is evaluated by
``scara-eval`` from the zoo's own files, and by an independent rollout (SB3's ``VecNormalize.normalize_obs`` and
``model.predict`` stepping ``gym.make("Scara-Residual-v0")``); its safe export evaluates to the same numbers.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import scara_gym
from scara_evals import cli

ROOT = Path(__file__).resolve().parents[1]
HYPERPARAMS = ROOT / "scara_training" / "hyperparams"
#: the README's RL Zoo command (tests/test_readme.py checks it is the README's)
README_ZOO = ("python -m rl_zoo3.train --algo sac --env Scara-Residual-v0 --gym-packages scara_gym --conf-file "
              "scara_training/hyperparams/sac.yml")
QUICK = ["--controllers", "none", "--ik", "none", "--no-figures", "--quiet", "--workers", "1"]


def _env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
                MUJOCO_GL="egl")


@pytest.fixture(scope="module")
def zoo_run(tmp_path_factory) -> Path:
    logs = tmp_path_factory.mktemp("zoo")
    cmd = [sys.executable, *README_ZOO.split()[1:]]
    cmd[cmd.index("--conf-file") + 1] = str(HYPERPARAMS / "sac.yml")  # the README runs it from the repository
    cmd += ["-n", "2000", "-f", str(logs), "--seed", "0", "--eval-freq", "-1",
            "--hyperparams", "normalize:True", "learning_starts:1900", "batch_size:32"]
    res = subprocess.run(cmd, cwd=logs, env=_env(), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    return logs / "sac" / "Scara-Residual-v0_1"


def _report_row(folder: Path) -> dict:
    return json.loads((folder / "metrics.json").read_text())["scenarios"]["report"][0]


def _independent_rms_mm(run: Path) -> float:
    """The report scenario rolled out by SB3's own objects on the registered id: RMS ‖e_p‖ [mm]."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    model = SAC.load(run / "Scara-Residual-v0.zip", device="cpu")
    stats = VecNormalize.load(str(run / "Scara-Residual-v0" / "vecnormalize.pkl"),
                              DummyVecEnv([lambda: gym.make("Scara-Residual-v0")]))
    env = gym.make("Scara-Residual-v0", payload_mass=3.0)
    obs, info = env.reset(seed=0)
    errors, done = [info["error"]], False
    while not done:
        action = model.predict(stats.normalize_obs(obs), deterministic=True)[0]
        obs, _, terminated, truncated, info = env.step(action)
        errors.append(info["error"])
        done = terminated or truncated
    e = np.linalg.norm(np.array(errors)[:, :3], axis=1)
    return 1e3 * float(np.sqrt(np.mean(e ** 2)))


@pytest.mark.slow  # RL Zoo
def test_the_zoo_trains_on_the_residual_id_and_scara_eval_evaluates_what_it_saved(zoo_run, tmp_path):
    assert (zoo_run / "Scara-Residual-v0" / "vecnormalize.pkl").is_file()
    assert cli.main(["--policy", str(zoo_run), "--trust-pickle", *QUICK, "--out", str(tmp_path / "ev")]) == 0
    row = _report_row(tmp_path / "ev")
    assert row["pos_rms_mm"] == pytest.approx(_independent_rms_mm(zoo_run), rel=1e-12)
    assert 0 < row["pos_rms_mm"] < 5.0  # the base controller keeps an untrained residual on the path


@pytest.mark.slow  # RL Zoo
def test_the_safe_export_of_a_zoo_run_carries_env_and_normalisation(zoo_run, tmp_path):
    folder = shutil.copytree(zoo_run, tmp_path / "exported")
    res = subprocess.run([sys.executable, "-m", "scara_training.export", str(folder), "--trust-pickle"], env=_env(),
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    meta = json.loads((folder / "policy.json").read_text())
    assert meta["env"]["inner_controller"] == "inverse_dynamics" and meta["env"]["control_dt"] == 0.01
    assert len(meta["normalize"]["mean"]) == 33
    assert cli.main(["--policy", str(folder), *QUICK, "--out", str(tmp_path / "safe")]) == 0  # no pickle
    assert cli.main(["--policy", str(zoo_run), "--trust-pickle", *QUICK, "--out", str(tmp_path / "zoo")]) == 0
    safe, zoo = _report_row(tmp_path / "safe"), _report_row(tmp_path / "zoo")
    for key in ("pos_rms_mm", "pos_max_mm", "ori_rms_mrad", "tau_peak_d3"):
        assert safe[key] == pytest.approx(zoo[key], rel=1e-5), key  # float32 forward pass vs torch


@pytest.mark.slow  # RL Zoo
def test_a_plain_zip_runs_in_the_env_and_period_given_and_a_size_mismatch_says_what_to_pass(zoo_run, tmp_path,
                                                                                            capsys):
    plain = str(shutil.copy(zoo_run / "Scara-Residual-v0.zip", tmp_path / "residual.zip"))
    # a model file inside the zoo's folder takes the folder's env; the folder alone means its final model
    assert cli.main(["--policy", str(zoo_run / "Scara-Residual-v0.zip"), "--trust-pickle", *QUICK,
                     "--out", str(tmp_path / "a")]) == 0
    assert cli.main(["--policy", str(zoo_run), "--trust-pickle", *QUICK, "--out", str(tmp_path / "a2")]) == 0
    assert _report_row(tmp_path / "a")["pos_rms_mm"] == _report_row(tmp_path / "a2")["pos_rms_mm"]
    assert cli.main(["--policy", plain, "--trust-pickle", *QUICK, "--out", str(tmp_path / "b")]) == 1
    assert "does not record the env, period or normalisation" in capsys.readouterr().err  # never 1 ms by default
    assert cli.main(["--policy", plain, "--trust-pickle", "--env-id", "Scara-Track-v0", *QUICK,
                     "--out", str(tmp_path / "b")]) == 1
    err = capsys.readouterr().err
    assert "observes (33,) but Scara-Track-v0 gives (41,)" in err and "--env-id Scara-Residual-v0" in err
    assert not (tmp_path / "b").exists()
    args = ["--policy", plain, "--trust-pickle", "--env-id", "Scara-Residual-v0", *QUICK]
    assert cli.main([*args, "--out", str(tmp_path / "c")]) == 0
    for bad, match in (('{"control_dt": 0.0105}', "control_dt"), ('{"contol_dt": 0.02}', "contol_dt not a policy"),
                       ('{"payload_mass": 5}', "the scenario's"), ('{"base": "this:s"}', "base must be one of"),
                       ('{"residual_scale": [1, 2]}', "residual_scale must be")):
        assert cli.main([*args, "--env-kwargs", bad, "--out", str(tmp_path / "d")]) == 1
        assert match in capsys.readouterr().err and not (tmp_path / "d").exists()


@pytest.mark.parametrize("text, match", [
    ("[1, 2]", "JSON object"), ("{control_dt: 1}", "JSON object"), ('{"base": "pd_gravity"}', "base is a"),
])
def test_bad_env_kwargs_are_refused_before_anything_runs(text, match, tmp_path, capsys):
    out = tmp_path / "ev"
    assert cli.main(["--controllers", "pd_gravity", "--env-kwargs", text, *QUICK[2:], "--out", str(out)]) == 1
    assert match in capsys.readouterr().err and not out.exists()


def test_env_kwargs_are_refused_for_a_policy_folder_that_records_its_env(tmp_path, capsys):
    import scara_policies

    folder = str(scara_policies.SHIPPED["residual-id"])
    out = tmp_path / "ev"
    assert cli.main(["--policy", folder, "--env-kwargs", "{}", *QUICK, "--out", str(out)]) == 1
    assert "records its own env" in capsys.readouterr().err and not out.exists()
    assert cli.main(["--controllers", "pd_gravity", "--env-id", "Scara-Track-v0", *QUICK[2:], "--out", str(out)]) == 1
    assert "no --policy is one" in capsys.readouterr().err and not out.exists()


@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_every_hyperparameter_entry_is_scara_trains_set_up_and_builds_its_env(algo):
    from scara_policies.residual_env import TASK_DEFAULTS
    from scara_training.config import TrainConfig
    from scara_training.residual import PathPool

    entries, train = yaml.safe_load((HYPERPARAMS / f"{algo}.yml").read_text()), TrainConfig()
    assert set(entries) == {scara_gym.ENV_ID, scara_gym.RESIDUAL_ENV_ID}
    for env_id, hp in entries.items():
        assert (hp["n_timesteps"], hp["learning_rate"], hp["gamma"]) == (train.steps, train.learning_rate, train.gamma)
        if algo != "ppo":
            assert (hp["batch_size"], hp["buffer_size"], hp["learning_starts"]) == \
                (train.batch_size, train.buffer_size, train.learning_starts)
        assert hp["policy_kwargs"] == f"dict(net_arch={list(train.net)})"
        (wrapper, kwargs), = hp["env_wrapper"][0].items()
        assert wrapper == "scara_training.residual.PathPool"
        assert kwargs == {"n_paths": train.n_train_paths, "path_seed": train.train_path_seed}
        if env_id == scara_gym.ENV_ID:  # plain RL: the residual task's period and reward
            assert {k: hp["env_kwargs"][k] for k in TASK_DEFAULTS if k != "residual_scale"} == \
                {k: v for k, v in TASK_DEFAULTS.items() if k != "residual_scale"}
        env = gym.make(env_id, **hp["env_kwargs"])
        pool = PathPool(env, **{**kwargs, "n_paths": 2})
        assert (pool.payload_range, pool.zero_payload_fraction) == (train.payload_range, train.zero_payload_fraction)
        obs, _ = pool.reset(seed=0)
        assert env.observation_space.shape == obs.shape and env.unwrapped.dt == 0.01
        assert hp["env_kwargs"]["window"] == train.window


@pytest.mark.slow  # RL Zoo's own callback builder: the zoo extra, which `make test-all` installs
@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_every_hyperparameter_entry_puts_torch_on_one_thread_when_the_zoo_trains(algo):
    import torch
    from rl_zoo3.utils import get_callback_list
    from stable_baselines3 import PPO

    from scara_training.zoo import OneTorchThread

    entries = yaml.safe_load((HYPERPARAMS / f"{algo}.yml").read_text())
    before = torch.get_num_threads()
    try:
        for hp in entries.values():
            callbacks = get_callback_list(hp)  # as RL Zoo builds them from the file
            assert [type(c) for c in callbacks] == [OneTorchThread]
            torch.set_num_threads(3)
            model = PPO("MlpPolicy", "Pendulum-v1", n_steps=16, batch_size=16, n_epochs=1, device="cpu", seed=0)
            model.learn(16, callback=callbacks)
            assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)


@pytest.mark.parametrize("threads", [0, -1, 1.5, True])
def test_the_thread_callback_refuses_a_count_that_is_not_a_whole_positive_number(threads):
    from scara_training.zoo import OneTorchThread

    with pytest.raises(ValueError, match="threads must be a whole number"):
        OneTorchThread(threads)


ZOO_THREADS = """
import sys, torch
from rl_zoo3.train import train
print("before", torch.get_num_threads(), flush=True)
sys.argv = ["rl_zoo3.train", *sys.argv[1:]]
train()
print("after", torch.get_num_threads(), flush=True)
"""


@pytest.mark.slow  # RL Zoo
def test_the_readme_zoo_line_trains_with_torch_on_one_thread_whatever_omp_num_threads_says(tmp_path):
    args = README_ZOO.split()[3:]
    args[args.index("--conf-file") + 1] = str(HYPERPARAMS / "sac.yml")
    args += ["-n", "300", "-f", str(tmp_path), "--seed", "0", "--eval-freq", "-1",
             "--hyperparams", "learning_starts:200", "batch_size:32"]
    res = subprocess.run([sys.executable, "-c", ZOO_THREADS, *args], cwd=tmp_path,
                         env=dict(_env(), OMP_NUM_THREADS="3"), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    lines = [line for line in res.stdout.splitlines() if line.startswith(("before ", "after "))]
    assert len(lines) == 2 and int(lines[0].split()[1]) > 1  # torch starts on more than one thread (here, 2 cores)
    assert lines[1] == "after 1"  # the zoo trained on one
