"""Residual RL: the untrained residual env is the inverse-dynamics baseline; the training machinery works.

The result itself (the shipped policy against inverse dynamics) is measured by `make train`, not here.
"""

import hashlib
import json
import os
import re
import shutil
import signal
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import scara_baselines
import scara_policies
from scara_evals.metrics import metrics
from scara_evals.rollout import rollout
from scara_policies.features import CONTROL_DT, N_FEATURES, Features
from scara_policies.loading import load_model, load_sb3_run
from scara_policies.policy import make_env_kwargs
from scara_policies.residual_env import TASK_DEFAULTS
from scara_training import cli, train
from scara_training.config import TrainConfig
from scara_training.residual import make_env, zero_last_layer
from scara_training.run_folder import where_it_stands

TRACKING = ("pos_rms_mm", "pos_max_mm", "pos_rms_mm_x", "pos_rms_mm_y", "pos_rms_mm_z", "ori_rms_mrad",
            "ori_max_mrad", "steady_state_mm", "itae", "tau_rms_theta1", "tau_peak_d3", "tau_sq_integral",
            "energy_j", "saturation_fraction", "chattering_per_s")


def sb3_policy(model) -> scara_policies.ResidualPolicy:
    """An SB3 model as a ``policy(obs, info)`` on the residual env's base observation (inverse dynamics)."""
    return scara_policies.ResidualPolicy(scara_policies.predict_actor(model), Features(CONTROL_DT))


def residual_env_kwargs(**overrides) -> dict:
    """Scara-Track-v0 kwargs of the residual env on inverse dynamics, at the residual task's period and reward."""
    return make_env_kwargs({**scara_policies.residual_env(CONTROL_DT), **overrides})


@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_untrained_residual_policy_is_the_inverse_dynamics_baseline(algo):
    from stable_baselines3.common.vec_env import DummyVecEnv

    cfg = TrainConfig(algo=algo)
    model = train.make_model(cfg, DummyVecEnv([lambda: make_env(window=1.0)]), None)
    residual = rollout(sb3_policy(model), seed=0, **residual_env_kwargs(hold_time=0.5))
    base = rollout(scara_baselines.make("inverse_dynamics"), seed=0, control_dt=0.01, hold_time=0.5)
    m_res, m_base = metrics(residual), metrics(base)
    for key in TRACKING:
        assert m_res[key] == pytest.approx(m_base[key], abs=1e-9, rel=0), key
    assert np.abs(residual.tau - base.tau).max() == 0.0


def test_features_shape_and_zero_layer():
    env = make_env(window=0.5)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (N_FEATURES,) and obs.dtype == np.float32
    with pytest.raises(ValueError, match="output layer"):
        zero_last_layer(type("M", (), {"policy": object()})())


#: the first version's settings (the residual on inverse dynamics, no history, no delay, no step-0 evaluation), which
#: the machinery tests below train with; TrainConfig's defaults are the shipped method's
FIRST_VERSION = dict(base="inverse_dynamics", history=0, position_scale=0.001, eval_at_start=False,
                     train_torque_delay=0.0, eval_torque_delay=0.0)
SMOKE = TrainConfig(**FIRST_VERSION, steps=300, learning_starts=100, eval_every=200, checkpoint_every=100,
                    quick_eval=True, n_train_paths=1, window=1.0, buffer_size=2000, batch_size=32, net=[16, 16])


