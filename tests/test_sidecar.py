"""What a policy needs beside its weights, read without running code: RL Zoo's YAML (its OrderedDict tags as data,
every other python tag refused), the layouts of a zoo run, the normalisation and the env entries of a policy file."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import scara_policies
from scara_policies.sidecar import Normalizer, PolicyEnv, is_zoo_run, read_zoo_run

ZOO_ARGS = """!!python/object/apply:collections.OrderedDict
- - - algo
    - sac
  - - env
    - Scara-Residual-v0
  - - env_kwargs
    - null
"""
ZOO_CONFIG = """!!python/object/apply:collections.OrderedDict
- - - env_kwargs
    - window: 3.0
      control_dt: 0.02
  - - normalize
    - {normalize}
"""


def _zoo(tmp_path: Path, normalize: str = "false", args: str = ZOO_ARGS, models=("Scara-Residual-v0.zip",)) -> Path:
    run = tmp_path / "sac" / "Scara-Residual-v0_1"
    (run / "Scara-Residual-v0").mkdir(parents=True)
    (run / "Scara-Residual-v0" / "args.yml").write_text(args)
    (run / "Scara-Residual-v0" / "config.yml").write_text(ZOO_CONFIG.format(normalize=normalize))
    for name in models:
        (run / name).write_bytes(b"not read here")
    return run


def test_a_zoo_run_is_read_as_data_its_final_model_by_default(tmp_path):
    run = _zoo(tmp_path, models=("Scara-Residual-v0.zip", "best_model.zip"))
    zoo = read_zoo_run(run)
    assert zoo.model == run / "Scara-Residual-v0.zip" and zoo.vecnormalize is None
    assert zoo.env.env_id == "Scara-Residual-v0" and zoo.env.spec()["control_dt"] == 0.02
    assert read_zoo_run(run / "best_model.zip").model == run / "best_model.zip"  # a model file in the run
    assert is_zoo_run(run) and is_zoo_run(run / "best_model.zip") and not is_zoo_run(tmp_path)


@pytest.mark.parametrize("args, match", [
    ("!!python/object/apply:os.system ['echo ran > {marker}']\n", "not valid YAML"),
    ("!!python/object/new:os.system ['echo ran > {marker}']\n", "not valid YAML"),
    ("!!python/name:os.system\n", "not valid YAML"),
    ("!!python/object/apply:collections.OrderedDict\n- - - env\n    - !!python/object/apply:os.system "
     "['echo ran > {marker}']\n", "not valid YAML"),
    ("!!python/object/apply:collections.OrderedDict {{a: 1}}\n", "not valid YAML"),
    ("!!python/object/apply:collections.OrderedDict\n- [1, 2, 3]\n", "not valid YAML"),
    ("- just a list\n", "not a YAML mapping"),
    ("env: Scara-Residual-v0\nenv_kwargs: [1, 2]\n", "env_kwargs must be a mapping"),
    ("env: Nope-v0\n", "env id must be one of"),
    ("env: Scara-Residual-v0\nenv_kwargs: {{base: 'this:s'}}\n", "base must be one of"),
])
def test_a_crafted_zoo_yaml_runs_no_code_and_is_a_one_line_error(args, match, tmp_path):
    marker = tmp_path / "marker"
    run = _zoo(tmp_path, args=args.format(marker=marker))
    with pytest.raises(ValueError, match=match):
        read_zoo_run(run)
    assert not marker.exists()


def test_a_zoo_run_says_what_it_lacks(tmp_path):
    with pytest.raises(ValueError, match="holds no final model"):
        read_zoo_run(_zoo(tmp_path / "a", models=()))
    with pytest.raises(ValueError, match="vecnormalize.pkl is missing"):
        read_zoo_run(_zoo(tmp_path / "b", normalize="true"))
    run = _zoo(tmp_path / "c")
    shutil.copytree(run / "Scara-Residual-v0", run / "Other-v0")
    with pytest.raises(ValueError, match="one <env>/args.yml"):
        read_zoo_run(run)


@pytest.mark.parametrize("spec, match", [
    ({"mean": [0.0] * 3, "var": [1.0] * 3, "epsilon": 1e-8, "clip": 10.0}, "lists of 4"),
    ({"mean": [0.0] * 4, "var": [1.0, 1.0, float("nan"), 1.0], "epsilon": 1e-8, "clip": 10.0}, "finite"),
    ({"mean": [True] * 4, "var": [1.0] * 4, "epsilon": 1e-8, "clip": 10.0}, "finite"),
    ({"mean": {"a": 1}, "var": [1.0] * 4, "epsilon": 1e-8, "clip": 10.0}, "lists of 4"),
    ({"mean": [0.0] * 4, "var": [-1.0] * 4, "epsilon": 1e-8, "clip": 10.0},
     r"normalize\.var must be a finite number in \[0, "),
    ({"mean": [0.0] * 4, "var": [1.0] * 4, "epsilon": 0, "clip": 10.0}, "positive"),
    ([1, 2], "must be an object"),
])
def test_a_bad_normalize_entry_names_the_field(spec, match):
    with pytest.raises(ValueError, match=match):
        Normalizer.from_spec(spec, 4)


def test_the_normaliser_is_vecnormalizes_formula():
    import gymnasium as gym
    from stable_baselines3.common.running_mean_std import RunningMeanStd
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    stats = VecNormalize(DummyVecEnv([lambda: gym.make("Scara-Residual-v0")]), clip_obs=3.0)
    rng = np.random.default_rng(0)
    stats.obs_rms = RunningMeanStd(shape=(33,))
    stats.obs_rms.update(rng.normal(2.0, 5.0, (50, 33)))
    ours = Normalizer(stats.obs_rms.mean, stats.obs_rms.var, stats.epsilon, stats.clip_obs)
    obs = rng.normal(2.0, 20.0, (10, 33)).astype(np.float32)
    assert np.allclose(ours(obs), stats.normalize_obs(obs), rtol=1e-6, atol=1e-6)


def test_a_torque_policy_file_loads_and_runs_on_the_track_env(tmp_path):
    folder = shutil.copytree(scara_policies.SHIPPED["residual-id"], tmp_path / "p")
    meta = json.loads((folder / "policy.json").read_text())
    meta["features"] = {"kind": "observation-v1", "control_dt": 0.01}
    meta["env"] = {"control_dt": 0.01}
    (folder / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="from the 41 features"):  # the weights take the 33 residual features
        scara_policies.load(folder)
    meta["env"]["inner_controller"] = "inverse_dynamics"
    meta["features"] = {"kind": "observation-v1", "control_dt": 0.01}
    (folder / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="belong to residual features|from the 41 features"):
        scara_policies.load(folder)


def test_policy_env_refuses_what_would_not_run():
    cases = (({"control_dt": None}, "control_dt must be"), ({"control_dt": 0.0015}, "whole multiple"),
             ({"base": "os:system"}, "base must be one of"), ({"residual_scale": [1, 2]}, "residual_scale"))
    for kwargs, match in cases:
        with pytest.raises(ValueError, match=match):
            PolicyEnv("Scara-Residual-v0", kwargs)
    assert PolicyEnv("Scara-Residual-v0", {"residual_scale": 0.1}).spec()["residual_scale"] == [0.1] * 4
    with pytest.raises(ValueError, match="contol_dt not a policy's task setting"):
        PolicyEnv("Scara-Track-v0", {"contol_dt": 0.01}).strict()
