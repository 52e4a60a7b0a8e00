"""Digests of what the envs return on a fixed set of runs, to freeze the behaviour of the default robot.

``python tests/frozen_runs.py > tests/data/frozen_digests.json`` records them (from a checkout, with
``PYTHONPATH`` at it); tests/test_frozen.py compares the current code with the recorded file. Only public API is
used, so a digest can be taken on an older commit and compared with a newer one. Each digest is a SHA-256 of every
observation, reward, flag and info entry of the run, in order, as their bytes (float64/float32 bits).
"""

from __future__ import annotations

import hashlib
import json
import sys
from collections.abc import Callable

import gymnasium as gym
import numpy as np

import scara_baselines
import scara_gym  # noqa: F401  (registers the env ids)


def _feed(h, value) -> None:
    if isinstance(value, dict):
        for key in sorted(value):
            h.update(key.encode())
            _feed(h, value[key])
    elif isinstance(value, str):
        h.update(value.encode())
    elif isinstance(value, (list, tuple)):
        for v in value:
            _feed(h, v)
    else:
        arr = np.asarray(value)
        if arr.dtype == object:  # (strings: their text, not the pointers' bytes)
            _feed(h, arr.tolist())
            return
        h.update(str(arr.dtype).encode() if arr.dtype.kind != "b" else b"bool")
        h.update(np.ascontiguousarray(arr).tobytes())


def _actions(rng: np.random.Generator, n: int, shape: tuple, scale: float) -> list:
    """Random actions, some outside [−1, 1], alternating float32 and float64 (both compiled entry types)."""
    out = []
    for k in range(n):
        a = rng.uniform(-1.3, 1.3, shape) * scale
        out.append(a.astype(np.float32) if k % 2 == 0 else a)
    return out


def single(steps: int, scale: float = 1.0, seed: int = 0, **kwargs) -> str:
    env = gym.make("Scara-Track-v0", **kwargs)
    h = hashlib.sha256()
    obs, info = env.reset(seed=seed)
    _feed(h, (obs, info))
    rng = np.random.default_rng(seed + 100)
    for a in _actions(rng, steps, (4,), scale):
        obs, reward, terminated, truncated, info = env.step(a)
        _feed(h, (obs, np.float64(reward), terminated, truncated, info))
        if terminated or truncated:
            obs, info = env.reset()
            _feed(h, (obs, info))
    env.close()
    return h.hexdigest()


def vector(steps: int, n: int, scale: float = 1.0, seed: int = 0, **kwargs) -> str:
    env = gym.make_vec("Scara-Track-v0", num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    h = hashlib.sha256()
    obs, info = env.reset(seed=seed)
    _feed(h, (obs, info))
    rng = np.random.default_rng(seed + 200)
    for a in _actions(rng, steps, (n, 4), scale):
        obs, reward, terminated, truncated, info = env.step(a)
        _feed(h, (obs, reward, terminated, truncated, info))
    env.close()
    return h.hexdigest()


def _inner(name: str) -> dict:
    return {"inner_controller": scara_baselines.make(name)}


#: name → the run (each a few seconds at most)
RUNS: dict[str, Callable[[], str]] = {
    "open_report": lambda: single(1500, 0.05),
    "open_saturating": lambda: single(300, 3.0, seed=1, hold_time=0.0),
    "open_random_payloads": lambda: single(1200, 0.05, seed=2, trajectory="random", payload_range=(0.0, 5.0),
                                           friction_range=(0.8, 1.2), control_dt=0.005, window=2.0),
    "inner_inverse_dynamics": lambda: single(1500, 0.5, **_inner("inverse_dynamics")),
    "inner_adaptive_5ms": lambda: single(400, 0.5, control_dt=0.005, **_inner("adaptive")),
    "inner_computed_torque_integral": lambda: single(1000, 0.5, seed=3, trajectory="random",
                                                     **_inner("computed_torque_integral")),
    "inner_os_inverse_dynamics": lambda: single(1000, 0.5, **_inner("os_inverse_dynamics")),
    "inner_pd_gravity": lambda: single(1000, 0.5, **_inner("pd_gravity")),
    "noisy": lambda: single(800, 0.05, seed=4, position_noise=1e-4, velocity_noise=1e-3),
    "torque_delay_noise": lambda: single(800, 0.05, seed=5, torque_delay=0.002, torque_noise=0.01),
    "force_pulse": lambda: single(800, 0.05, seed=6, force_pulse=(0.2, 0.3, (50.0, 0.0, 0.0))),
    "pick_place": lambda: single(1200, 0.05, seed=7, pick_place="random", trajectory="random"),
    "param_randomization": lambda: single(800, 0.05, seed=8, param_randomization=0.1),
    "vector_open": lambda: vector(600, 3, 0.05, trajectory="random", payload_range=(0.0, 4.0), window=0.3),
    "vector_inner": lambda: vector(600, 3, 0.5, seed=9, window=0.25, **_inner("inverse_dynamics")),
}


def digests() -> dict[str, str]:
    return {name: run() for name, run in RUNS.items()}


if __name__ == "__main__":
    json.dump(digests(), sys.stdout, indent=1, sort_keys=True)
    print()
