"""``scara-train`` (and ``python -m training``): train a residual policy on top of inverse dynamics.

A run folder holds ``config.json`` (everything needed to rebuild the env and reproduce the numbers),
``model.zip`` (the best model by the evals' metrics on held-out paths), ``final.zip``, ``checkpoints/``
(written atomically), ``tb/`` (TensorBoard) and ``eval.json`` (the held-out metrics of every evaluation).
``scara-eval --policy RUN/`` evaluates it.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from training.residual import (
    CONTROL_DT,
    POSITION_SCALE,
    ResidualPolicy,
    TrainingPaths,
    env_kwargs,
    make_env,
    zero_last_layer,
)

ALGOS = ("sac", "td3", "ppo")

DEFAULTS: dict[str, Any] = {
    "algo": "sac", "steps": 120_000, "seed": 0, "n_envs": 1, "window": 3.0, "payload_range": [0.0, 6.0],
    "n_train_paths": 32, "zero_payload_fraction": 0.25,
    "train_path_seed": 1000, "eval_every": 10_000, "eval_paths": 3, "eval_path_seed": 5000,
    "checkpoint_every": 10_000, "net": [64, 64], "learning_rate": 3e-4, "batch_size": 256, "gamma": 0.95,
    "learning_starts": 2_000, "buffer_size": 200_000, "control_dt": CONTROL_DT,
    "position_scale": POSITION_SCALE, "init": None,
}


def _atomic_save(model, path: Path) -> None:
    tmp = path.with_name(path.stem + ".tmp.zip")
    model.save(tmp)
    os.replace(tmp, path)


def _atomic_json(obj, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=1, default=float))
    os.replace(tmp, path)


def train_env_factory(config: dict, rank: int):
    def make():
        from stable_baselines3.common.monitor import Monitor

        from scara_gym.trajectory import random_path

        rng = np.random.default_rng(config["train_path_seed"])
        paths = [random_path(rng) for _ in range(config["n_train_paths"])]
        env = make_env(window=config["window"], position_scale=config.get("position_scale", POSITION_SCALE),
                       control_dt=config.get("control_dt", CONTROL_DT))
        # Monitor: episode reward/length for the TensorBoard curve
        env = Monitor(TrainingPaths(env, paths, payload_range=config["payload_range"],
                                    zero_payload_fraction=config.get("zero_payload_fraction", 0.0)))
        env.reset(seed=config["seed"] * 1000 + rank)
        return env

    return make


def evaluate(model, config: dict, quick: bool = False) -> dict[str, Any]:
    """The evals' metrics of the policy on held-out whole paths (and the report scenario)."""
    from evals.metrics import metrics
    from evals.rollout import rollout
    from scara_gym.trajectory import random_path

    rng = np.random.default_rng(config["eval_path_seed"])
    policy = ResidualPolicy(model, config["control_dt"])
    runs = [("report", None, 3.0)]
    for i in range(0 if quick else config["eval_paths"]):
        runs.append((f"heldout{i}", random_path(rng), float(rng.uniform(1.0, 5.0))))
    out = {}
    for label, traj, payload in runs:
        kw = env_kwargs(payload_mass=payload, hold_time=0.5 if quick else 5.0)
        if quick:
            kw["window"] = 1.0
        log = rollout(policy, seed=0, reset_options={"trajectory": traj} if traj is not None else None,
                      name=label, **kw)
        m = metrics(log)
        out[label] = {k: m[k] for k in ("pos_rms_mm", "pos_max_mm", "saturation_fraction", "steady_state_mm")}
    out["mean_pos_rms_mm"] = float(np.mean([v["pos_rms_mm"] for k, v in out.items() if isinstance(v, dict)]))
    return out


