"""``scara-train`` (and ``python -m scara_training``): train a residual policy on top of a baseline (inverse dynamics
by default, ``--base``), or with ``--base none`` a policy acting on torques directly.

A run folder (what it guarantees after each kind of interruption: ``docs/reliability.md``):

- ``config.json``: everything needed to rebuild the env and reproduce the numbers, written once at creation;
- ``checkpoints/step-N/``: ``model.zip``, ``replay_buffer.pkl`` (SAC, TD3), ``eval.json``, ``best.zip`` and the best
  model's safe files ``policy.json`` + ``policy.safetensors`` (:mod:`scara_training.export`), all of step N;
- ``state.json``: the manifest, written atomically last at every checkpoint: the step, the checkpoint folder, the
  target step count (``--steps`` is always the total), the best evaluation, the SHA-256 of the checkpoint's pickles
  (``--resume`` and ``--init RUN`` load only those files; anything else needs ``--trust-pickle``);
- ``model.zip`` (the best model by the evals' metrics on held-out paths), ``eval.json`` (every evaluation),
  ``final.zip`` (the latest model) and ``policy.*``: copies of the checkpoint ``state.json`` names;
- ``summary.json`` (how the last session ended), ``tb/`` (TensorBoard: SB3's scalars, and in ``tb/eval/`` the
  evaluations of ``eval.json`` at their steps, :mod:`scara_training.eval_events`).

The settings: :class:`scara_training.config.TrainConfig` (the defaults, ``--config FILE``, then the options).
``--seeds 0-4 [--ray [ADDRESS]]``: one such run folder per seed, ``--out/seed-K`` (:mod:`scara_training.seeds`).

The folder appears only once its step-0 checkpoint is written (it is built beside its name and renamed), so it can
always be resumed, and an interrupted set-up leaves nothing. Ctrl-C or SIGTERM stops at the next step with a last
checkpoint (exit code 130 / 143); a second one drops the steps since the previous checkpoint.
``scara-eval --policy RUN/`` evaluates a run (its ``policy.*``, no pickle).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import hashlib
import io
import json
import math
import os
import shutil
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from scara_evals.output import (
    FileLock,
    Interrupted,
    StopSignals,
    atomic_write_text,
    fsync_tree,
    link_or_copy,
    make_parents,
    partial_dir,
    remove_if_empty,
    require_extra,
)
from scara_policies.policy import JSON_FILE, WEIGHTS_FILE, from_model
from scara_policies.sidecar import run_env
from scara_training import config as settings
from scara_training import seeds
from scara_training.config import ALGOS, TrainConfig
from scara_training.eval_events import write_evaluations
from scara_training.export import export
from scara_training.profile import Profile, instrumented
from scara_training.residual import NO_BASE, TrainingPaths, make_env, zero_last_layer

STATE, CHECKPOINTS, LOCK = "state.json", "checkpoints", ".scara-train.lock"
STATE_VERSION = 2  #: 2: state.json records the SHA-256 of the checkpoint's pickles (1: none)
#: (file of the checkpoint, its published copy in the run folder); policy.*: the best model in the safe format
PUBLISHED = (("best.zip", "model.zip"), ("eval.json", "eval.json"), ("model.zip", "final.zip"),
             (JSON_FILE, JSON_FILE), (WEIGHTS_FILE, WEIGHTS_FILE))
#: the checkpoint's files that are pickles: loaded only when state.json holds their SHA-256 (or with --trust-pickle)
PICKLES = ("model.zip", "best.zip", "replay_buffer.pkl")


def _json(obj: Any) -> str:
    return json.dumps(obj, indent=1, default=float)


def train_env_factory(config: TrainConfig, rank: int, in_worker: bool = False):
    """A thunk that builds training env ``rank``; ``in_worker``: it runs in a SubprocVecEnv worker process, which
    then ignores stop signals (the main process stops it: a terminal's Ctrl-C reaches the whole process group)."""

    def make():
        from stable_baselines3.common.monitor import Monitor

        from scara_gym.trajectory import random_path

        if in_worker:
            for sig in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)):
                if sig is not None:
                    signal.signal(sig, signal.SIG_IGN)
        rng = np.random.default_rng(config.train_path_seed)
        paths = [random_path(rng) for _ in range(config.n_train_paths)]
        residual = {} if config.base == NO_BASE else {"residual_scale": config.residual_scale}
        if config.history:
            residual["history"] = config.history
        if config.train_torque_delay:
            residual["torque_delay"] = config.train_torque_delay
        env = make_env(config.base, window=config.window, position_scale=config.position_scale,
                       control_dt=config.control_dt, **residual)
        # Monitor: episode reward/length for the TensorBoard curve
        env = Monitor(TrainingPaths(env, paths, payload_range=config.payload_range,
                                    zero_payload_fraction=config.zero_payload_fraction))
        env.reset(seed=config.seed * 1000 + rank)
        return env

    return make


