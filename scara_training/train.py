"""Training a policy into a run folder (the library of ``scara-train``, :mod:`scara_training.cli`): a residual on a
base controller (``base``), or with ``base="none"`` a policy acting on torques directly.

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

The settings: :class:`scara_training.config.TrainConfig`; the manifest and its checks: :mod:`scara_training.run_folder`;
several seeds, one such run folder each: :mod:`scara_training.seeds`.

The folder appears only once its step-0 checkpoint is written (it is built beside its name and renamed), so it can
always be resumed, and an interrupted set-up leaves nothing. Ctrl-C or SIGTERM stops at the next step with a last
checkpoint (exit code 130 / 143); a second one drops the steps since the previous checkpoint.
``scara-eval --policy RUN/`` evaluates a run (its ``policy.*``, no pickle).
"""

from __future__ import annotations

import contextlib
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

import scara_baselines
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
)
from scara_gym import files
from scara_policies.loading import algorithm, load_model
from scara_policies.policy import JSON_FILE, WEIGHTS_FILE, from_model
from scara_policies.residual_env import NO_BASE
from scara_policies.sidecar import run_env
from scara_training.config import TrainConfig
from scara_training.eval_events import write_evaluations
from scara_training.export import export
from scara_training.profile import Profile, instrumented
from scara_training.residual import TrainingPaths, TrainingPool, make_env, zero_last_layer
from scara_training.run_folder import (
    CHECKPOINTS,
    EVALUATED,
    LOCK,
    PUBLISHED,
    STATE,
    STATE_VERSION,
    check_checkpoint,
    check_new_out,
    check_resume,
    init_source,
    read_state,
    sha256_file,
    sign,
    trusted_sums,
    verified_bytes,
)


def _json(obj: Any) -> str:
    return json.dumps(obj, indent=1, default=float)


def train_env_factory(config: TrainConfig, rank: int, in_worker: bool = False):
    """A thunk that builds training env ``rank``; ``in_worker``: it runs in a SubprocVecEnv worker process, which
    then ignores stop signals (the main process stops it: a terminal's Ctrl-C reaches the whole process group)."""

    def make():
        from stable_baselines3.common.monitor import Monitor

        if in_worker:
            for sig in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)):
                if sig is not None:
                    signal.signal(sig, signal.SIG_IGN)
        env = make_env(config.base, **train_env_overrides(config))
        # Monitor: episode reward/length for the TensorBoard curve
        env = Monitor(TrainingPaths(env, training_pool(config)))
        env.reset(seed=config.seed * 1000 + rank)
        return env

    return make


def training_pool(config: TrainConfig) -> TrainingPool:
    """The run's training episodes: its pool of paths and its payload draws."""
    return TrainingPool.seeded(config.n_train_paths, config.train_path_seed, payload_range=config.payload_range,
                               zero_payload_fraction=config.zero_payload_fraction)


def train_env_overrides(config: TrainConfig, identify: bool = True) -> dict[str, Any]:
    """The kwargs of the run's training env over :func:`scara_training.residual.make_env`'s defaults (without
    ``identify``, without a learned base's ``base_kwargs``: the caller gives its own)."""
    residual: dict[str, Any] = {} if config.base == NO_BASE else {"residual_scale": config.residual_scale}
    if config.history:
        residual["history"] = config.history
    if config.train_torque_delay:
        residual["torque_delay"] = config.train_torque_delay
    return {"window": config.window, "position_scale": config.position_scale, "control_dt": config.control_dt,
            **residual, **robot(config, training=True, identify=identify)}


def robot(config: TrainConfig, training: bool, identify: bool = True) -> dict[str, Any]:
    """The env kwargs of the run's robot: its drive (in ``training``, the drive range's draws if the run has one)
    and (with ``identify``) a learned base's model identified on the drive preset (``base_kwargs``)."""
    kw: dict[str, Any] = {}
    if training and config.drive_range is not None:
        kw["drive_range"] = config.drive_range
    elif config.drive != "ideal":
        kw["drive"] = config.drive
    if identify and config.base in scara_baselines.LEARNED:
        from scara_evals.learned import gains_for

        kw["base_kwargs"] = gains_for(config.base, {"drive": config.drive})
    return kw


