"""Trained policies as data, and their loader: ``scara_policies.load(folder)`` reads a folder's ``policy.json`` and
``policy.safetensors`` (no pickle, no torch) into a numpy ``policy(obs, info) -> action`` with its own features and
the env it was trained in (``policy.env_kwargs()``). The shipped policies are data folders beside this file.

Imports numpy, safetensors, scara_gym and baselines (the inner controller a residual policy runs on); never torch,
stable-baselines3 or training: evaluating a shipped policy needs the core install only.
"""

from __future__ import annotations

from pathlib import Path

from scara_policies.features import CONTROL_DT, N_FEATURES, Features
from scara_policies.policy import (
    JSON_FILE,
    MLP,
    WEIGHTS_FILE,
    ResidualPolicy,
    load,
    predict_actor,
    residual_env,
)
from scara_policies.residual_env import RESIDUAL_SCALE

HERE = Path(__file__).resolve().parent
#: The policies shipped with the package: name → folder (residual-adaptive: seed 0 of the shipped method).
SHIPPED: dict[str, Path] = {name: HERE / name for name in ("residual-id", "residual-adaptive", "scratch-sac")}
#: The five training seeds of the shipped method (``make train`` and ``make train-seeds``), seed 0 first.
SEEDS: tuple[Path, ...] = (HERE / "residual-adaptive",
                           *(HERE / "residual-adaptive-seeds" / f"seed-{k}" for k in range(1, 5)))
#: The five training seeds of the method on the real drives (``make train-drive``), seed 0 first.
DRIVE_SEEDS: tuple[Path, ...] = tuple(HERE / "residual-drive-seeds" / f"seed-{k}" for k in range(5))
#: The ablation's runs (``make train-ablation``): name → folder.
ABLATION: dict[str, Path] = {name: HERE / "ablation" / name for name in
                             ("residual-adaptive-h0", "residual-id-h4", "residual-cti-h4")}


def is_policy_folder(path: str | Path) -> bool:
    """Whether ``path`` is a folder with a policy file in the safe format (``policy.json``)."""
    return (Path(path) / JSON_FILE).is_file()


def shipped() -> dict[str, Path]:
    """The shipped policies whose safe files are present."""
    return {name: p for name, p in SHIPPED.items() if is_policy_folder(p)}


__all__ = ["ABLATION", "CONTROL_DT", "DRIVE_SEEDS", "JSON_FILE", "MLP", "N_FEATURES", "RESIDUAL_SCALE", "SEEDS",
           "SHIPPED", "WEIGHTS_FILE", "Features", "ResidualPolicy", "is_policy_folder", "load", "predict_actor",
           "residual_env", "shipped"]