def tensorboard_evaluations(out) -> dict[str, list[tuple[int, float]]]:
    """(step, value) of every ``eval/`` scalar in all the run's TensorBoard event files (SB3's and tb/eval/), by tag."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    found: dict[str, list[tuple[int, float]]] = {}
    for folder in sorted({p.parent for p in (out / "tb").rglob("events.out.tfevents.*")}):
        acc = EventAccumulator(str(folder))
        acc.Reload()
        for tag in (t for t in acc.Tags()["scalars"] if t.startswith("eval/")):
            found.setdefault(tag, []).extend((e.step, e.value) for e in acc.Scalars(tag))
    return found


def assert_tensorboard_has_the_evaluations(out):
    """Every evaluation of eval.json is in TensorBoard at its step, and no other (each tag: one value per step)."""
    history = json.loads((out / "eval.json").read_text())
    tb = tensorboard_evaluations(out)
    steps = [h["steps"] for h in history]
    assert {tag: [s for s, _ in v] for tag, v in tb.items()} == {tag: steps for tag in tb}
    assert [v for _, v in tb.get("eval/mean_pos_rms_mm", [])] == pytest.approx(
        [h["mean_pos_rms_mm"] for h in history], rel=1e-6)
    if history:
        assert tb["eval/report/pos_rms_mm"] == [(h["steps"], pytest.approx(h["report"]["pos_rms_mm"], rel=1e-6))
                                                for h in history]
    assert not [p for p in (out / "tb").rglob("*") if "partial" in p.name]


def test_verify_names_the_base_it_compares_with(capsys):
    """verify.json's comparisons hold the base's metrics under the base's name, the one the policy file records; a
    policy on torques directly (no base) is refused."""
    from scara_training import verify

    shipped = Path(scara_policies.__file__).parent
    for name, base in (("residual-adaptive", "adaptive"), ("residual-id", "inverse_dynamics")):
        assert json.loads((shipped / name / "policy.json").read_text())["env"]["inner_controller"] == base
        assert verify.base_of(scara_policies.load(shipped / name)) == base
    assert verify.main([str(shipped / "scratch-sac"), "--paths", "0"]) == 1
    assert "acts on torques directly (no base controller)" in capsys.readouterr().err


def test_evaluations_reach_tensorboard_once_each_at_their_steps(tmp_path):
    """eval_events through torch's SummaryWriter, read back by TensorBoard's own EventAccumulator; a second call
    writes nothing new, and a partial folder a killed session left is removed."""
    from scara_training.eval_events import FOLDER, write_evaluations

    history = [{"steps": s, "mean_pos_rms_mm": m, "report": {"pos_rms_mm": m, "saturation_fraction": 0.5}}
               for s, m in ((0, 2.0), (5000, 1.25))]
    (tmp_path / FOLDER / ".events.out.tfevents.000001.step-5000.99.partial").mkdir(parents=True)
    assert write_evaluations(tmp_path, history) == 2 and write_evaluations(tmp_path, history) == 0
    assert sorted(p.name for p in (tmp_path / FOLDER).iterdir()) == [
        "events.out.tfevents.000000.step-0", "events.out.tfevents.000001.step-5000"]
    assert tensorboard_evaluations(tmp_path) == {
        "eval/mean_pos_rms_mm": [(0, 2.0), (5000, 1.25)], "eval/report/pos_rms_mm": [(0, 2.0), (5000, 1.25)],
        "eval/report/saturation_fraction": [(0, 0.5), (5000, 0.5)]}


@pytest.mark.slow  # real training
def test_smoke_train_save_resume_evaluate(tmp_path):
    out = tmp_path / "run"
    summary = train.train(SMOKE, out, progress=False)
    assert summary["steps"] == 300 and summary["complete"] and not summary["interrupted"]
    # where the wall time went: every part timed, their sum within the session's wall time
    profile = summary["profile_s"]
    assert set(profile) == {"updates", "env", "evaluation", "checkpoint", "other", "wall"}
    assert all(profile[k] > 0 for k in ("updates", "env", "evaluation", "checkpoint"))
    assert sum(v for k, v in profile.items() if k != "wall") == pytest.approx(profile["wall"], rel=1e-9)
    from stable_baselines3 import SAC

    assert SAC.train.__module__.startswith("stable_baselines3")  # the timer is gone from the class after the run
    state = json.loads((out / "state.json").read_text())
    assert state["step"] == 300 and state["checkpoint"] == "checkpoints/step-000000300"
    for name in ("config.json", "model.zip", "final.zip", "eval.json", "summary.json", "tb",
                 *(f"{state['checkpoint']}/{n}" for n in ("model.zip", "replay_buffer.pkl", "eval.json", "best.zip"))):
        assert (out / name).exists(), name
    assert [p.name for p in (out / "checkpoints").iterdir()] == ["step-000000300"]  # older ones dropped
    assert not [p for p in out.rglob("*") if "partial" in p.name or ".tmp" in p.name]  # every write was atomic
    history = json.loads((out / "eval.json").read_text())
    assert [h["steps"] for h in history] == [200] and "mean_pos_rms_mm" in history[0]
    assert_tensorboard_has_the_evaluations(out)  # (SB3's logger would dump it at its next dump, after step 300)
    assert state["best_step"] == 200 and (out / "model.zip").read_bytes() == \
        (out / "checkpoints/step-000000300/best.zip").read_bytes()
    # the SHA-256 of every file the run wrote; the safe files are the best model's (step 200), not the last one's
    ckpt = out / state["checkpoint"]
    assert state["sha256"] == {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in ckpt.iterdir()}
    assert {"model.zip", "best.zip", "replay_buffer.pkl", "eval.json", "policy.json", "policy.safetensors"} <= \
        set(state["sha256"])
    assert acts_as(scara_policies.load(out), load_model(out / "model.zip", "sac"))
    assert not acts_as(scara_policies.load(out), load_model(out / "final.zip", "sac"))
    # resume continues from the checkpoint up to --steps, the total
    cfg2 = replace(TrainConfig.from_run(out / "config.json"), steps=500)
    for events in (out / "tb" / "eval").iterdir():  # as if killed between a commit and its evaluation's event file
        events.unlink()
    summary2 = train.train(cfg2, out, resume=True, progress=False)
    assert summary2["steps"] == 500 and load_model(out / "final.zip", "sac").num_timesteps == 500
    assert [h["steps"] for h in json.loads((out / "eval.json").read_text())] == [200, 400]
    assert_tensorboard_has_the_evaluations(out)  # (the resume wrote the one of step 200 again)
    assert acts_as(scara_policies.load(out), load_model(out / "model.zip", "sac"))
    # the run folder evaluates through the evals
    policy, kw = load_sb3_run(out)
    log = rollout(policy, seed=0, **{**kw, "window": 0.5, "hold_time": 0.0})
    assert np.isfinite(metrics(log)["pos_rms_mm"])


def test_cli_refuses_to_overwrite_and_bad_resume(tmp_path, capsys):
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "config.json").write_text("{}")
    assert cli.main(["--out", str(tmp_path / "r"), "--steps", "10"]) == 1
    assert cli.main(["--out", str(tmp_path / "r"), "--resume", "--steps", "10"]) == 1
    assert cli.main(["--out", str(tmp_path / "empty"), "--resume", "--steps", "10"]) == 1
    err = capsys.readouterr().err
    assert "exists and is not empty (it has a config.json but no state.json: nothing to resume)" in err
    assert "is not a resumable run folder: no state.json (it has a config.json" in err
    assert f"{tmp_path / 'empty'} is not a resumable run folder: no state.json" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"] and listing(tmp_path / "r") == ["config.json"]
    with pytest.raises(ValueError, match="not a training run folder"):
        load_sb3_run(tmp_path / "empty")


def acts_as(policy, model) -> bool:
    """Whether the loaded policy's forward pass gives SB3's deterministic actions on random features."""
    feats = np.random.default_rng(0).normal(size=(64, N_FEATURES)).astype(np.float32)
    return bool(np.abs(policy.actor(feats) - model.predict(feats, deterministic=True)[0]).max() <= 1e-5)


def listing(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.mark.parametrize("option, value, bound", [
    ("--steps", "0", "in [1, 10**9]"), ("--steps", "-5", "in [1, 10**9]"), ("--checkpoint-every", "0", "in [1, 10**9]"),
    ("--eval-every", "0", "in [1, 10**9]"), ("--n-envs", "0", "in [1, 64]"), ("--n-envs", "65", "in [1, 64]"),
    ("--seed", "-1", "in [0, 2**32 - 1]"), ("--learning-starts", "-1", "in [0, 10**9]"),
    ("--position-scale", "0", "in [1e-09, 10]"), ("--position-scale", "nan", "in [1e-09, 10]"),
    ("--position-scale", "inf", "in [1e-09, 10]"), ("--position-scale", "-0.001", "in [1e-09, 10]"),
    ("--eval-torque-delay", "0.0015", "in [0, 0.05] and a whole multiple of the physics step 0.001 s (0: none)"),
    ("--eval-torque-delay", "-0.001", "in [0, 0.05] and a whole multiple of the physics step 0.001 s (0: none)"),
    ("--eval-torque-delay", "0.06", "in [0, 0.05] and a whole multiple of the physics step 0.001 s (0: none)"),
])
def test_every_numeric_option_names_its_bound_before_anything_is_created(option, value, bound, tmp_path, capsys):
    argv = ["--out", str(tmp_path / "r"), option, value] + (["--steps", "50"] if option != "--steps" else [])
    with pytest.raises(SystemExit) as exc:
        cli.main(argv + ["--no-progress"])
    assert exc.value.code == 2
    assert f"argument {option}: must be {bound}, got {value}" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("key, value, match", [
    ("checkpoint_every", 0, r"checkpoint_every \(--checkpoint-every\) must be in \[1, 10\*\*9\], got 0"),
    ("steps", -5, r"steps \(--steps\) must be in \[1, 10\*\*9\], got -5"),
    ("batch_size", 0, r"batch_size \(--batch-size\) must be in \[1, 10\*\*7\]"),
    ("gamma", 1.5, r"gamma \(--gamma\) must be in \[0, 1\]"),
    ("n_envs", 2.0, r"n_envs \(--n-envs\) must be in \[1, 64\], got 2.0 \(not an integer\)"),
    ("net", [], r"net \(--net\) must be a list of 1 to 16"), ("algo", "dqn", "algo .* must be one of sac, td3, ppo"),
])
def test_train_checks_its_config_before_anything_is_created(key, value, match, tmp_path):
    with pytest.raises(ValueError, match=match):
        train.train(replace(SMOKE, **{key: value}), tmp_path / "r", progress=False)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow  # real training
def test_resume_keeps_the_run_settings_and_a_full_disk_keeps_the_last_checkpoint(tmp_path, capsys, monkeypatch):
    out = tmp_path / "run"
    assert cli.main(["--out", str(out), "--resume", "--steps", "400", "--seed", "3", "--eval-every", "5"]) == 1
    assert "--seed, --eval-every cannot be given with it" in capsys.readouterr().err
    # the disk fills up while the second checkpoint is written: the first one stands, nothing half-written
    real, calls = train.Run._write_checkpoint, []

    def full_disk(self, folder, step):
        calls.append(step)
        if len(calls) == 2:
            (folder / "model.zip").write_bytes(b"half a mod")
            raise OSError(28, "No space left on device")
        real(self, folder, step)

    monkeypatch.setattr(train.Run, "_write_checkpoint", full_disk)
    with pytest.raises(OSError, match="No space left"):
        train.train(SMOKE, out, progress=False)
    assert "holds its checkpoint of step 0; --resume continues it" in where_it_stands(out)
    state = json.loads((out / "state.json").read_text())
    assert state["step"] == 0 and listing(out / "checkpoints") == ["step-000000000", *(
        f"step-000000000/{n}" for n in ("best.zip", "eval.json", "model.zip", "policy.json", "policy.safetensors"))]
    monkeypatch.setattr(train.Run, "_write_checkpoint", real)
    assert cli.main(["--out", str(out), "--resume", "--no-progress"]) == 0  # to the run's own total, 300
    assert json.loads((out / "state.json").read_text())["step"] == 300


@pytest.mark.slow  # real training
def test_parallel_envs_and_td3(tmp_path):
    cfg = TrainConfig(**FIRST_VERSION, algo="td3", steps=120, n_envs=2, learning_starts=40, eval_every=10_000,
                      checkpoint_every=10_000, n_train_paths=1, window=0.5, buffer_size=1000, batch_size=16, net=[8])
    summary = train.train(cfg, tmp_path / "run", progress=False)
    assert summary["steps"] >= 120 and (tmp_path / "run" / "model.zip").is_file()


@pytest.mark.slow  # real training
def test_fine_tuning_starts_from_the_given_model(tmp_path, capsys):
    import torch

    small = TrainConfig(**FIRST_VERSION, steps=150, learning_starts=50, eval_every=10_000, checkpoint_every=10_000,
                        quick_eval=True, n_train_paths=1, window=0.5, buffer_size=1000, batch_size=16, net=[8])
    train.train(small, tmp_path / "base", progress=False)
    base = load_model(tmp_path / "base" / "model.zip", "sac")

    def actor(model):
        return torch.cat([p.detach().flatten() for p in model.policy.actor.parameters()])

    # no update yet (learning_starts > steps): the fine-tuned model is the base model, weight for weight
    frozen = replace(small, steps=40, learning_starts=1000, init=str(tmp_path / "base"), position_scale=2e-4)
    train.train(frozen, tmp_path / "frozen", progress=False)
    assert torch.equal(actor(load_model(tmp_path / "frozen" / "final.zip", "sac")), actor(base))
    # its starting model is evaluated at step 0, before SB3's logger exists: TensorBoard has it all the same
    assert [h["steps"] for h in json.loads((tmp_path / "frozen" / "eval.json").read_text())] == [0]
    assert_tensorboard_has_the_evaluations(tmp_path / "frozen")
    # with updates it moves away from it, and the training env uses the new reward scale
    tuned = replace(frozen, steps=80, learning_starts=0)
    train.train(tuned, tmp_path / "tuned", progress=False)
    assert not torch.equal(actor(load_model(tmp_path / "tuned" / "final.zip", "sac")), actor(base))
    assert train.train_env_factory(tuned, 0)().unwrapped.tracking.position_scale == 2e-4
    # the CLI checks what it is given
    assert cli.main(["--out", str(tmp_path / "x"), "--init", str(tmp_path / "nothing")]) == 1
    assert "--init " + str(tmp_path / "nothing") + " is neither a model .zip nor a run folder" in \
        capsys.readouterr().err
    assert not (tmp_path / "x").exists()


TINY = TrainConfig(**FIRST_VERSION, steps=120, learning_starts=50, eval_every=10_000, checkpoint_every=10_000,
                   quick_eval=True, n_train_paths=1, window=0.5, buffer_size=1000, batch_size=16, net=[8])


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A complete tiny SAC run folder (model, replay buffer, best model, their SHA-256 in state.json)."""
    out = tmp_path_factory.mktemp("tiny") / "run"
    train.train(TINY, out, progress=False)
    return out


