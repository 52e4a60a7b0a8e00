"""Residual RL: the untrained residual env is the inverse-dynamics baseline; the training machinery works.

The result itself (the shipped policy against inverse dynamics) is measured by `make train`, not here.
"""

import json

import numpy as np
import pytest

import baselines
from evals.metrics import metrics
from evals.rollout import rollout
from training import run
from training.residual import N_FEATURES, ResidualPolicy, env_kwargs, make_env, zero_last_layer

TRACKING = ("pos_rms_mm", "pos_max_mm", "pos_rms_mm_x", "pos_rms_mm_y", "pos_rms_mm_z", "ori_rms_mrad",
            "ori_max_mrad", "steady_state_mm", "itae", "tau_rms_theta1", "tau_peak_d3", "tau_sq_integral",
            "energy_j", "saturation_fraction", "chattering_per_s")


@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_untrained_residual_policy_is_the_inverse_dynamics_baseline(algo):
    from stable_baselines3.common.vec_env import DummyVecEnv

    cfg = dict(run.DEFAULTS, algo=algo)
    model = run.make_model(cfg, DummyVecEnv([lambda: make_env(window=1.0)]), None)
    residual = rollout(ResidualPolicy(model), seed=0, **env_kwargs(hold_time=0.5))
    base = rollout(baselines.make("inverse_dynamics"), seed=0, control_dt=0.01, hold_time=0.5)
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


def test_smoke_train_save_resume_evaluate(tmp_path):
    out = tmp_path / "run"
    cfg = dict(run.DEFAULTS, steps=300, learning_starts=100, eval_every=200, checkpoint_every=100, quick_eval=True,
               n_train_paths=1, window=1.0, buffer_size=2000, batch_size=32, net=[16, 16])
    summary = run.train(cfg, out, progress=False)
    assert summary["steps"] >= 300 and not summary["interrupted"]
    for name in ("config.json", "model.zip", "final.zip", "checkpoints/last.zip", "eval.json", "summary.json"):
        assert (out / name).is_file(), name
    assert not list(out.rglob("*.tmp*"))  # every write was atomic
    history = json.loads((out / "eval.json").read_text())
    assert history and "mean_pos_rms_mm" in history[0]
    # resume continues the step count from the last checkpoint
    cfg2 = json.loads((out / "config.json").read_text())
    cfg2["steps"] = 200
    summary2 = run.train(cfg2, out, resume=True, progress=False)
    assert summary2["steps"] >= 500
    # the run folder evaluates through the evals
    policy, kw = run.load_run_policy(out)
    log = rollout(policy, seed=0, **{**kw, "window": 0.5, "hold_time": 0.0})
    assert np.isfinite(metrics(log)["pos_rms_mm"])


def test_cli_refuses_to_overwrite_and_bad_resume(tmp_path, capsys):
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "config.json").write_text("{}")
    assert run.main(["--out", str(tmp_path / "r"), "--steps", "10"]) == 1
    assert run.main(["--out", str(tmp_path / "empty"), "--resume", "--steps", "10"]) == 1
    err = capsys.readouterr().err
    assert "already holds a run" in err and "no config.json" in err
    with pytest.raises(ValueError, match="not a training run folder"):
        run.load_run_policy(tmp_path / "empty")


def test_parallel_envs_and_td3(tmp_path):
    cfg = dict(run.DEFAULTS, algo="td3", steps=120, n_envs=2, learning_starts=40, eval_every=10_000,
               checkpoint_every=10_000, n_train_paths=1, window=0.5, buffer_size=1000, batch_size=16, net=[8])
    summary = run.train(cfg, tmp_path / "run", progress=False)
    assert summary["steps"] >= 120 and (tmp_path / "run" / "model.zip").is_file()


def test_fine_tuning_starts_from_the_given_model(tmp_path, capsys):
    import torch

    small = dict(run.DEFAULTS, steps=150, learning_starts=50, eval_every=10_000, checkpoint_every=10_000,
                 quick_eval=True, n_train_paths=1, window=0.5, buffer_size=1000, batch_size=16, net=[8])
    run.train(small, tmp_path / "base", progress=False)
    base = run.load_model(tmp_path / "base" / "model.zip", "sac")

    def actor(model):
        return torch.cat([p.detach().flatten() for p in model.policy.actor.parameters()])

    # no update yet (learning_starts > steps): the fine-tuned model is the base model, weight for weight
    frozen = dict(small, steps=40, learning_starts=1000, init=str(tmp_path / "base"), position_scale=2e-4)
    run.train(frozen, tmp_path / "frozen", progress=False)
    assert torch.equal(actor(run.load_model(tmp_path / "frozen" / "final.zip", "sac")), actor(base))
    # with updates it moves away from it, and the training env uses the new reward scale
    tuned = dict(frozen, steps=80, learning_starts=0)
    run.train(tuned, tmp_path / "tuned", progress=False)
    assert not torch.equal(actor(run.load_model(tmp_path / "tuned" / "final.zip", "sac")), actor(base))
    assert run.train_env_factory(tuned, 0)().unwrapped.tracking.position_scale == 2e-4
    # the CLI checks what it is given
    assert run.main(["--out", str(tmp_path / "x"), "--init", str(tmp_path / "nothing")]) == 1
    assert run.main(["--out", str(tmp_path / "y"), "--position-scale", "0"]) == 1
    err = capsys.readouterr().err
    assert "neither a model .zip nor a run folder" in err and "--position-scale must be > 0" in err
