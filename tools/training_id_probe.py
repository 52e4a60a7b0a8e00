"""SB3 SAC for STEPS steps on ``gym.make("Scara-ResidualTrain-v0")`` against its base (the zero residual): the mean
return, mean RMS position error [mm] and early ends over the windows of seeds 100-107
(docs/measurements/training_id_sac.md).

Usage: ``python tools/training_id_probe.py STEPS zero|default|base`` (zero: scara-train's zero start, 64×64,
γ = 0.95, 1000 warm-up steps; default: SB3's defaults; base: the zero residual only).
"""

import sys
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import SAC

import scara_gym
from scara_training.residual import zero_last_layer

SEEDS = range(100, 108)


def evaluate(act) -> tuple[float, float, int]:
    """(mean return, mean RMS ‖e_p‖ [mm], early ends) of ``act(obs)`` over the windows of :data:`SEEDS`."""
    env = gym.make(scara_gym.TRAINING_ENV_ID)
    returns, errors, early = [], [], 0
    for seed in SEEDS:
        obs, _ = env.reset(seed=seed)
        total, e, done, terminated = 0.0, [], False, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(act(obs))
            total += reward
            e.append(info["position_error"])
            done = terminated or truncated
        returns.append(total)
        errors.append(float(np.sqrt(np.mean(np.square(e)))) * 1e3)
        early += int(terminated)
    return float(np.mean(returns)), float(np.mean(errors)), early


def main() -> None:
    steps, kind = int(sys.argv[1]), sys.argv[2]
    torch.set_num_threads(1)
    if kind == "base":
        print("base", evaluate(lambda o: np.zeros(4, np.float32)))
        return
    env = gym.make(scara_gym.TRAINING_ENV_ID)
    if kind == "default":
        model = SAC("MlpPolicy", env, seed=0, device="cpu", verbose=0)
    else:
        model = SAC("MlpPolicy", env, seed=0, device="cpu", verbose=0, gamma=0.95, learning_starts=1000,
                    policy_kwargs={"net_arch": [64, 64]})
        zero_last_layer(model)
    t0 = time.perf_counter()
    model.learn(steps)
    print(f"{kind}: {steps} steps in {time.perf_counter() - t0:.0f} s",
          evaluate(lambda o: model.predict(o, deterministic=True)[0]))


if __name__ == "__main__":
    main()