def make_venv(config: TrainConfig):
    """The training envs: in this process for one, in worker processes (forkserver) for more."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    n = config.n_envs
    if n == 1:
        return DummyVecEnv([train_env_factory(config, 0)])
    return SubprocVecEnv([train_env_factory(config, i, in_worker=True) for i in range(n)],
                         start_method="forkserver")


def evaluate(model, config: TrainConfig, quick: bool = False) -> dict[str, Any]:
    """The evals' metrics of the policy on held-out whole paths (and the report scenario)."""
    from scara_evals.metrics import metrics
    from scara_evals.rollout import rollout
    from scara_gym.trajectory import random_path

    rng = np.random.default_rng(config.eval_path_seed)
    policy = from_model(model, run_env(config.to_dict()))
    runs = [("report", None, 3.0, 0.0)]
    for i in range(0 if quick else config.eval_paths):
        runs.append((f"heldout{i}", random_path(rng), float(rng.uniform(1.0, 5.0)), 0.0))
    if config.eval_torque_delay:
        runs.append(("report_delayed", None, 3.0, config.eval_torque_delay))
    out = {}
    for label, traj, payload, delay in runs:
        kw = {**policy.env_kwargs(), "payload_mass": payload, "hold_time": 0.5 if quick else 5.0,
              "torque_delay": delay}
        if quick:
            kw["window"] = 1.0
        log = rollout(policy, seed=0, reset_options={"trajectory": traj} if traj is not None else None,
                      name=label, **kw)
        m = metrics(log)
        out[label] = {k: m[k] for k in ("pos_rms_mm", "pos_max_mm", "saturation_fraction", "steady_state_mm")}
    out["mean_pos_rms_mm"] = float(np.mean([v["pos_rms_mm"] for k, v in out.items() if isinstance(v, dict)]))
    return out


def make_model(config: TrainConfig, env, tb: Path | None):
    """A new SB3 model of ``config`` on ``env``, its actor's output layer zero (the untrained residual is 0)."""
    from stable_baselines3 import PPO, SAC, TD3

    algo = config.algo
    common = {"seed": config.seed, "device": "cpu", "verbose": 0, "learning_rate": config.learning_rate,
              "tensorboard_log": str(tb) if tb else None, "gamma": config.gamma}
    net = list(config.net)
    off_policy = {"batch_size": config.batch_size, "buffer_size": config.buffer_size, "train_freq": config.train_freq,
                  "gradient_steps": config.gradient_steps, "learning_starts": config.learning_starts,
                  "policy_kwargs": {"net_arch": net}}
    if algo == "sac":
        model = SAC("MlpPolicy", env, **off_policy, **common)
    elif algo == "td3":
        model = TD3("MlpPolicy", env, **off_policy, **common)
    elif algo == "ppo":
        model = PPO("MlpPolicy", env, n_steps=1024, batch_size=64, policy_kwargs={"net_arch": net}, **common)
    else:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    if config.base != NO_BASE:
        zero_last_layer(model)
    return model


def load_model(source: Path | io.BytesIO, algo: str, env=None):
    """The SB3 model of a file or of its bytes (a pickle load: only files this run wrote, or trusted ones)."""
    from stable_baselines3 import PPO, SAC, TD3

    cls = {"sac": SAC, "td3": TD3, "ppo": PPO}[algo]
    return cls.load(source if isinstance(source, io.BytesIO) else str(source), env=env, device="cpu")


