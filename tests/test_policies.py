"""Policy files without pickles: the numpy forward pass of an exported model is SB3's own deterministic action, the
shipped residual-id is its model.zip, the loader names what is wrong, and a core install (no torch, no SB3)
evaluates the shipped policy."""

import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import scara_policies
from scara_policies.features import Features
from scara_training.export import export
from scara_training.residual import make_env

ROOT = Path(__file__).resolve().parents[1]
TOLERANCE = 1e-5  #: |Δaction| allowed between the numpy forward pass and SB3 (both float32)


def against_sb3(model, policy, episodes: int = 2, window: float = 1.5) -> tuple[float, np.ndarray]:
    """(max |numpy action − SB3 predict|, SB3's actions) over whole episodes of the residual env driven by SB3.

    SB3 sees the features of the training wrapper's formula on its own :class:`Features` (reset per episode);
    the loaded policy sees only the base observation and ``info``, as in an evaluation (its own feature state)."""
    env = gym.make("Scara-Track-v0", **{**policy.env_kwargs(), "window": window, "payload_mass": 3.0})
    feats, worst, actions = Features.from_spec(policy.features.spec()), 0.0, []
    for episode in range(episodes):
        obs, info = env.reset(seed=episode)
        feats.reset()
        f = feats(obs, step=False)
        while True:
            ref, _ = model.predict(f, deterministic=True)
            worst = max(worst, float(np.abs(policy(obs, info) - ref).max()))
            actions.append(ref)
            obs, _, term, trunc, info = env.step(ref)
            f = feats(obs)
            if term or trunc:
                break
    env.close()
    return worst, np.array(actions)


def _fresh(algo: str):
    """A small SB3 model on the residual env, not zero-initialised: SAC trained briefly, TD3 and PPO as built
    (PPO's output layer scaled up, so that its actions reach the bounds and get clipped)."""
    from stable_baselines3 import PPO, SAC, TD3
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: make_env(window=0.5)])
    if algo == "sac":
        model = SAC("MlpPolicy", venv, policy_kwargs={"net_arch": [16, 16]}, learning_starts=50, batch_size=32,
                    buffer_size=1000, seed=0, device="cpu")
        return model.learn(150)
    if algo == "td3":
        return TD3("MlpPolicy", venv, policy_kwargs={"net_arch": [16, 16]}, seed=0, device="cpu")
    model = PPO("MlpPolicy", venv, policy_kwargs={"net_arch": [16]}, n_steps=64, batch_size=32, seed=0, device="cpu")
    with __import__("torch").no_grad():
        model.policy.action_net.weight.mul_(300.0)
    return model


@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_the_exported_policy_acts_as_sb3_predict(algo, tmp_path):
    model = _fresh(algo)
    export(model, {"algo": algo}, tmp_path, name="fresh")
    policy = scara_policies.load(tmp_path)
    worst, actions = against_sb3(model, policy)
    print(f"\n{algo}: max |Δaction| = {worst:.2e} over {len(actions)} observations")
    assert len(actions) >= 300 and worst <= TOLERANCE
    assert np.ptp(actions, axis=0).min() > 0.05  # the actions vary on every joint: the comparison is not of zeros
    if algo == "ppo":
        assert (np.abs(actions) == 1.0).any()  # and some are clipped to the bounds


def test_the_shipped_residual_id_is_its_model_zip():
    from scara_policies.loading import load_model

    folder = scara_policies.SHIPPED["residual-id"]
    meta = json.loads((folder / "policy.json").read_text())
    assert meta["trained"]["source"]["sha256"] == hashlib.sha256((folder / "model.zip").read_bytes()).hexdigest(), \
        "policy.* are not the export of model.zip: run " \
        "`python -m scara_training.export scara_policies/residual-id --trust-pickle`"
    model = load_model(folder / "model.zip", "sac")
    policy = scara_policies.load(folder)
    worst, actions = against_sb3(model, policy)
    print(f"\nresidual-id: max |Δaction| = {worst:.2e} over {len(actions)} observations")
    assert worst <= TOLERANCE and np.ptp(actions, axis=0).min() > 0.05
    env = policy.env_kwargs()
    assert env["control_dt"] == 0.01 and env["residual_scale"] == (0.02, 0.02, 0.2, 0.02)
    assert type(env["inner_controller"]).__name__ == "InverseDynamics" and env["position_scale"] == 2e-4