def _resume(out, *more):
    return cli.main(["--out", str(out), "--resume", "--steps", "160", "--no-progress", *more])


def _damaged(tiny_run, tmp_path, damage):
    out = shutil.copytree(tiny_run, tmp_path / "run")
    ckpt = out / json.loads((out / "state.json").read_text())["checkpoint"]
    damage(out, ckpt)
    return out


def _outside_checkpoint(out, ckpt):
    elsewhere = shutil.copytree(ckpt, out.parent / "elsewhere" / ckpt.name)
    state = json.loads((out / "state.json").read_text())
    (out / "state.json").write_text(json.dumps(dict(state, checkpoint=f"../elsewhere/{elsewhere.name}")))


def _linked_buffer(out, ckpt):
    outside = out.parent / "buffer.pkl"
    (ckpt / "replay_buffer.pkl").replace(outside)  # the very file the run wrote (same SHA-256), but outside
    (ckpt / "replay_buffer.pkl").symlink_to(outside)


@pytest.mark.parametrize("damage, match", [
    (lambda out, ckpt, m: (ckpt / "replay_buffer.pkl").write_bytes(m.pickle()),
     r"replay_buffer.pkl is not the file this run wrote \(its SHA-256 differs from the one in state.json\)"),
    (lambda out, ckpt, m: m.sb3_zip(ckpt / "best.zip", ckpt / "model.zip"), "model.zip is not the file this run wrote"),
    (lambda out, ckpt, m: _outside_checkpoint(out, ckpt), "state.json names a checkpoint outside"),
    (lambda out, ckpt, m: _linked_buffer(out, ckpt), "replay_buffer.pkl of .* lead outside the run folder"),
], ids=["crafted-buffer", "crafted-model", "checkpoint-outside", "buffer-linked-from-outside"])
def test_resume_loads_only_the_pickles_its_run_wrote_inside_its_folder(damage, match, tiny_run, tmp_path, capsys,
                                                                      malicious):
    out = _damaged(tiny_run, tmp_path, lambda o, c: damage(o, c, malicious))
    state = (out / "state.json").read_bytes()
    assert _resume(out) == 1
    # (a settings warning, scara_training.config.run_warnings, may come first: the run's steps allow no evaluation)
    err = "".join(line for line in capsys.readouterr().err.splitlines(keepends=True)
                  if not line.startswith("scara-train: warning: "))
    assert err.startswith("scara-train: --resume: ") and len(err.splitlines()) == 1
    assert re.search(match, err), err
    assert not malicious.marker.exists() and (out / "state.json").read_bytes() == state


