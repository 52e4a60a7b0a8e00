"""Cost per arm-step of Scara-Track-v0 — single env (gym.make) and the native vector env (gym.make_vec,
vector_entry_point) at N arms and MuJoCo thread counts — against a raw ``mj_step`` of the same model, all in one
run (ratios; never absolute times in tests). Control period 1 ms, the report's path, zero action unless said.

- raw: ``mujoco.mj_step`` on one MjData from Python, replaying episodes of the env's lengths from its start state;
- single: ``gym.make("Scara-Track-v0")``; its cost ratio against Reacher-v5's (frame_skip=1) in the same run, each
  the fastest of interleaved rounds;
- vector: N arms, zero action, and the batched inverse dynamics as the 1 kHz inner controller;
- ``mujoco.rollout`` and ``mujoco.batch`` stepped one step per call (N arms, zero torque, no task): the choice.

- ``--against COMMIT``: the single env's step (zero action, and with inverse dynamics as the 1 kHz inner
  controller) against the same env of COMMIT in the same run: one process per tree (COMMIT checked out in a
  temporary git worktree, removed after), rounds interleaved, the fastest of each kept.

Run: .venv/bin/python benchmarks/env_speed.py [--steps N] [--quick] [--rounds R] [--round-steps S]
     [--against COMMIT]
"""

import argparse
import copy
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import mujoco.batch
import mujoco.rollout
import numpy as np

import scara_baselines
import scara_gym  # noqa: F401  (registers Scara-Track-v0)
from scara_gym.vector_env import ScaraTrackVectorEnv


def single_cost(env, n: int) -> tuple[float, list[int]]:
    """Seconds per env step of ``env`` with zero action (resets included), and the episode lengths."""
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    env.reset(seed=0)
    lengths, k = [], 0
    t0 = time.perf_counter()
    for _ in range(n):
        _, _, terminated, truncated, _ = env.step(action)
        k += 1
        if terminated or truncated:
            lengths.append(k)
            k = 0
            env.reset(seed=0)
    elapsed = time.perf_counter() - t0
    lengths.append(k)
    return elapsed / n, lengths


def raw_cost(model, data, lengths: list[int]) -> float:
    """Seconds per raw mj_step replaying episodes of ``lengths`` from the state in ``data``."""
    start = copy.copy(data)
    steps = 0
    t0 = time.perf_counter()
    for length in lengths:
        mujoco.mj_copyData(data, model, start)
        for _ in range(length):
            mujoco.mj_step(model, data)
        steps += length
    return (time.perf_counter() - t0) / steps


