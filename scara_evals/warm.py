"""Compile and cache every kernel once (``python -m scara_evals.warm``; ``make`` runs it after installing).

numba compiles a kernel at its first call with each combination of argument types and caches the machine code on
disk (:mod:`scara_gym.compiled`). This runs what an evaluation runs, briefly: every baseline as the single env's
inner controller and in a vector env of two arms, a policy-mode step, a disturbed env, the drive presets, and every
IK algorithm on a short path — so that later processes (``scara-eval``'s workers among them) load the kernels
instead of compiling.
"""

from __future__ import annotations

import sys
import time

import gymnasium as gym
import numpy as np

import scara_baselines
import scara_gym  # noqa: F401  (registers the env ids)
from scara_baselines import clik
from scara_evals.learned import datasheet_of
from scara_gym.params import ScaraParams
from scara_gym.trajectory import report_trajectory
from scara_gym.vector_env import ScaraTrackVectorEnv

_STEPS = 5


def _steps(env, action) -> None:
    env.reset(seed=0)
    for _ in range(_STEPS):
        env.step(action)


def warm() -> float:
    """Compile every kernel an evaluation calls; returns the seconds it took."""
    start = time.perf_counter()
    zero = np.zeros(4, dtype=np.float32)
    _steps(gym.make("Scara-Track-v0"), zero)
    _steps(gym.make("Scara-Track-v0"), zero.astype(np.float64))  # the compiled step's second action type
    _steps(gym.make("Scara-Track-v0", position_noise=1e-3, velocity_noise=1e-3, torque_delay=0.002,
                    torque_noise=0.01, param_randomization=0.1, force_pulse=(0.0, 0.01, (1.0, 0.0, 0.0)),
                    pick_place="random", trajectory="random"), zero)
    for name in scara_baselines.names():
        _steps(gym.make("Scara-Track-v0", inner_controller=scara_baselines.make(name)), zero)
        _steps(ScaraTrackVectorEnv(2, inner_controller=scara_baselines.make(name), autoreset_mode="disabled"),
               np.zeros((2, 4)))
    _steps(ScaraTrackVectorEnv(2, position_noise=1e-3), np.zeros((2, 4), dtype=np.float32))
    for drive in ("industrial", "worn"):  # the drive trains' kernels (worn: a one-step-longer delay line)
        _steps(gym.make("Scara-Track-v0", drive=drive, inner_controller=scara_baselines.make("inverse_dynamics")),
               zero)
        tuned = scara_baselines.make("computed_torque_integral_tuned", datasheet=datasheet_of(drive))  # the guard's
        _steps(gym.make("Scara-Track-v0", drive=drive, inner_controller=tuned), zero)
        _steps(ScaraTrackVectorEnv(2, drive=drive), np.zeros((2, 4), dtype=np.float32))
    params = ScaraParams()
    for algorithm in clik.ALGORITHMS.values():
        algorithm(report_trajectory(params), params, t_end=0.01)
    return time.perf_counter() - start


def main() -> int:
    print(f"scara-gym: kernels compiled and cached ({warm():.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