def test_a_run_of_an_older_scara_train_resumes_only_with_trust_pickle(tiny_run, tmp_path, capsys):
    def older(out, ckpt):
        state = json.loads((out / "state.json").read_text())
        del state["sha256"]  # and its best model is the checkpoint's (as if evaluated there)
        (out / "state.json").write_text(json.dumps(dict(state, version=1, best_step=120, best_mean_pos_rms_mm=1.0)))
        for name in ("policy.json", "policy.safetensors"):  # it wrote no safe files either
            (ckpt / name).unlink()
            (out / name).unlink()

    out = _damaged(tiny_run, tmp_path, older)
    assert _resume(out) == 1
    assert "model.zip has no SHA-256 in its run's state.json" in capsys.readouterr().err
    assert _resume(out, "--trust-pickle") == 0
    state = json.loads((out / "state.json").read_text())
    assert state["version"] == 3 and state["step"] == 160 and {"model.zip", "best.zip", "replay_buffer.pkl",
                                                                "eval.json"} <= set(state["sha256"])
    # the safe files: exported from the older checkpoint's best.zip (step 120), not from the model at 160
    assert acts_as(scara_policies.load(out), load_model(out / "model.zip", "sac"))
    assert not acts_as(scara_policies.load(out), load_model(out / "final.zip", "sac"))