def sha256_file(path: Path) -> str:
    """The SHA-256 of a file, in hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def verified_bytes(path: Path, expected: str | None, trust_pickle: bool, option: str) -> bytes:
    """The bytes of the pickle ``path`` if their SHA-256 is ``expected`` (what state.json recorded when this
    project wrote it); with ``trust_pickle`` any bytes. ValueError otherwise, before anything is unpickled."""
    data = path.read_bytes()
    if trust_pickle:
        return data
    if expected is None:
        raise ValueError(f"{option}: {path} has no SHA-256 in its run's {STATE} (a file this scara-train did not "
                         "write, or a run of an older one): it is a pickle, which can run any code when loaded; pass "
                         "--trust-pickle to load it anyway (only a file you trust)")
    if hashlib.sha256(data).hexdigest() != expected:
        raise ValueError(f"{option}: {path} is not the file this run wrote (its SHA-256 differs from the one in "
                         f"{STATE}); it is a pickle and is not loaded (--trust-pickle loads it anyway)")
    return data


def init_source(init: str | Path, trust_pickle: bool = False) -> tuple[Path, str | None]:
    """(the model file to start from, its SHA-256 as recorded by this project or None) for ``--init``: a run folder
    written by scara-train (its best model, checked against its state.json), or with ``trust_pickle`` any SB3
    .zip or a folder with model.zip. ValueError naming --init otherwise (nothing is read but state.json)."""
    path = Path(init)
    if path.is_dir() and (path / STATE).is_file():
        state = read_state(path, "--init")
        ckpt = path / state["checkpoint"]
        expected = state.get("sha256", {}).get("best.zip")
        if expected is None and not trust_pickle:
            raise ValueError(f"--init {init}: its {STATE} records no SHA-256 (a run of an older scara-train); its "
                             "model is a pickle, which can run any code when loaded: pass --trust-pickle to start "
                             "from it anyway (only a run you trust)")
        return ckpt / "best.zip", expected
    model = path / "model.zip" if path.is_dir() else path
    if not model.is_file():
        raise ValueError(f"--init {init} is neither a model .zip nor a run folder with model.zip")
    if not trust_pickle:
        what = "a folder that is not a scara-train run (no state.json)" if path.is_dir() else "an SB3 .zip"
        raise ValueError(f"--init {init} is {what}: its model is a pickle, which can run any code when loaded; pass "
                         "--trust-pickle to start from it anyway (only a file you trust), or --init a run folder "
                         "scara-train wrote")
    return model, None


def load_run_policy(folder: Path):
    """(policy, env kwargs) of a run folder's SB3 model.zip, for this project's own runs (a pickle load)."""
    from scara_policies.loading import load_sb3_run

    return load_sb3_run(Path(folder))


def _inside(path: Path, folder: Path) -> bool:
    """Whether ``path`` (its links followed) lies inside ``folder``."""
    return path.resolve().is_relative_to(folder.resolve())


def read_state(out: Path, option: str = "--resume") -> dict:
    """The run folder's state.json, checked against the checkpoint it names (inside the folder's checkpoints/,
    with every file it records); ValueError if it is not a run."""
    path = Path(out) / STATE
    if not path.is_file():
        hint = " (it has a config.json: a run of an older scara-train, or one that never got to its first " \
               "checkpoint; it cannot be resumed)" if (Path(out) / "config.json").is_file() else ""
        raise ValueError(f"{out} is not a resumable run folder: no {STATE}{hint}")
    try:
        state = json.loads(path.read_text())
        ckpt = Path(out) / state["checkpoint"]
        sums = state.setdefault("sha256", {})
        if not isinstance(sums, dict) or not set(sums) <= set(PICKLES) or \
                not all(isinstance(v, str) for v in sums.values()):
            raise ValueError(f"sha256 must map some of {', '.join(PICKLES)} to hex digests, got {sums!r}")
        if not isinstance(state["step"], int):
            raise ValueError(f"step must be an integer, got {state['step']!r}")
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f"{path} is damaged ({type(exc).__name__}: {exc})") from None
    _check_checkpoint_files(out, ckpt, state, option)
    return state


def _check_checkpoint_files(out: Path, ckpt: Path, state: dict, option: str) -> None:
    """ValueError unless ``ckpt`` is a folder of ``out/checkpoints`` holding every file it needs, none of them a
    link leading out of it."""
    if ckpt.resolve().parent != (Path(out) / CHECKPOINTS).resolve():
        raise ValueError(f"{option}: {Path(out) / STATE} names a checkpoint outside {Path(out) / CHECKPOINTS} "
                         f"({state['checkpoint']!r}); nothing is loaded from it")
    needed = list(dict.fromkeys(("model.zip", "eval.json", "best.zip", *state["sha256"])))
    missing = [n for n in needed if not (ckpt / n).is_file()]
    if missing:
        raise ValueError(f"{Path(out) / STATE} is damaged (ValueError: {ckpt} lacks {', '.join(missing)})")
    outside = [n for n in needed + ["replay_buffer.pkl"] if (ckpt / n).exists() and not _inside(ckpt / n, ckpt)]
    if outside:
        raise ValueError(f"{option}: {', '.join(outside)} of {ckpt} lead outside the run folder; nothing is loaded "
                         "from it")


def check_checkpoint(out: Path, state: dict, trust_pickle: bool = False) -> None:
    """ValueError unless the checkpoint's model and replay buffer are the files this run wrote (their SHA-256 in
    state.json), or ``trust_pickle``; a replay buffer is never read from outside the run folder."""
    ckpt = Path(out) / state["checkpoint"]
    for name in ("model.zip", "replay_buffer.pkl"):
        if (ckpt / name).is_file():
            verified_bytes(ckpt / name, state["sha256"].get(name), trust_pickle, "--resume")


def _check_new_out(out: Path) -> None:
    """ValueError unless ``out`` is free for a new run (missing, or an empty folder)."""
    if not os.path.lexists(out):
        return
    if not out.is_dir():
        raise ValueError(f"--out {out} exists and is not a folder")
    if (out / STATE).is_file():
        raise ValueError(f"{out} already holds a run (use --resume to continue it, or another --out)")
    if any(out.iterdir()):
        hint = " (it has a config.json but no state.json: nothing to resume)" if (out / "config.json").exists() else ""
        raise ValueError(f"--out {out} exists and is not empty{hint}; a new run needs a new or empty folder")


class Run:
    """A run folder being trained: its envs, model, evaluation history and the state last committed to disk."""

    def __init__(self, out: Path, config: TrainConfig, lock: FileLock, stop: StopSignals, state: dict | None = None,
                 trust_pickle: bool = False, name: str | None = None):
        self.out, self.config, self.lock, self.stop, self.state = out, config, lock, stop, state
        self.trust_pickle = trust_pickle  #: load pickles without their SHA-256 check (--trust-pickle)
        self.name = name or Path(out).name  #: the run's name, as its exported policy carries it
        self.venv, self.model = None, None
        self.history: list[dict] = []
        #: called with each periodic evaluation once its checkpoint is committed (scara-tune reports it there)
        self.on_evaluation: Callable[[dict], None] | None = None
        best = (state or {}).get("best_mean_pos_rms_mm")
        self.best = float("inf") if best is None else float(best)
        self.best_step: int | None = (state or {}).get("best_step")
        self.t0, self.resumed = time.perf_counter(), False
        self.profile = Profile()
        self.last_periodic = (state or {}).get("step", 0)  #: the step of the last periodic check
        self.venv = make_venv(config)

    @classmethod
    def create(cls, out: Path, config: TrainConfig, stop: StopSignals, trust_pickle: bool = False) -> Run:
        """Build a new run beside ``out`` (model, a first evaluation with --init, the step-0 checkpoint), then rename
        it to ``out``; anything that fails or is interrupted before leaves nothing behind."""
        _check_new_out(out)
        parents = make_parents(out)
        tmp, run = partial_dir(out), None
        lock = FileLock(tmp / LOCK, persistent=True)
        try:
            lock.acquire()
            atomic_write_text(tmp / "config.json", _json(config.to_dict()))
            run = cls(tmp, config, lock, stop, trust_pickle=trust_pickle, name=out.name)
            run.model = run._new_model(tb=out / "tb")
            if config.init or config.eval_at_start:  # the best model is then never worse than the start
                run.record(0)
            run.checkpoint()
            stop.set_mode("hold")  # from the rename on, the run exists: a signal only asks it to stop
            try:
                os.rename(tmp, out)  # fails if out is not empty (another run got there first)
            except OSError as exc:
                raise ValueError(f"--out {out} was taken while this run was set up ({exc.strerror})") from None
            run.out = out
            return run
        except BaseException:
            if run is not None:
                run.close()
            lock.release()
            shutil.rmtree(tmp, ignore_errors=True)
            remove_if_empty(parents)
            raise

    @classmethod
    def open(cls, out: Path, config: TrainConfig, stop: StopSignals, trust_pickle: bool = False) -> Run:
        """Lock the run folder ``out`` and load the checkpoint its state.json names, to train on to config.steps
        (its pickles only if they are the files this run wrote, or with ``trust_pickle``)."""
        state = read_state(out)
        _check_resume(out, config, state)
        check_checkpoint(out, state, trust_pickle)  # before any work: the pickles are this run's own
        lock = FileLock(out / LOCK, persistent=True)
        if not lock.acquire():
            raise ValueError(f"--resume: another scara-train (pid {lock.holder()}) is training in {out}")
        run = None
        try:
            state = read_state(out)  # again, under the lock
            _check_resume(out, config, state)
            run = cls(out, config, lock, stop, state, trust_pickle=trust_pickle)
            run.resumed = True
            run._load_checkpoint()
            run._publish()  # in case the last session stopped between its commit and its copies
            write_evaluations(out, run.history)  # (and between its commit and its evaluations' event files)
            run._prune()
            stop.set_mode("hold")
            return run
        except BaseException:
            if run is not None:
                run.close()
            lock.release()
            raise

    def _new_model(self, tb: Path):
        init = self.config.init
        if not init:
            return make_model(self.config, self.venv, tb)
        path, expected = init_source(init, self.trust_pickle)
        data = verified_bytes(path, expected, self.trust_pickle, "--init")
        model = load_model(io.BytesIO(data), self.config.algo, env=self.venv)
        model.set_random_seed(self.config.seed)
        model.learning_starts = self.config.learning_starts
        model.tensorboard_log = str(tb)
        model.num_timesteps, model._last_obs = 0, None  # a new run: step 0, and the env is reset
        return model

    def _load_checkpoint(self) -> None:
        ckpt, sums = self.out / self.state["checkpoint"], self.state["sha256"]
        data = verified_bytes(ckpt / "model.zip", sums.get("model.zip"), self.trust_pickle, "--resume")
        self.model = load_model(io.BytesIO(data), self.config.algo, env=self.venv)
        if (ckpt / "replay_buffer.pkl").is_file():
            data = verified_bytes(ckpt / "replay_buffer.pkl", sums.get("replay_buffer.pkl"), self.trust_pickle,
                                  "--resume")
            self.model.load_replay_buffer(io.BytesIO(data))
        if self.model.num_timesteps != self.state["step"]:
            raise ValueError(f"{ckpt}/model.zip is at step {self.model.num_timesteps}, state.json says "
                             f"{self.state['step']}")
        self.model._last_obs = None  # the envs are new: SB3 resets them instead of stepping on from a saved obs
        self.model.tensorboard_log = str(self.out / "tb")
        self.history = json.loads((ckpt / "eval.json").read_text())

    def record(self, step: int) -> float:
        """Evaluate the model (this may be interrupted: nothing changes then) and add it to the history."""
        with self.profile.part("evaluation"):
            res = evaluate(self.model, self.config, quick=self.config.quick_eval)
        res["steps"], res["wall_s"] = step, time.perf_counter() - self.t0
        with self.stop.mode_as("hold"):
            self.history.append(res)
            if res["mean_pos_rms_mm"] < self.best:
                self.best, self.best_step = res["mean_pos_rms_mm"], step
        return res["mean_pos_rms_mm"]

    def checkpoint(self) -> None:
        """Write the model, replay buffer, history and best model of this step to a new checkpoint folder, then
        state.json (the commit), then the published copies; drop the older checkpoints."""
        step = int(self.model.num_timesteps)
        if self.state and (self.state["step"], self.state["evals"]) == (step, len(self.history)):
            return  # nothing new since the last commit
        with self.profile.part("checkpoint"):
            self._commit(step)

    def _commit(self, step: int) -> None:
        """The checkpoint of ``step``: its folder, then state.json, then the published copies."""
        name = f"step-{step:09d}"
        if self.state and self.state["checkpoint"] == f"{CHECKPOINTS}/{name}":
            name += f".{len(self.history)}"
        final = self.out / CHECKPOINTS / name
        tmp = final.with_name(f".{name}.partial")
        for leftover in (tmp, final):  # of a crashed session: never the committed checkpoint (named apart)
            shutil.rmtree(leftover, ignore_errors=True)
        tmp.mkdir(parents=True)
        try:
            self._write_checkpoint(tmp, step)
            os.rename(tmp, final)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        state = {"version": STATE_VERSION, "step": step, "target_steps": self.config.steps,
                 "complete": step >= self.config.steps, "checkpoint": f"{CHECKPOINTS}/{name}",
                 "evals": len(self.history), "best_step": self.best_step,
                 "best_mean_pos_rms_mm": self.best if math.isfinite(self.best) else None,
                 "sha256": {n: sha256_file(final / n) for n in PICKLES if (final / n).is_file()},
                 "written": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        atomic_write_text(self.out / STATE, _json(state))
        self.state = state
        self._publish()
        write_evaluations(self.out, self.history)  # TensorBoard gets the evaluations this commit holds
        self._prune()

    def _write_checkpoint(self, folder: Path, step: int) -> None:
        self.model.save(folder / "model.zip")
        buffer = getattr(self.model, "replay_buffer", None)
        if buffer is not None and buffer.size() > 0:
            self.model.save_replay_buffer(folder / "replay_buffer.pkl")
        (folder / "eval.json").write_text(_json(self.history))
        if self.best_step is None or self.best_step == step:  # not evaluated yet, or this model is the best
            link_or_copy(folder / "model.zip", folder / "best.zip")
            export(self.model, self.config.to_dict(), folder, name=self.name)
        else:
            self._keep_best(self.out / self.state["checkpoint"], folder)
        fsync_tree(folder)

    def _keep_best(self, previous: Path, folder: Path) -> None:
        """The best model of the ``previous`` checkpoint into ``folder``: its zip and its safe files (made from its
        zip if that checkpoint is of an older scara-train, which wrote none)."""
        link_or_copy(previous / "best.zip", folder / "best.zip")
        if all((previous / n).is_file() for n in (JSON_FILE, WEIGHTS_FILE)):
            for n in (JSON_FILE, WEIGHTS_FILE):
                link_or_copy(previous / n, folder / n)
            return
        data = verified_bytes(previous / "best.zip", self.state["sha256"].get("best.zip"), self.trust_pickle,
                              "--resume")
        export(load_model(io.BytesIO(data), self.config.algo), self.config.to_dict(), folder,
               name=self.name)

    def _publish(self) -> None:
        ckpt = self.out / self.state["checkpoint"]
        for src, dst in PUBLISHED:
            if (ckpt / src).is_file():  # (a checkpoint of an older scara-train has no policy files)
                link_or_copy(ckpt / src, self.out / dst)

    def _prune(self) -> None:
        """Remove the checkpoints other than the committed one (and partial ones): all are this tool's own."""
        keep = (self.out / self.state["checkpoint"]).name
        for entry in (self.out / CHECKPOINTS).iterdir():
            if entry.name != keep and (entry.name.startswith("step-") or entry.name.startswith(".step-")):
                shutil.rmtree(entry, ignore_errors=True)

    def learn(self, progress: bool) -> bool:
        """Train up to config.steps in total; False if a second stop signal abandoned the steps since the last
        checkpoint (which then stands), True if it ended or stopped at a step (ready for a last checkpoint)."""
        try:
            with self.stop.mode_as("flag"), instrumented(self.model, self.model.get_env(), self.profile):
                self.model.learn(total_timesteps=self.config.steps - self.model.num_timesteps,
                                 callback=_periodic(self), progress_bar=progress,
                                 reset_num_timesteps=not self.resumed, tb_log_name="run")
        except Interrupted:
            return False
        return True

    def periodic(self, step: int) -> None:
        """Evaluate and checkpoint when due (an interrupted evaluation is dropped: the stop is then pending). The
        checkpoint that holds an evaluation writes it for TensorBoard too (:mod:`scara_training.eval_events`)."""
        cfg, last = self.config, self.last_periodic
        self.last_periodic = step
        due_eval = step // cfg.eval_every > last // cfg.eval_every
        evaluated = False
        if due_eval and self.stop.signum is None:
            try:
                with self.stop.mode_as("raise"):  # an evaluation may be dropped at once
                    self.record(step)
                    evaluated = True
            except Interrupted:
                return
        if due_eval or step // cfg.checkpoint_every > last // cfg.checkpoint_every:
            with self.stop.mode_as("hold"):
                self.checkpoint()
        if evaluated and self.on_evaluation is not None:
            self.on_evaluation(self.history[-1])

    def close(self) -> None:
        """Close the envs (their workers end) and release the folder."""
        if self.venv is not None:
            try:
                self.venv.close()
            except (OSError, EOFError) as exc:  # a worker that is gone already
                print(f"scara-train: closing the env workers: {type(exc).__name__}: {exc}", file=sys.stderr)
            self.venv = None
        self.lock.release()

    def summary(self, abandoned: bool) -> dict:
        """How this session ended, from what is committed; written to summary.json."""
        s = self.state
        out = {"steps": s["step"], "target_steps": s["target_steps"], "complete": s["complete"],
               "wall_s": time.perf_counter() - self.t0, "interrupted": self.stop.signum is not None,
               "signal": signal.Signals(self.stop.signum).name if self.stop.signum else None,
               "abandoned_steps": int(self.model.num_timesteps) - s["step"] if abandoned else 0,
               "best_mean_pos_rms_mm": s["best_mean_pos_rms_mm"], "best_step": s["best_step"],
               "profile_s": self.profile.report()}
        atomic_write_text(self.out / "summary.json", _json(out))
        return out