def make_model(config: dict, env, tb: Path | None):
    from stable_baselines3 import PPO, SAC, TD3

    algo = config["algo"]
    common = {"seed": config["seed"], "device": "cpu", "verbose": 0, "learning_rate": config["learning_rate"],
              "tensorboard_log": str(tb) if tb else None, "gamma": config["gamma"]}
    net = list(config["net"])
    if algo == "sac":
        model = SAC("MlpPolicy", env, batch_size=config["batch_size"], buffer_size=config["buffer_size"],
                    learning_starts=config["learning_starts"], policy_kwargs={"net_arch": net}, **common)
    elif algo == "td3":
        model = TD3("MlpPolicy", env, batch_size=config["batch_size"], buffer_size=config["buffer_size"],
                    learning_starts=config["learning_starts"], policy_kwargs={"net_arch": net}, **common)
    elif algo == "ppo":
        model = PPO("MlpPolicy", env, n_steps=1024, batch_size=64, policy_kwargs={"net_arch": net}, **common)
    else:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    zero_last_layer(model)
    return model


def load_model(path: Path, algo: str, env=None):
    from stable_baselines3 import PPO, SAC, TD3

    cls = {"sac": SAC, "td3": TD3, "ppo": PPO}[algo]
    return cls.load(str(path), env=env, device="cpu")


def _model_file(path: Path) -> Path:
    """A model .zip, or the model.zip of a run folder; ValueError if there is none."""
    model = path / "model.zip" if path.is_dir() else path
    if not model.is_file():
        raise ValueError(f"init: {path} is neither a model .zip nor a run folder with model.zip")
    return model


def load_run_policy(folder: Path):
    """(policy, env kwargs) of a run folder, for ``scara-eval --policy RUN/``."""
    folder = Path(folder)
    cfg_path = folder / "config.json"
    model_path = folder / "model.zip"
    if not cfg_path.is_file() or not model_path.is_file():
        raise ValueError(f"{folder} is not a training run folder (needs config.json and model.zip)")
    try:
        config = json.loads(cfg_path.read_text())
        model = load_model(model_path, config["algo"])
    except Exception as exc:  # noqa: BLE001 - any unreadable file is reported the same way
        raise ValueError(f"run folder {folder} cannot be loaded: {type(exc).__name__}: {exc}") from None
    policy = ResidualPolicy(model, config.get("control_dt", CONTROL_DT), name=config.get("name", "residual-id"))
    kw = env_kwargs()
    return policy, {k: v for k, v in kw.items()}