def test_the_shipped_residual_adaptive_is_its_model_zip():
    """The shipped method's seed 0: its safe files act as its SB3 model.zip, on the adaptive base with history."""
    from scara_policies.loading import load_model

    folder = scara_policies.SHIPPED["residual-adaptive"]
    policy = scara_policies.load(folder)
    worst, actions = against_sb3(load_model(folder / "model.zip", "sac"), policy)
    print(f"\nresidual-adaptive: max |Δaction| = {worst:.2e} over {len(actions)} observations")
    assert worst <= TOLERANCE and np.ptp(actions, axis=0).min() > 0.01
    assert type(policy.env_kwargs()["inner_controller"]).__name__ == "Adaptive" and policy.features.history == 4
    for seed in scara_policies.SEEDS:  # every seed ships its safe files, trained with the same settings but the seed
        config = json.loads((seed / "config.json").read_text())
        assert scara_policies.is_policy_folder(seed) and config == {**json.loads(
            (folder / "config.json").read_text()), "seed": config["seed"]}
    assert [json.loads((s / "config.json").read_text())["seed"] for s in scara_policies.SEEDS] == [0, 1, 2, 3, 4]


def test_the_drive_methods_seeds_are_its_config_on_the_identified_base(monkeypatch):
    """make train-drive's five seeds: the safe files of residual_drive.toml's settings but the seed; each loads, and
    its base is computed torque + integral on the model identified on the scenario's drive."""
    from scara_evals import learned
    from scara_policies.loading import load_policy
    from scara_training import config as settings

    wanted = settings.TrainConfig.from_dict(settings.read_file(
        ROOT / "scara_training" / "configs" / "residual_drive.toml")).to_dict()
    for k, folder in enumerate(scara_policies.DRIVE_SEEDS):
        assert settings.TrainConfig.from_run(folder / "config.json").to_dict() == {**wanted, "seed": k}
        policy = scara_policies.load(folder)
        assert policy.base == "computed_torque_integral_identified" and policy.features.history == 8
    monkeypatch.setattr(learned, "identified_on", lambda drive: type("I", (), {"model": None, "robot_seconds": 70.0}))
    _, kwargs = load_policy(folder, base_kwargs=learned.policy_loader({"drive": "industrial"}))
    base = kwargs["inner_controller"]
    assert type(base).__name__ == "ComputedTorqueIntegralIdentified" and base.datasheet == learned.datasheet_of(
        "industrial")


def test_a_new_episode_resets_the_error_integral():
    policy = scara_policies.load(scara_policies.SHIPPED["residual-id"])
    env = gym.make("Scara-Track-v0", **policy.env_kwargs(), window=0.5, payload_mass=6.0)
    obs, info = env.reset(seed=0)
    first = policy(obs, info)
    for _ in range(30):
        obs, *_, info = env.step(policy(obs, info))
    assert np.abs(policy.features.integral).max() > 0
    obs, info = env.reset(seed=0)  # t goes back: a new episode, the integral starts from zero again
    assert np.array_equal(policy(obs, info), first) and not policy.features.integral.any()


def _broken(folder: Path, change) -> Path:
    meta = json.loads((folder / "policy.json").read_text())
    change(meta)
    (folder / "policy.json").write_text(json.dumps(meta))
    return folder