def _check_resume(out: Path, config: TrainConfig, state: dict) -> None:
    """ValueError unless ``config`` is the run's config.json (but for steps) and its steps exceed the run's."""
    saved = TrainConfig.from_run(Path(out) / "config.json")
    differ = [k for k in settings.NAMES if k != "steps" and getattr(saved, k) != getattr(config, k)]
    if differ:
        raise ValueError(f"--resume: the settings differ from {out}/config.json in {', '.join(differ)}; a run keeps "
                         "the settings it was created with")
    if config.steps <= state["step"]:
        raise ValueError(f"--steps {config.steps} must be > {state['step']}, the steps the run has done "
                         "(--steps is the total)")


def _periodic(run: Run):
    """The SB3 callback of a run. SB3 calls on_step after an env step but before it stores the transition, and
    on_rollout_end after storing it: an off-policy run evaluates and checkpoints there, so that the model's step
    count and its replay buffer agree; on a stop, the step whose transition is not stored is not counted."""
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    class Periodic(BaseCallback):
        model: BaseAlgorithm

        def _on_step(self) -> bool:
            if not isinstance(self.model, OffPolicyAlgorithm):
                run.periodic(self.model.num_timesteps)
            if run.stop.signum is not None:
                self.model.num_timesteps -= self.training_env.num_envs  # this step is not stored (nor learnt)
                return False
            return True

        def _on_rollout_end(self) -> None:
            if isinstance(self.model, OffPolicyAlgorithm):
                run.periodic(self.model.num_timesteps)

    return Periodic()