@pytest.mark.slow  # real training
def test_init_from_a_zip_needs_trust_pickle_and_from_a_run_its_own_best_model(tiny_run, tmp_path, capsys,
                                                                             malicious):
    evil = malicious.sb3_zip(tiny_run / "model.zip", tmp_path / "evil.zip")
    tampered = _damaged(tiny_run, tmp_path, lambda out, ckpt: shutil.copyfile(evil, ckpt / "best.zip"))
    small = ["--steps", "20", "--learning-starts", "1000", "--eval-every", "10000", "--checkpoint-every", "10000",
             "--quick-eval", "--no-progress"]
    assert cli.main(["--out", str(tmp_path / "a"), "--init", str(evil), *small]) == 1
    err = capsys.readouterr().err
    assert f"--init {evil} is an SB3 .zip: its model {evil} is a pickle" in err and "pass --trust-pickle" in err
    assert cli.main(["--out", str(tmp_path / "b"), "--init", str(tampered), *small]) == 1
    assert "best.zip is not the file this run wrote" in capsys.readouterr().err
    assert not malicious.marker.exists() and not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    # with the flag the zip is loaded by SB3 (its payload runs: the code path the flag opens)
    with_flag = replace(TINY, steps=20, learning_starts=1000, init=str(evil))
    assert train.train(with_flag, tmp_path / "c", progress=False, trust_pickle=True)["steps"] == 20
    assert malicious.marker.exists() and scara_policies.load(tmp_path / "c")