@pytest.mark.parametrize("change, match", [
    (lambda m: m.update(version=2), "version 2 is not one this scara-gym reads"),
    (lambda m: m.update(format="pickle"), "format must be 'scara-gym-policy'"),
    (lambda m: m["architecture"].update(layers=[33, 64, 4]), "policy.safetensors must hold exactly"),
    (lambda m: m["architecture"].update(layers=[30, 64, 64, 4]), "must run from the 33 features to the 4 actions"),
    (lambda m: m["architecture"].update(activation="gelu"), "architecture.activation must be one of relu, tanh"),
    (lambda m: m["architecture"].update(action_low=[1, 1, 1, 1]), "action_low/action_high must be four finite"),
    # finite in float64, infinite in the float32 the policy computes in: it would output NaN
    (lambda m: m["architecture"].update(action_low=[-1e300] * 4, action_high=[1e300] * 4), r"within ±1e\+06"),
    (lambda m: m["env"].update(inner_controller="os.system"), "env.inner_controller must be one of pd_gravity"),
    (lambda m: m["env"].update(control_dt=0.02), r"env.control_dt \(0.02\) must equal features.control_dt"),
    (lambda m: m["env"].update(payload_mass=3.0), "env: unknown keys payload_mass"),
    (lambda m: m["features"].update(kind="other"), "features.kind must be 'residual-v1'"),
    (lambda m: m["features"]["scales"].append(["secret", 1.0]), "features.scales must be a list of"),
])
def test_a_damaged_policy_json_is_refused_naming_the_field(change, match, tmp_path):
    folder = shutil.copytree(scara_policies.SHIPPED["residual-id"], tmp_path / "p")
    with pytest.raises(ValueError, match=match) as exc:
        scara_policies.load(_broken(folder, change))
    assert str(exc.value).startswith(f"{folder / 'policy.json'}: ")


@pytest.mark.parametrize("damage, match", [
    (lambda f: f.write_bytes(b"\x80\x04not safetensors"), "is not a readable safetensors file"),
    (lambda f: f.unlink(), "is not a policy folder: it has no policy.safetensors"),
])
def test_damaged_weights_are_refused(damage, match, tmp_path):
    folder = shutil.copytree(scara_policies.SHIPPED["residual-id"], tmp_path / "p")
    damage(folder / "policy.safetensors")
    with pytest.raises(ValueError, match=match):
        scara_policies.load(folder)


def test_a_core_install_evaluates_the_shipped_policy_without_torch_or_sb3(tmp_path):
    present = [n for n in ("residual-id", "residual-adaptive", "scratch-sac")
               if (ROOT / "scara_policies" / n / "policy.json").is_file()]  # the shipped folders, as files
    assert present[:2] == ["residual-id", "residual-adaptive"]
    code = f"""
import sys
for name in ("torch", "stable_baselines3", "scara_training"):
    sys.modules[name] = None  # any import of them fails: what a core install (no [train] extra) has
from scara_evals import cli
assert list(cli.shipped_policies()) == {present!r}
assert cli.main(["--controllers", "residual-adaptive", "--ik", "none", "--no-figures", "--quiet", "--workers", "1",
                 "--out", {str(tmp_path / "ev")!r}]) == 0
"""
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "MUJOCO_GL": "egl"})
    assert res.returncode == 0, res.stderr
    rows = json.loads((tmp_path / "ev" / "metrics.json").read_text())["scenarios"]["report"]
    assert [r["name"] for r in rows] == ["residual-adaptive"] and rows[0]["pos_rms_mm"] < 0.02  # ID alone: 0.60 mm


def test_a_policy_on_a_learned_base_is_never_made_on_the_nominal_model_silently():
    """Without its identified model and datasheet the learned base is refused, naming what to give; with them, it
    is made with them."""
    from scara_baselines.datasheet import Datasheet
    from scara_policies.policy import residual_env

    env = residual_env(base="computed_torque_integral_identified")
    policy = scara_policies.ResidualPolicy(lambda f: np.zeros(4, dtype=np.float32), env=env)
    assert policy.base == "computed_torque_integral_identified"
    with pytest.raises(ValueError, match="learns on the robot: make it with its identified= model and datasheet="):
        policy.env_kwargs()
    sheet = Datasheet(loop_delay=2e-3)
    assert policy.env_kwargs(datasheet=sheet)["inner_controller"].datasheet is sheet