def train(config: TrainConfig, out: Path, resume: bool = False, progress: bool = True,
          trust_pickle: bool = False, on_evaluation: Callable[[dict], None] | None = None) -> dict:
    """Train a new run in ``out`` (or resume it, ``config`` then being its own) up to ``config.steps`` env steps in
    total; the summary.

    Pickles (the model and replay buffer of a checkpoint, an ``init`` model) are loaded only if they are files this
    project wrote (their SHA-256 in the run's state.json), or with ``trust_pickle``.
    SIGINT/SIGTERM/SIGHUP: a stop at the next step and a last checkpoint (summary "interrupted"); a second signal
    drops the steps since the last checkpoint. Interrupted during set-up: raises Interrupted, the folder unchanged.
    ``on_evaluation`` is called with each periodic evaluation (eval.json's entry) once its checkpoint is committed.
    """
    if not isinstance(config, TrainConfig):
        raise TypeError(f"config must be a TrainConfig, not {type(config).__name__}")
    out = Path(out)
    if config.init and not resume:
        init_source(config.init, trust_pickle)
    with StopSignals(mode="raise") as stop, torch_threads(config.torch_threads):
        run = Run.open(out, config, stop, trust_pickle) if resume else Run.create(out, config, stop, trust_pickle)
        run.on_evaluation = on_evaluation
        try:
            at_a_step = run.learn(progress)
            if at_a_step:
                run.checkpoint()
            return run.summary(abandoned=not at_a_step)
        finally:
            run.close()