@pytest.mark.slow  # real training
def test_a_signal_during_an_evaluation_drops_it_and_a_second_signal_keeps_the_last_checkpoint(tmp_path, monkeypatch):
    def interrupted_evaluation(model, config, quick=False):
        os.kill(os.getpid(), signal.SIGINT)  # a real Ctrl-C, in the middle of the evaluation
        time.sleep(5)
        pytest.fail("the evaluation went on after the signal")

    monkeypatch.setattr(train, "evaluate", interrupted_evaluation)
    summary = train.train(replace(SMOKE, steps=10_000), tmp_path / "a", progress=False)
    assert summary["interrupted"] and summary["signal"] == "SIGINT" and summary["steps"] == 200
    assert json.loads((tmp_path / "a" / "eval.json").read_text()) == []  # the dropped evaluation is not there
    assert tensorboard_evaluations(tmp_path / "a") == {}  # nor in TensorBoard
    # two signals: the steps since the last checkpoint (100) are dropped, that checkpoint stands
    real = train.Run.periodic

    def two_signals(self, step):
        real(self, step)
        if step == 150:
            os.kill(os.getpid(), signal.SIGTERM)
            os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(train.Run, "periodic", two_signals)
    summary = train.train(replace(SMOKE, steps=10_000, eval_every=10_000), tmp_path / "b", progress=False)
    assert summary["signal"] == "SIGTERM" and summary["steps"] == 100 and summary["abandoned_steps"] == 50
    assert json.loads((tmp_path / "b" / "state.json").read_text())["step"] == 100
    assert load_model(tmp_path / "b" / "final.zip", "sac").num_timesteps == 100
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the handlers are put back