def make_venv(config: TrainConfig):
    """The training envs: with ``vector_env``, the n_envs arms of one native vector env in this process
    (:class:`scara_training.vec_env.ScaraVecEnv`); else in this process for one, in worker processes (forkserver)
    for more."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    n = config.n_envs
    if config.vector_env:
        from scara_training.vec_env import ScaraVecEnv

        venv = ScaraVecEnv.make(n, training_pool(config), config.base, info_keys=(), **train_env_overrides(config))
        venv.seed(config.seed * 1000)  # arm r's first episode seeded as training env r's (seed·1000 + r)
        return VecMonitor(venv)  # episode reward/length for the TensorBoard curve, as Monitor gives them
    if n == 1:
        return DummyVecEnv([train_env_factory(config, 0)])
    return SubprocVecEnv([train_env_factory(config, i, in_worker=True) for i in range(n)],
                         start_method="forkserver")


EVAL_HOLD = 5.0  #: s an evaluation run holds the path's end (0.5 s with quick_eval)
QUICK_WINDOW = 1.0  #: s, the window of a quick evaluation's run


def evaluation_runs(config: TrainConfig, quick: bool = False) -> list[tuple[str, Any, float, float]]:
    """The runs of one evaluation: (label, path (None: the report's), payload [kg], torque delay [s])."""
    from scara_gym.trajectory import random_path

    rng = np.random.default_rng(config.eval_path_seed)
    runs: list[tuple[str, Any, float, float]] = [("report", None, 3.0, 0.0)]
    for i in range(0 if quick else config.eval_paths):
        runs.append((f"heldout{i}", random_path(rng), float(rng.uniform(1.0, 5.0)), 0.0))
    if config.eval_torque_delay:
        runs.append(("report_delayed", None, 3.0, config.eval_torque_delay))
    return runs


def robot_seconds(config: TrainConfig, steps: int, evaluations: int) -> float:
    """Robot time [s] a run of ``steps`` env steps and ``evaluations`` evaluations used: the training episodes'
    simulated seconds and the evaluation runs' (each path's duration and its hold; the report's from
    scara_gym.trajectory.report_trajectory)."""
    from scara_gym.trajectory import report_trajectory

    runs = evaluation_runs(config, config.quick_eval)
    if config.quick_eval:  # each run a 1 s window
        return steps * config.control_dt + evaluations * len(runs) * QUICK_WINDOW
    durations = [(traj or report_trajectory()).duration + EVAL_HOLD for _, traj, _, _ in runs]
    return steps * config.control_dt + evaluations * float(sum(durations))


def run_seconds(folder: Path) -> float:
    """Robot time [s] a finished run (or a policy folder shipped from one) used in training: its training
    episodes' and its evaluations' simulated seconds (:func:`robot_seconds`); an identified base's identification
    comes on top (its report's ``robot_seconds``)."""
    config = TrainConfig.from_run(folder / "config.json")
    evaluations = len(files.load_json(folder / "eval.json", str(folder / "eval.json")))
    summary = folder / "summary.json"
    steps = files.load_json(summary, str(summary))["steps"] if summary.is_file() else config.steps  # (as far as it ran)
    return robot_seconds(config, steps, evaluations)


def evaluate(model, config: TrainConfig, quick: bool = False) -> dict[str, Any]:
    """The evals' metrics of the SB3 ``model`` on held-out whole paths (and the report scenario)."""
    return evaluate_policy(from_model(model, run_env(config.to_dict())), config, quick)


def evaluate_policy(policy, config: TrainConfig, quick: bool = False) -> dict[str, Any]:
    """The evals' metrics of a ``policy`` (:class:`scara_policies.policy.ResidualPolicy`) on ``config``'s
    evaluation runs, on its robot (``drive``, ``drive_range``): a kept model's evaluation, on another robot too."""
    from scara_evals.metrics import metrics
    from scara_evals.rollout import rollout

    runs = evaluation_runs(config, quick)
    out: dict[str, Any] = {}
    setup = robot(config, training=False)
    gains = setup.pop("base_kwargs", {})
    for label, traj, payload, delay in runs:
        kw = {**policy.env_kwargs(**gains), **setup, "payload_mass": payload, "hold_time": 0.5 if quick else EVAL_HOLD,
              "torque_delay": delay}
        if quick:
            kw["window"] = QUICK_WINDOW
        log = rollout(policy, seed=0, reset_options={"trajectory": traj} if traj is not None else None,
                      name=label, **kw)
        m = metrics(log)
        out[label] = {k: m[k] for k in ("pos_rms_mm", "pos_max_mm", "saturation_fraction", "steady_state_mm")}
    out["mean_pos_rms_mm"] = float(np.mean([v["pos_rms_mm"] for k, v in out.items() if isinstance(v, dict)]))
    return out


def make_model(config: TrainConfig, env, tb: Path | None, **algo_kwargs: Any):
    """A new SB3 model of ``config`` on ``env``, its actor's output layer zero (the untrained residual is 0);
    ``algo_kwargs`` over the algorithm's kwargs (a benchmark's shorter PPO rollout)."""
    if config.algo == "ppo":
        kwargs: dict[str, Any] = {"n_steps": 1024, "batch_size": 64}
    else:
        kwargs = {"batch_size": config.batch_size, "buffer_size": config.buffer_size,
                  "train_freq": config.train_freq, "gradient_steps": config.gradient_steps,
                  "learning_starts": config.learning_starts}
    kwargs.update(algo_kwargs)
    model = algorithm(config.algo)("MlpPolicy", env, policy_kwargs={"net_arch": list(config.net)}, seed=config.seed,
                                   device="cpu", verbose=0, learning_rate=config.learning_rate,
                                   tensorboard_log=str(tb) if tb else None, gamma=config.gamma, **kwargs)
    if config.base != NO_BASE:
        zero_last_layer(model)
    return model


class Run:
    """A run folder being trained: its envs, model, evaluation history and the state last committed to disk."""

    def __init__(self, out: Path, config: TrainConfig, lock: FileLock, stop: StopSignals, state: dict | None = None,
                 trust_pickle: bool = False, name: str | None = None):
        self.out, self.config, self.lock, self.stop = out, config, lock, stop
        self.state: Any = state  #: state.json's data (None until a run's first commit)
        self.trust_pickle = trust_pickle  #: load pickles without their SHA-256 check (--trust-pickle)
        self.name = name or Path(out).name  #: the run's name, as its exported policy carries it
        self.venv = None
        self.model: Any = None  #: the SB3 model, made or loaded by the session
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
        check_new_out(out)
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
        check_resume(out, config, state)
        check_checkpoint(out, state, trust_pickle)  # before any work: the pickles are this run's own
        lock = FileLock(out / LOCK, persistent=True)
        if not lock.acquire():
            raise ValueError(f"--resume: another scara-train (pid {lock.holder()}) is training in {out}")
        run = None
        try:
            state = read_state(out)  # again, under the lock
            check_resume(out, config, state)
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
        ckpt, sums = self.out / self.state["checkpoint"], trusted_sums(self.state)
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
        self.history = files.load_json(ckpt / "eval.json", str(ckpt / "eval.json"), 16 * files.MAX_FILE_BYTES)

    def record(self, step: int) -> float:
        """Evaluate the model (this may be interrupted: nothing changes then) and add it to the history."""
        with self.profile.part("evaluation"):
            res = evaluate(self.model, self.config, quick=self.config.quick_eval)
        res["steps"], res["wall_s"] = step, time.perf_counter() - self.t0
        with self.stop.mode_as("hold"):
            if self.config.keep_evaluated:
                self._keep_evaluated(step)
            self.history.append(res)
            if res["mean_pos_rms_mm"] < self.best:
                self.best, self.best_step = res["mean_pos_rms_mm"], step
        return res["mean_pos_rms_mm"]

    def _keep_evaluated(self, step: int) -> None:
        """The evaluated model's safe files in evaluated/step-N/ (written whole, then renamed into place)."""
        final = self.out / EVALUATED / f"step-{step:09d}"
        tmp = final.with_name(f".{final.name}.partial")
        for leftover in (tmp, final):  # of a crashed session, this tool's own
            shutil.rmtree(leftover, ignore_errors=True)
        tmp.mkdir(parents=True)
        export(self.model, self.config.to_dict(), tmp, name=f"{self.name}-step-{step}")
        os.rename(tmp, final)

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
        sums = {p.name: sha256_file(p) for p in sorted(final.iterdir()) if p.is_file()}
        state = {"version": STATE_VERSION, "step": step, "target_steps": self.config.steps,
                 "complete": step >= self.config.steps, "checkpoint": f"{CHECKPOINTS}/{name}",
                 "evals": len(self.history), "best_step": self.best_step,
                 "best_mean_pos_rms_mm": self.best if math.isfinite(self.best) else None,
                 "sha256": sums, "signature": sign(sums),  # (this user's scara-train recorded these checksums)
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
        data = verified_bytes(previous / "best.zip", trusted_sums(self.state).get("best.zip"), self.trust_pickle,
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