@contextlib.contextmanager
def torch_threads(n: int):
    """torch's intra-op thread count set to ``n`` (0: left as it is) for the block, then restored."""
    import torch

    before = torch.get_num_threads()
    if n:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """The command line: the run's folder and how to train it, then one option per setting (TrainConfig's fields)."""
    ap = argparse.ArgumentParser(prog="scara-train", description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="run folder (new, or with --resume an existing run); required but with "
                    "--print-config")
    ap.add_argument("--resume", action="store_true", help="continue the run in --out from its last checkpoint, with "
                    "its own settings (only --steps, the new total, may be given)")
    ap.add_argument("--config", metavar="FILE", help="settings from a TOML (.toml) or YAML (.yaml, .yml) file, the "
                    "options' names with underscores as keys (scara-train --print-config writes one); an option given "
                    "here overrides it")
    ap.add_argument("--print-config", action="store_true", help="write the settings (the defaults, --config, the "
                    "options) as a TOML config file to stdout, and do nothing else")
    ap.add_argument("--trust-pickle", action="store_true",
                    help="load pickles this project cannot vouch for (an --init .zip, a checkpoint without or with "
                    "another SHA-256 than its state.json records): a pickle can run any code, so only files you trust")
    ap.add_argument("--no-progress", dest="progress", action="store_false")
    seeds.add_options(ap)
    settings.add_options(ap)
    args = ap.parse_args(argv)
    if args.out is None and (args.resume or not args.print_config):
        ap.error("the following arguments are required: --out")
    seeds.check_options(ap, args)
    return args