def test_plain_rl_trains_on_torques_and_its_policy_file_says_so(tmp_path):
    """``--base none``: Scara-Track-v0 at the residual's period and reward; the exported policy observes the raw
    observation, has no inner controller, and is what the run evaluated."""
    import dataclasses

    out = tmp_path / "plain"
    summary = train.train(dataclasses.replace(TINY, base="none", eval_every=120), out, progress=False)
    policy = scara_policies.load(out)
    meta = json.loads((out / "policy.json").read_text())
    assert meta["features"]["kind"] == "observation-v1" and "inner_controller" not in meta["env"]
    assert meta["env"]["reward_weights"] == {"position": 1.0, "orientation": 0.2, "effort": 0.02}
    kwargs = policy.env_kwargs()
    assert kwargs["control_dt"] == 0.01 and "inner_controller" not in kwargs
    log = rollout(policy, seed=0, payload_mass=3.0, hold_time=0.5, window=1.0, **kwargs)
    assert log.control_dt == 0.01 and np.isfinite(metrics(log)["pos_rms_mm"])
    assert np.isfinite(summary["best_mean_pos_rms_mm"])


def test_eval_at_start_measures_the_base_controller_itself(tmp_path):
    """Step 0 of a new residual run is the zero residual: its evaluation is the base controller's own rollout (the
    best model can then never be worse than the base on the evaluation paths)."""
    cfg = TrainConfig(base="adaptive", eval_at_start=True, steps=30, learning_starts=1000, eval_every=10_000,
                      checkpoint_every=10_000, quick_eval=True, n_train_paths=1, window=0.5, buffer_size=1000,
                      batch_size=16, net=[8])
    train.train(cfg, tmp_path / "run", progress=False)
    history = json.loads((tmp_path / "run" / "eval.json").read_text())
    assert [h["steps"] for h in history] == [0]

    def zero(obs, info):
        return np.zeros(4, np.float32)

    log = rollout(zero, seed=0, name="report", payload_mass=3.0, hold_time=0.5, window=1.0,
                  inner_controller=scara_baselines.make("adaptive"), **TASK_DEFAULTS)
    assert history[0]["report"]["pos_rms_mm"] == metrics(log)["pos_rms_mm"]


@pytest.mark.slow  # real training
def test_the_same_seed_trains_the_same_weights(tmp_path):
    """Same config and seed, same machine: the exported policy is the same bytes (updates included: 60 of them).
    Across machines it is not (docs/training.md, reproducing the shipped weights)."""
    cfg = TrainConfig(**FIRST_VERSION, steps=160, learning_starts=100, eval_every=10_000, checkpoint_every=10_000,
                      quick_eval=True, n_train_paths=1, window=0.5, buffer_size=1000, batch_size=16, net=[8], seed=3)
    for name in ("a", "b"):
        train.train(cfg, tmp_path / name, progress=False)
    a, b = ((tmp_path / n / "policy.safetensors").read_bytes() for n in ("a", "b"))
    assert a == b
    c = replace(cfg, seed=4)
    train.train(c, tmp_path / "c", progress=False)
    assert (tmp_path / "c" / "policy.safetensors").read_bytes() != a


def test_eval_torque_delay_adds_the_delayed_report_run_to_what_keeps_the_best_model(tmp_path):
    """With eval_torque_delay, each evaluation also runs the report scenario with that torque delay, and the mean that
    keeps the best model includes it: at step 0 it is the base controller's own rollout under the delay."""
    cfg = TrainConfig(base="adaptive", eval_at_start=True, eval_torque_delay=0.003, steps=30, learning_starts=1000,
                      eval_every=10_000, checkpoint_every=10_000, quick_eval=True, n_train_paths=1, window=0.5,
                      buffer_size=1000, batch_size=16, net=[8])
    train.train(cfg, tmp_path / "run", progress=False)
    (entry,) = json.loads((tmp_path / "run" / "eval.json").read_text())

    def zero(obs, info):
        return np.zeros(4, np.float32)

    kw = dict(payload_mass=3.0, hold_time=0.5, window=1.0, **TASK_DEFAULTS)
    base = scara_baselines.make
    delayed = rollout(zero, seed=0, name="d", torque_delay=0.003, inner_controller=base("adaptive"), **kw)
    plain = rollout(zero, seed=0, name="p", inner_controller=base("adaptive"), **kw)
    assert entry["report_delayed"]["pos_rms_mm"] == metrics(delayed)["pos_rms_mm"]
    assert entry["report_delayed"]["pos_rms_mm"] != entry["report"]["pos_rms_mm"] == metrics(plain)["pos_rms_mm"]
    assert entry["mean_pos_rms_mm"] == pytest.approx((entry["report"]["pos_rms_mm"] +
                                                      entry["report_delayed"]["pos_rms_mm"]) / 2, rel=1e-12)


