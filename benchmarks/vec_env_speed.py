"""SB3 PPO training speed on the native vector env's adapter against SB3's own vector envs, as ratios in one run.

The task is ``make train-plain``'s (plain RL, ``--base none``, drives drawn from ``industrial_train``, payloads in
1-5 kg), built by scara-train's own ``make_venv`` / ``train_env_factory`` three ways:

- ``vector``: ``--n-envs N --vector-env``, the N arms of one native vector env in this process
  (``scara_training.vec_env.ScaraVecEnv``);
- ``subproc``: ``SubprocVecEnv`` of 2 worker processes (``--n-envs 2``: one per core here);
- ``dummy``: ``DummyVecEnv`` of N single envs in this process.

Each mode learns ``--steps`` env steps with PPO (scara-train's model: ``make_model``, torch on the run's threads),
in ``--rounds`` interleaved rounds, the fastest of each mode kept (so that the modes meet the machine's noise
alike); steps/s counts env steps (transitions) over the whole ``learn()``, PPO's updates included, as a run spends
them. Prints a markdown table with the ratios. Time it on a quiet machine: absolute figures on a shared VM vary.

Run: .venv/bin/python benchmarks/vec_env_speed.py [--n-envs 16] [--steps 65536] [--rounds 2] [--modes vector,...]
     [--quick]   (a tiny run that only checks the script works)
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

from scara_training import train
from scara_training.config import TrainConfig

MODES = ("vector", "subproc", "dummy")
#: make train-plain's task
TASK = TrainConfig(algo="ppo", base="none", history=0, drive="industrial", drive_range="industrial_train",
                   payload_range=(1.0, 5.0), zero_payload_fraction=0.0)


def make(mode: str, config: TrainConfig):
    """The training envs of ``mode``."""
    if mode == "vector":
        return train.make_venv(replace(config, vector_env=True))
    if mode == "subproc":
        return train.make_venv(replace(config, n_envs=2, vector_env=False))
    if mode == "dummy":
        return VecMonitor(DummyVecEnv([train.train_env_factory(config, r) for r in range(config.n_envs)]))
    raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")


def steps_per_s(mode: str, config: TrainConfig, steps: int, rollout: int) -> float:
    """Env steps per second of PPO learning ``steps`` steps on ``mode``'s envs (a rollout of ``rollout``
    transitions in all, whatever the number of envs)."""
    venv = make(mode, config)
    try:
        model = train.make_model(config, venv, None, n_steps=max(1, rollout // venv.num_envs))
        with train.torch_threads(config.torch_threads):
            model.learn(total_timesteps=min(steps, rollout))  # warm-up: kernels loaded, the first reset done
            t0 = time.perf_counter()
            model.learn(total_timesteps=steps, reset_num_timesteps=False)
            wall = time.perf_counter() - t0
        return steps / wall
    finally:
        venv.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-envs", type=int, default=16, help="arms of the vector env and single envs of dummy")
    ap.add_argument("--steps", type=int, default=65_536, help="env steps timed per mode and round")
    ap.add_argument("--rollout", type=int, default=16_384, help="PPO's rollout [transitions, all envs together]")
    ap.add_argument("--rounds", type=int, default=2, help="interleaved rounds; the fastest of each mode is kept")
    ap.add_argument("--modes", default=",".join(MODES), help="comma-separated, of " + ", ".join(MODES))
    ap.add_argument("--quick", action="store_true", help="a tiny run (4 envs, 128 steps, one round): checks it runs")
    args = ap.parse_args()
    modes = [m for m in args.modes.split(",") if m]
    unknown = sorted(set(modes) - set(MODES))
    if unknown:
        ap.error(f"--modes: unknown {', '.join(unknown)}; known: {', '.join(MODES)}")
    n_envs, steps, rollout, rounds = (4, 128, 64, 1) if args.quick else \
        (args.n_envs, args.steps, args.rollout, args.rounds)
    config = replace(TASK, n_envs=n_envs, **({"window": 0.3, "n_train_paths": 2} if args.quick else {}))
    best = dict.fromkeys(modes, 0.0)
    for _ in range(rounds):
        for mode in modes:
            best[mode] = max(best[mode], steps_per_s(mode, config, steps, rollout))
    ref = best.get("vector")
    print(f"PPO on make train-plain's task, {steps} env steps per mode, best of {rounds} round(s), "
          f"N = {n_envs} (subproc: 2 workers)\n")
    print("| envs | env steps/s | vector ÷ this |\n| --- | --- | --- |")
    for mode in modes:
        ratio = f"{ref / best[mode]:.2f}" if ref else "-"
        print(f"| {mode} | {best[mode]:.0f} | {ratio} |")


if __name__ == "__main__":
    main()