def single_costs(steps: int, rounds: int) -> tuple[float, float, float, float]:
    """Seconds per step of the SCARA env, its raw mj_step, Reacher-v5 and its raw mj_step: each the fastest of
    ``rounds`` interleaved rounds of ``steps`` steps (timeit's advice: the minimum is the cost, the rest is the
    machine's noise; interleaving exposes all four to the same noise)."""
    envs = (gym.make("Scara-Track-v0"), gym.make("Reacher-v5", frame_skip=1))
    for env in envs:
        single_cost(env, steps // 10)  # warm-up: reference tables, caches
    best = [math.inf] * 4
    for _ in range(rounds):
        for i, env in enumerate(envs):
            t_env, lengths = single_cost(env, steps)
            env.reset(seed=0)
            t_raw = raw_cost(env.unwrapped.model, env.unwrapped.data, lengths)
            best[2 * i], best[2 * i + 1] = min(best[2 * i], t_env), min(best[2 * i + 1], t_raw)
    return tuple(best)


def vector_cost(n_arms: int, steps: int, nthread: int | None, inner: bool, drive: str | None = None) -> float:
    """Seconds per arm-step of the vector env (autoreset on, every arm the report's path) on ``drive``."""
    kwargs = {"inner_controller": scara_baselines.make("inverse_dynamics")} if inner else {}
    venv = ScaraTrackVectorEnv(n_arms, nthread=nthread, drive=drive, **kwargs)
    zero = np.zeros((n_arms, 4), dtype=np.float32)
    venv.reset(seed=0)
    for _ in range(max(10, steps // 10)):
        venv.step(zero)
    t0 = time.perf_counter()
    for _ in range(steps):
        venv.step(zero)
    return (time.perf_counter() - t0) / (steps * n_arms)


def drive_costs(n_arms: int, steps: int, rounds: int) -> dict[tuple[str, bool], float]:
    """Seconds per arm-step of the vector env at ``n_arms`` on the ideal and the industrial drives, zero action and
    batched inverse dynamics inside, every thread: the fastest of ``rounds`` interleaved rounds."""
    best: dict[tuple[str, bool], float] = {}
    for _ in range(rounds):
        for inner in (False, True):
            for drive in ("ideal", "industrial"):
                t = vector_cost(n_arms, steps, 0, inner, drive)
                best[drive, inner] = min(best.get((drive, inner), t), t)
    return best


def rollout_cost(n_arms: int, steps: int, nthread: int) -> float:
    """Seconds per arm-step of mujoco.rollout called for one step at a time (zero torque, no task around it)."""
    env = gym.make("Scara-Track-v0").unwrapped
    env.reset(seed=0)
    model, data = env.model, env.data
    size = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state = np.empty(size)
    mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    states = np.tile(state, (n_arms, 1))
    datas = [copy.copy(data) for _ in range(max(1, nthread))]
    control = np.zeros((n_arms, 1, model.nu))
    out = np.empty((n_arms, 1, size))
    with mujoco.rollout.Rollout(nthread=nthread) as pool:
        t0 = time.perf_counter()
        for _ in range(steps):
            pool.rollout(model, datas if nthread else datas[:1], states, control, state=out, nstep=1)
            states = out[:, 0]
        return (time.perf_counter() - t0) / (steps * n_arms)


def batch_cost(n_arms: int, steps: int, nthread: int) -> float:
    """Seconds per arm-step of mujoco.batch.Batch stepped one step per call (zero torque, no task around it)."""
    env = gym.make("Scara-Track-v0").unwrapped
    env.reset(seed=0)
    batch = mujoco.batch.Batch(env.model, n_arms, nthread=nthread)
    batch.bind("qpos")[:] = env.data.qpos
    batch.bind("qvel")[:] = env.data.qvel
    t0 = time.perf_counter()
    for _ in range(steps):
        batch.step()
    return (time.perf_counter() - t0) / (steps * n_arms)


def serve(steps: int) -> None:
    """Answer one line per request on stdin: "open" or "inner" → one round of the single env (zero action, or with
    inverse dynamics inside) and of its raw mj_step, "<env s> <raw s>" per step on stdout."""
    envs = {"open": gym.make("Scara-Track-v0"),
            "inner": gym.make("Scara-Track-v0", inner_controller=scara_baselines.make("inverse_dynamics"))}
    for env in envs.values():
        single_cost(env, steps // 10)
    for line in sys.stdin:
        env = envs[line.strip()]
        t_env, lengths = single_cost(env, steps)
        env.reset(seed=0)
        print(f"{t_env} {raw_cost(env.unwrapped.model, env.unwrapped.data, lengths)}", flush=True)


def against(commit: str, steps: int, rounds: int) -> None:
    """The single env of this tree and of ``commit`` side by side, rounds interleaved, the fastest kept."""
    root = Path(__file__).resolve().parent.parent
    with tempfile.TemporaryDirectory() as tmp:
        other = Path(tmp) / "tree"
        subprocess.run(["git", "-C", str(root), "worktree", "add", "--detach", "-q", str(other), commit], check=True)
        try:
            trees = {"this tree": root, commit: other}
            procs = {name: subprocess.Popen([sys.executable, __file__, "--serve", "--round-steps", str(steps)],
                                            cwd=tree, env={**os.environ, "PYTHONPATH": str(tree)},
                                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
                     for name, tree in trees.items()}
            best = {(name, kind): (math.inf, math.inf) for name in trees for kind in ("open", "inner")}
            for _ in range(rounds):
                for kind in ("open", "inner"):
                    for name, proc in procs.items():
                        proc.stdin.write(kind + "\n")
                        proc.stdin.flush()
                        t_env, t_raw = map(float, proc.stdout.readline().split())
                        old = best[name, kind]
                        best[name, kind] = (min(old[0], t_env), min(old[1], t_raw))
            for proc in procs.values():
                proc.stdin.close()
                proc.wait()
        finally:
            subprocess.run(["git", "-C", str(root), "worktree", "remove", "--force", str(other)], check=True)
    print(f"{'single env, fastest of ' + str(rounds) + ' rounds':<44}{'µs / step':>10}{'÷ raw':>8}{'÷ ' + commit:>12}")
    for kind, what in (("open", "zero action"), ("inner", "inverse dynamics inside")):
        base = best[commit, kind][0]
        for name in trees:
            t_env, t_raw = best[name, kind]
            print(f"{name + ', ' + what:<44}{t_env * 1e6:>10.2f}{t_env / t_raw:>8.2f}{t_env / base:>12.2f}")
    print("target: this tree's zero-action step <= 1.25 x the commit's")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=20000, help="sets the vector envs' step counts")
    parser.add_argument("--quick", action="store_true", help="fewer arm counts (N = 1, 64)")
    parser.add_argument("--rounds", type=int, default=20, help="interleaved rounds of the single envs (fastest kept)")
    parser.add_argument("--round-steps", type=int, default=2000, help="env steps of a round of the single envs")
    parser.add_argument("--against", metavar="COMMIT", help="the single env against COMMIT's, side by side")
    parser.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)  # --against's worker
    parser.add_argument("--drives", action="store_true", help="only the industrial drives against the ideal, N = 64")
    args = parser.parse_args()
    if args.serve:
        return serve(args.round_steps)
    if args.drives:
        return print_drives(args.steps)
    if args.against:
        return against(args.against, args.round_steps, args.rounds)
    t_single, t_raw, t_reacher, t_reacher_raw = single_costs(args.round_steps, args.rounds)
    print(f"raw mj_step of the SCARA: {t_raw * 1e6:.2f} µs\n")
    print(f"{'env':<52}{'µs / arm-step':>14}{'÷ raw':>8}")
    print(f"{'Scara-Track-v0, gym.make':<52}{t_single * 1e6:>14.2f}{t_single / t_raw:>8.2f}")
    print(f"{'Reacher-v5 (frame_skip=1) ÷ its own raw mj_step':<52}{t_reacher * 1e6:>14.2f}"
          f"{t_reacher / t_reacher_raw:>8.2f}")
    print(f"single env's ratio / Reacher-v5's = {(t_single / t_raw) / (t_reacher / t_reacher_raw):.2f}"
          "  (target <= 1.25)\n")
    arms = (1, 64) if args.quick else (1, 8, 64, 256)
    for n in arms:
        steps = max(200, 40 * args.steps // (10 * n))
        for nthread in (1, 2, 0):
            for inner in (False, True):
                t = vector_cost(n, steps, nthread, inner)
                what = "batched inverse dynamics inside" if inner else "zero action"
                print(f"{f'vector N={n:<4} nthread={nthread} {what}':<52}{t * 1e6:>14.2f}{t / t_raw:>8.2f}")
        t = rollout_cost(n, max(100, 20 * args.steps // (10 * n)), 2 if n >= 8 else 0)
        print(f"{f'mujoco.rollout N={n:<4} one step per call':<52}{t * 1e6:>14.2f}{t / t_raw:>8.2f}")
        t = batch_cost(n, max(100, 20 * args.steps // (10 * n)), 2 if n >= 8 else 1)
        print(f"{f'mujoco.batch N={n:<4} one step per call':<52}{t * 1e6:>14.2f}{t / t_raw:>8.2f}")
    print("\ntargets at N = 64, 1 ms, zero action: <= 1.5 x raw; with batched inverse dynamics inside: <= 2 x raw")
    print_drives(args.steps)


def print_drives(steps: int, n_arms: int = 64) -> None:
    best = drive_costs(n_arms, max(200, 40 * steps // (10 * n_arms)), 3)
    print(f"\n{'vector N=' + str(n_arms) + ', every thread, fastest of 3 rounds':<52}{'µs / arm-step':>14}"
          f"{'÷ ideal':>9}")
    for inner in (False, True):
        what = "inverse dynamics inside" if inner else "zero action"
        for drive in ("ideal", "industrial"):
            t = best[drive, inner]
            print(f"{f'{drive}, {what}':<52}{t * 1e6:>14.2f}{t / best['ideal', inner]:>9.2f}")
    print("target: industrial <= 1.5 x ideal")


if __name__ == "__main__":
    main()