def test_train_torque_delay_delays_the_training_envs_and_not_the_policy_file():
    from scara_policies.sidecar import run_env

    for delay, steps in ((0.0, 0), (0.002, 2)):
        cfg = replace(SMOKE, base="adaptive", train_torque_delay=delay)
        env = train.train_env_factory(cfg, 0)()
        assert env.unwrapped.disturbances.delay_steps == steps
        assert "torque_delay" not in run_env(cfg.to_dict()).kwargs
        env.close()


def _flip(path):
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("name", ["policy.safetensors", "policy.json", "eval.json", "model.zip", "best.zip",
                                  "replay_buffer.pkl"])
def test_a_bit_flipped_in_any_checkpoint_file_is_refused_on_resume(name, tiny_run, tmp_path, capsys):
    out = _damaged(tiny_run, tmp_path, lambda o, c: _flip(c / name))
    assert _resume(out) == 1
    err = capsys.readouterr().err
    assert name in err and ("has changed since the run wrote it" in err or "is not the file this run wrote" in err)
    # a pickle with --trust-pickle is the user's word; every other file is checked still
    if name not in ("model.zip", "best.zip", "replay_buffer.pkl"):
        assert _resume(out, "--trust-pickle") == 1


def test_a_file_added_to_a_checkpoint_is_refused(tiny_run, tmp_path, capsys):
    out = _damaged(tiny_run, tmp_path, lambda o, c: (c / "extra.pkl").write_bytes(b"x"))
    assert _resume(out) == 1
    assert "holds files its run did not write (extra.pkl)" in capsys.readouterr().err


def test_a_run_someone_else_made_needs_trust_pickle_though_its_checksums_match(tiny_run, tmp_path, capsys,
                                                                              malicious):
    """Checksums say the files are the ones a folder names, not who made it: a crafted model whose state.json
    records its own SHA-256 (someone else's scara-train, or a hand) is not unpickled without --trust-pickle."""
    def crafted(out, ckpt):
        malicious.sb3_zip(ckpt / "best.zip", tmp_path / "evil.zip")
        shutil.move(tmp_path / "evil.zip", ckpt / "model.zip")
        state = json.loads((out / "state.json").read_text())
        state["sha256"]["model.zip"] = hashlib.sha256((ckpt / "model.zip").read_bytes()).hexdigest()
        state["signature"] = "0" * 64  # signed under another key than this user's
        (out / "state.json").write_text(json.dumps(state))

    out = _damaged(tiny_run, tmp_path, crafted)
    assert _resume(out) == 1
    assert "that your scara-train signed" in capsys.readouterr().err
    assert not malicious.marker.exists()
    assert cli.main(["--out", str(tmp_path / "x"), "--init", str(out), "--steps", "10", "--no-progress"]) == 1
    assert "that your scara-train signed" in capsys.readouterr().err and not malicious.marker.exists()


def test_each_evaluated_model_is_kept_and_evaluates_as_it_did_in_training(tmp_path):
    """keep_evaluated: evaluated/step-N/ holds the safe files of the model each evaluation measured; evaluated
    again (numpy's forward pass, not torch's), each gives its history entry."""
    from scara_policies import load

    cfg = replace(TINY, steps=120, eval_every=60, eval_at_start=True, keep_evaluated=True)
    train.train(cfg, tmp_path / "run", progress=False)
    history = json.loads((tmp_path / "run" / "eval.json").read_text())
    kept = sorted((tmp_path / "run" / "evaluated").iterdir())
    assert [p.name for p in kept] == [f"step-{h['steps']:09d}" for h in history] == [
        "step-000000000", "step-000000060", "step-000000120"]
    for folder, h in zip(kept, history, strict=True):
        again = train.evaluate_policy(load(folder), cfg, quick=True)
        assert again["mean_pos_rms_mm"] == pytest.approx(h["mean_pos_rms_mm"], rel=1e-6)
    first, last = (load(p).actor(np.ones(load(p).features.size, np.float32)) for p in (kept[0], kept[-1]))
    assert not np.array_equal(first, last)  # the models differ: each folder is its own step's