def new_config(args: argparse.Namespace) -> TrainConfig:
    """The settings of a new run: the defaults, under --config's file, under the options given; ValueError for a bad
    setting in the file or a bad init."""
    file_settings = settings.read_file(args.config) if args.config else {}
    config = settings.layered(file_settings, settings.given_options(args), source=f"--config {args.config}")
    if config.init:
        init_source(config.init, args.trust_pickle)
    return config


def resume_config(args: argparse.Namespace) -> TrainConfig:
    """The run's own settings with the new total --steps; ValueError for options that would change them."""
    given = [settings.option(k) for k in settings.given_options(args) if k != "steps"]
    given = (["--config"] if args.config else []) + given
    if given:
        raise ValueError(f"--resume continues a run with the settings of its config.json: {', '.join(given)} cannot "
                         "be given with it (only --steps, the new total)")
    out = Path(args.out)
    state = read_state(out)
    config = TrainConfig.from_run(out / "config.json")
    if args.steps is None and state["complete"]:
        raise ValueError(f"the run in {out} is complete ({state['step']} steps); pass a larger --steps (the total)")
    # train() checks that --steps exceeds the steps done
    return dataclasses.replace(config, steps=args.steps if args.steps is not None else state["target_steps"])


def _where_it_stands(out: Path) -> str:
    """After a failure: the checkpoint the run folder holds, if it is one."""
    try:
        return f" ({out} holds its checkpoint of step {read_state(out)['step']}; --resume continues it)"
    except (ValueError, OSError):
        return ""


