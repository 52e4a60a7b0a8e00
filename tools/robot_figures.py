"""PNG pictures of the robot (the report's Fig. 2.2) and a frame of an episode, for the README and docs.

Run: MUJOCO_GL=egl .venv/bin/python tools/robot_figures.py   (writes docs/img/robot_*.png)
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from pathlib import Path  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import scara_gym  # noqa: E402, F401
from scara_gym.manipulability import REPORT_CONFIGURATIONS  # noqa: E402
from scara_gym.rendering import render_configuration, write_png  # noqa: E402
from scara_gym.trajectory import report_trajectory  # noqa: E402

OUT = Path(__file__).resolve().parents[1] / "docs" / "img"


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    path = report_trajectory().sample(np.linspace(0, 40, 400))[0][:, :3]
    tiles = [render_configuration(q, width=400, height=300, path=path) for q in REPORT_CONFIGURATIONS[1:4]]
    write_png(OUT / "robot_configurations.png", np.concatenate(tiles, axis=1))
    env = gym.make("Scara-Track-v0", render_mode="rgb_array", width=640, height=480, control_dt=0.01)
    obs, info = env.reset(seed=0)
    eff = env.unwrapped.params.effort
    for _ in range(1200):  # a joint PD on the reference, only to move the arm along the path for the picture
        ref = info["reference"]
        tau = 2000 * (ref[12:16] - info["q"]) + 200 * (ref[16:20] - info["qd"])
        tau[2] -= 6.0 * 9.81
        obs, _, term, trunc, info = env.step(np.clip(tau / eff, -1, 1).astype(np.float32))
    write_png(OUT / "robot_episode.png", env.render())
    print(f"wrote {OUT}/robot_configurations.png, robot_episode.png")


if __name__ == "__main__":
    main()
