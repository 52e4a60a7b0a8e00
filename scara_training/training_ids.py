"""``Scara-ResidualDriveTrain-v0``: the task the method on the real drives trains on (``make train``), as one id.

:func:`make_drive_training` builds the training env ``scara-train --config`` :data:`DRIVE_CONFIG` builds (its base
on the model identified on the drive preset, the drive range's draws, its history, residual scale and delays) in
the same pool of paths and payloads (:class:`scara_policies.residual_env.PathPool`): the config file is the one
source of its settings. Making it identifies the preset's drive once per process (~25 s here,
:func:`scara_evals.learned.identified_on`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym

from scara_policies.residual_env import make_training
from scara_training import config as settings
from scara_training.config import TrainConfig
from scara_training.train import train_env_overrides

#: the method on the real drives' settings (`make train`, docs/training.md#on-the-real-drives)
DRIVE_CONFIG = Path(__file__).parent / "configs" / "residual_drive.toml"


def drive_config() -> TrainConfig:
    """The settings of :data:`DRIVE_CONFIG` over TrainConfig's defaults."""
    return settings.layered(settings.read_file(str(DRIVE_CONFIG)), {}, source=str(DRIVE_CONFIG))


def drive_training_kwargs(config: TrainConfig | None = None, identify: bool = True) -> dict[str, Any]:
    """The :func:`~scara_policies.residual_env.make_training` kwargs of ``config``'s training env (default:
    :func:`drive_config`): every setting scara-train gives its env, the ones the training id would otherwise take
    from the adaptive method (base, history, torque delay) included; without ``identify``, no ``base_kwargs``."""
    config = config or drive_config()
    return {**train_env_overrides(config, identify), "base": config.base, "history": config.history,
            "torque_delay": config.train_torque_delay, "n_paths": config.n_train_paths,
            "path_seed": config.train_path_seed, "payload_range": config.payload_range,
            "zero_payload_fraction": config.zero_payload_fraction}


def make_drive_training(**kwargs: Any) -> gym.Env:
    """``Scara-ResidualDriveTrain-v0``: :func:`make_training` with :func:`drive_training_kwargs`, ``kwargs`` over
    them (given ``base_kwargs``, the drive is not identified)."""
    return make_training(**{**drive_training_kwargs(identify="base_kwargs" not in kwargs), **kwargs})