def main(argv: list[str] | None = None) -> int:
    """Exit codes: 0 done; 1 bad input or a failed run; 2 a malformed option (argparse); 130 stopped by Ctrl-C
    (SIGINT), 143 by SIGTERM, 129 by SIGHUP (the run folder then holds a checkpoint to resume)."""
    args = parse_args(argv)
    if args.seeds is not None:
        return seeds.command(args)
    try:
        require_extra(("stable_baselines3", "torch", "tensorboard"), "train", "scara-train")
        config = resume_config(args) if args.resume else new_config(args)
    except ValueError as exc:
        print(f"scara-train: {exc}", file=sys.stderr)
        return 1
    if args.print_config:
        print(config.to_toml(), end="")
        return 0
    return _train_command(args, config)


def _train_command(args: argparse.Namespace, config: TrainConfig) -> int:
    """train() for the command line: the summary on stdout, a failure on stderr; the exit code (see main)."""
    try:
        summary = train(config, Path(args.out), resume=args.resume, progress=args.progress,
                        trust_pickle=args.trust_pickle)
    except Interrupted as exc:
        where = "the run folder is as it was" if args.resume else "nothing was written"
        print(f"scara-train: interrupted ({exc}) during set-up; {where}", file=sys.stderr)
        return exc.exit_code
    except ValueError as exc:
        print(f"scara-train: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # a full disk, a write error: the run folder keeps its last checkpoint
        print(f"scara-train: {exc}{_where_it_stands(Path(args.out))}", file=sys.stderr)
        return 1
    print(json.dumps(summary, indent=1))
    return 128 + signal.Signals[summary["signal"]] if summary["signal"] else 0


if __name__ == "__main__":
    sys.exit(main())
