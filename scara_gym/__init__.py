"""scara-gym: a Gymnasium environment of a MuJoCo SCARA robot tracking a 3D path.

Importing the package registers ``Scara-Track-v0`` (``gym.make("Scara-Track-v0")``), ``Scara-Residual-v0``, the
residual-RL task on a baseline controller, ``Scara-ResidualTrain-v0``, the task ``scara-train`` trains on by default
(both built by :mod:`scara_policies.residual_env`), and ``Scara-ResidualDriveTrain-v0``, the task of the method on
the real drives (``make train``: :mod:`scara_training.training_ids`); registering imports nothing of them.
"""

import gymnasium as gym

from scara_gym import compiled
from scara_gym.params import ScaraParams, dynamic_parameters
from scara_gym.task import InnerController, Task
from scara_gym.trajectory import Trajectory, load_path, random_path, report_trajectory

__version__ = "0.1.0"

ENV_ID = "Scara-Track-v0"
RESIDUAL_ENV_ID = "Scara-Residual-v0"
TRAINING_ENV_ID = "Scara-ResidualTrain-v0"
DRIVE_TRAINING_ENV_ID = "Scara-ResidualDriveTrain-v0"
#: control steps of a training episode: its 3 s window at the 10 ms period (scara_policies.residual_env.TRAINING_TASK)
TRAINING_EPISODE_STEPS = 300

compiled.announce()  # the first import after install says that the kernels compile (once)

if ENV_ID not in gym.registry:
    # The env enforces reset-before-step itself and is checked by tests with both env checkers, so gym.make
    # skips the two wrappers that would otherwise cost ~10 % of a 1 kHz step.
    gym.register(id=ENV_ID, entry_point="scara_gym.env:ScaraTrackEnv",
                 vector_entry_point="scara_gym.vector_env:ScaraTrackVectorEnv", order_enforce=False,
                 disable_env_checker=True)
if RESIDUAL_ENV_ID not in gym.registry:
    gym.register(id=RESIDUAL_ENV_ID, entry_point="scara_policies.residual_env:make",
                 vector_entry_point="scara_policies.residual_env:make_vector", order_enforce=False,
                 disable_env_checker=True)
if TRAINING_ENV_ID not in gym.registry:
    # Gymnasium's defaults: the passive env checker, the order-enforcing wrapper and TimeLimit at the window's steps
    gym.register(id=TRAINING_ENV_ID, entry_point="scara_policies.residual_env:make_training",
                 max_episode_steps=TRAINING_EPISODE_STEPS)
if DRIVE_TRAINING_ENV_ID not in gym.registry:  # the same window and period (tests/test_registered_ids.py)
    gym.register(id=DRIVE_TRAINING_ENV_ID, entry_point="scara_training.training_ids:make_drive_training",
                 max_episode_steps=TRAINING_EPISODE_STEPS)

__all__ = [
    "DRIVE_TRAINING_ENV_ID", "ENV_ID", "RESIDUAL_ENV_ID", "TRAINING_ENV_ID", "TRAINING_EPISODE_STEPS",
    "InnerController", "ScaraParams", "Task",
    "Trajectory", "dynamic_parameters", "load_path", "random_path", "report_trajectory",
]