def train(config: dict, out: Path, resume: bool = False, progress: bool = True) -> dict:
    """Train (or resume) a run in ``out``; returns the final held-out metrics."""
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    out.mkdir(parents=True, exist_ok=True)
    ckpt_dir = out / "checkpoints"
    ckpt_dir.mkdir(exist_ok=True)
    _atomic_json(config, out / "config.json")
    fns = [train_env_factory(config, i) for i in range(config["n_envs"])]
    venv = DummyVecEnv(fns) if config["n_envs"] == 1 else SubprocVecEnv(fns, start_method="forkserver")
    last = ckpt_dir / "last.zip"
    if resume:
        if not last.is_file():
            raise ValueError(f"--resume: no checkpoint in {ckpt_dir}")
        model = load_model(last, config["algo"], env=venv)
        buf = ckpt_dir / "replay_buffer.pkl"
        if buf.is_file() and hasattr(model, "load_replay_buffer"):
            model.load_replay_buffer(str(buf))
    elif config.get("init"):  # fine-tuning: start from a trained model, with a fresh replay buffer
        model = load_model(_model_file(Path(config["init"])), config["algo"], env=venv)
        model.set_random_seed(config["seed"])
        model.learning_starts = config["learning_starts"]
        model.tensorboard_log = str(out / "tb")
    else:
        model = make_model(config, venv, out / "tb")
    history_path = out / "eval.json"
    history = json.loads(history_path.read_text()) if resume and history_path.is_file() else []
    best = min((h["mean_pos_rms_mm"] for h in history), default=float("inf"))

    def record(m, steps: int, wall_s: float) -> float:
        """Evaluate m, append it to eval.json, keep it as model.zip if it is the best so far; its mean RMS [mm]."""
        nonlocal best
        res = evaluate(m, config, quick=config.get("quick_eval", False))
        res["steps"], res["wall_s"] = steps, wall_s
        history.append(res)
        _atomic_json(history, history_path)
        if res["mean_pos_rms_mm"] < best:
            best = res["mean_pos_rms_mm"]
            _atomic_save(m, out / "model.zip")
        return res["mean_pos_rms_mm"]

    if config.get("init") and not resume:  # fine-tuning keeps the starting model unless it finds a better one
        record(model, 0, 0.0)

    class Periodic(BaseCallback):
        def _on_step(self) -> bool:
            n = self.num_timesteps
            if n % config["checkpoint_every"] < venv.num_envs:
                _atomic_save(self.model, last)
                if hasattr(self.model, "save_replay_buffer"):
                    tmp = ckpt_dir / "replay_buffer.tmp.pkl"
                    self.model.save_replay_buffer(str(tmp))
                    os.replace(tmp, ckpt_dir / "replay_buffer.pkl")
            if n % config["eval_every"] < venv.num_envs:
                self.logger.record("eval/mean_pos_rms_mm", record(self.model, n, time.perf_counter() - t0))
            return True

    t0 = time.perf_counter()
    interrupted = False
    try:
        model.learn(total_timesteps=config["steps"], callback=CallbackList([Periodic()]), progress_bar=progress,
                    reset_num_timesteps=not resume, tb_log_name="run")
    except KeyboardInterrupt:
        interrupted = True
    finally:
        _atomic_save(model, last)
        _atomic_save(model, out / "final.zip")
        if not (out / "model.zip").is_file():
            _atomic_save(model, out / "model.zip")
        venv.close()
    summary = {"steps": int(model.num_timesteps), "wall_s": time.perf_counter() - t0, "interrupted": interrupted,
               "best_mean_pos_rms_mm": best}
    _atomic_json(summary, out / "summary.json")
    return summary


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="scara-train", description=__doc__.splitlines()[0])
    ap.add_argument("--algo", choices=ALGOS, default=DEFAULTS["algo"])
    ap.add_argument("--steps", type=int, default=DEFAULTS["steps"], help="total env steps (10 ms each)")
    ap.add_argument("--seed", type=int, default=DEFAULTS["seed"])
    ap.add_argument("--n-envs", type=int, default=DEFAULTS["n_envs"])
    ap.add_argument("--out", required=True, help="run folder")
    ap.add_argument("--resume", action="store_true", help="continue from the folder's last checkpoint")
    ap.add_argument("--init", help="start from this model .zip or run folder (fine-tuning; fresh replay buffer)")
    ap.add_argument("--position-scale", type=float, default=DEFAULTS["position_scale"],
                    help="σ_p of the training reward's position term exp(-‖e_p‖/σ_p) [m]")
    ap.add_argument("--learning-starts", type=int, default=None,
                    help=f"steps before the first update (default {DEFAULTS['learning_starts']}, 0 with --init)")
    ap.add_argument("--eval-every", type=int, default=DEFAULTS["eval_every"])
    ap.add_argument("--checkpoint-every", type=int, default=DEFAULTS["checkpoint_every"])
    ap.add_argument("--quick-eval", action="store_true", help="evaluate on a 1 s window only (smoke tests)")
    ap.add_argument("--no-progress", dest="progress", action="store_false")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    out = Path(args.out)
    if args.resume:
        cfg = out / "config.json"
        if not cfg.is_file():
            print(f"scara-train: --resume: {out} has no config.json", file=sys.stderr)
            return 1
        config = json.loads(cfg.read_text())
        config["steps"] = args.steps
    else:
        if (out / "config.json").exists():
            print(f"scara-train: {out} already holds a run (use --resume, or another --out)", file=sys.stderr)
            return 1
        if args.position_scale <= 0:
            print("scara-train: --position-scale must be > 0", file=sys.stderr)
            return 1
        starts = args.learning_starts if args.learning_starts is not None else \
            (0 if args.init else DEFAULTS["learning_starts"])
        config = dict(DEFAULTS, algo=args.algo, steps=args.steps, seed=args.seed, n_envs=args.n_envs,
                      eval_every=args.eval_every, checkpoint_every=args.checkpoint_every,
                      quick_eval=args.quick_eval, position_scale=args.position_scale, learning_starts=starts,
                      init=str(args.init) if args.init else None)
        if args.init:
            try:
                _model_file(Path(args.init))
            except ValueError as exc:
                print(f"scara-train: {exc}", file=sys.stderr)
                return 1
    try:
        summary = train(config, out, resume=args.resume, progress=args.progress)
    except ValueError as exc:
        print(f"scara-train: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
