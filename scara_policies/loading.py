"""Loading a trained policy from any file it comes in, the one place that does: a policy folder (``policy.json`` +
``policy.safetensors``, no pickle), and — only when the caller trusts the file (``--trust-pickle``) — a
stable-baselines3 ``.zip``, a ``scara-train`` run folder without the safe files, an RL Zoo run folder (its model and
VecNormalize statistics). stable-baselines3 is imported only for the pickles, and only here.
"""

from __future__ import annotations

import importlib
import io
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import scara_baselines
import scara_policies
from scara_gym import files
from scara_policies.policy import from_model
from scara_policies.sidecar import Normalizer, PolicyEnv, is_zoo_run, read_zoo_run, run_env

#: The refusal of a pickle without --trust-pickle (one line; ``{what}`` names the file and says it is a pickle:
#: :func:`pickle_clause`).
PICKLE_REFUSED = ("{what}, which can run any code when loaded; pass --trust-pickle to load it anyway (only a "
                  "file you trust), or give a policy folder with policy.json (python -m scara_training.export "
                  "FOLDER --trust-pickle)")


def pickle_files(path: str | Path) -> list[Path]:
    """The pickles that loading ``path`` (not a policy folder) unpickles: an RL Zoo run's model and VecNormalize
    statistics (its YAML read as data, no pickle), a run folder's model.zip (and the vecnormalize.pkl beside it, if
    there is one), or the file itself."""
    p = Path(path)
    if is_zoo_run(p):
        run = read_zoo_run(p)
        return [run.model, *([run.vecnormalize] if run.vecnormalize is not None else [])]
    if p.is_dir():
        return [p / "model.zip", *([p / VECNORMALIZE_FILE] if (p / VECNORMALIZE_FILE).is_file() else [])]
    return [p]


def pickle_clause(path: str | Path) -> str:
    """Which files of ``path`` are pickles, as a refusal says it: ``it is a pickle (a stable-baselines3 zip)``,
    ``its model.zip is a pickle (…)``, ``its Env.zip and Env/vecnormalize.pkl are pickles (…)``."""
    p = Path(path)
    found = pickle_files(p)
    if found == [p]:
        return "it is a pickle (a stable-baselines3 zip)"
    names = [str(f.relative_to(p.parent if p.is_file() else p)) for f in found]
    if len(names) == 1:
        return f"its {names[0]} is a pickle (a stable-baselines3 zip)"
    return f"its {' and '.join(names)} are pickles (a stable-baselines3 zip, VecNormalize statistics)"


#: The stable-baselines3 algorithms a policy is trained with: name → class name in ``stable_baselines3``.
ALGORITHMS = {"sac": "SAC", "td3": "TD3", "ppo": "PPO"}


def algorithm(name: str) -> type[Any]:
    """The SB3 class of the algorithm ``name`` (a key of :data:`ALGORITHMS`); ValueError naming it otherwise."""
    if name not in ALGORITHMS:
        raise ValueError(f"algo must be one of {', '.join(ALGORITHMS)}, got {name!r}")
    try:
        return getattr(importlib.import_module("stable_baselines3"), ALGORITHMS[name])
    except ImportError as exc:  # pragma: no cover - depends on the installed extras
        raise ValueError("loading an SB3 model needs stable-baselines3: pip install 'scara-gym[train]'") from exc


def load_model(source: str | Path | io.BytesIO, algo: str, env: Any = None) -> Any:
    """The SB3 model ``algo`` of a file or of its bytes, on the CPU (a pickle load: trusted files only)."""
    return algorithm(algo).load(source if isinstance(source, io.BytesIO) else str(source), env=env, device="cpu")


def needs_pickle(path: str | Path) -> bool:
    """Whether loading ``path`` unpickles it: anything but a policy folder in the safe format."""
    return not scara_policies.is_policy_folder(path)


def load_policy(path: str | Path, trust_pickle: bool = False, env: dict[str, Any] | None = None,
                base_kwargs: Callable[[str], dict[str, Any]] | None = None) -> tuple[Any, dict[str, Any]]:
    """(policy, the env kwargs it runs in) of ``path``: a policy folder (``policy.json`` + ``policy.safetensors``)
    read without pickle; with ``trust_pickle`` also an RL Zoo run folder, a scara-train run folder without them, or
    an SB3 ``.zip`` trained in ``env`` ({"env_id", "kwargs"}; default ``Scara-Track-v0`` at 1 ms). A policy whose
    base is a learned baseline has it made with ``base_kwargs(name)`` (its identified model and datasheet:
    ``scara_evals.learned.gains_for``); without ``base_kwargs`` such a policy is refused (ValueError)."""
    p = Path(path)
    if not p.exists():
        raise ValueError(f"policy {str(path)!r} does not exist")
    if scara_policies.is_policy_folder(p):
        policy = scara_policies.load(p)
        return policy, _kwargs(policy, base_kwargs)
    if not trust_pickle:
        raise ValueError(f"policy {p}: " + PICKLE_REFUSED.format(what=pickle_clause(p)))
    if is_zoo_run(p):
        policy = load_zoo_run(p)
    elif p.is_dir():
        return load_sb3_run(p, base_kwargs)
    else:
        policy = from_model(load_sb3_zip(p), PolicyEnv(**(env or {})), name=p.stem)
    return policy, _kwargs(policy, base_kwargs)


def _kwargs(policy: Any, base_kwargs: Callable[[str], dict[str, Any]] | None) -> dict[str, Any]:
    """A loaded policy's env kwargs, its learned base (if any) made with ``base_kwargs``."""
    base = getattr(policy, "base", None)
    if base in scara_baselines.LEARNED and base_kwargs is not None:
        return policy.env_kwargs(**base_kwargs(base))
    return policy.env_kwargs()


def load_zoo_run(folder: Path) -> scara_policies.ResidualPolicy:
    """The policy of an RL Zoo run folder: its model, env and VecNormalize statistics (pickles: trusted only)."""
    run = read_zoo_run(folder)
    normalizer = None if run.vecnormalize is None else load_vecnormalize(run.vecnormalize)
    return from_model(load_sb3_zip(run.model), run.env, normalizer, name=Path(folder).name)


#: the file name of SB3's ``VecNormalize.save`` in an RL Zoo run (``<env>/``) and beside a run folder's model.zip
VECNORMALIZE_FILE = "vecnormalize.pkl"


def load_vecnormalize(path: str | Path) -> Normalizer | None:
    """The observation normaliser of a ``VecNormalize.save`` file (SB3's statistics: ``obs_rms`` mean and var,
    ``epsilon``, ``clip_obs``), None if it did not normalise observations; ValueError if it is not one. A pickle
    load: trusted files only."""
    import pickle

    algorithm("sac")  # a ValueError naming the extra if stable-baselines3 is not installed
    try:
        with open(path, "rb") as f:
            stats = pickle.load(f)  # noqa: S301 - the caller trusts the file (--trust-pickle)
    except Exception as exc:  # noqa: BLE001 - any unreadable file is reported the same way
        raise ValueError(f"{path} is not a readable VecNormalize file ({type(exc).__name__}: {exc})") from None
    if not all(hasattr(stats, k) for k in ("norm_obs", "obs_rms", "epsilon", "clip_obs")):
        raise ValueError(f"{path} holds a {type(stats).__name__}, not SB3's VecNormalize (VecNormalize.save)")
    if not stats.norm_obs:
        return None
    if isinstance(stats.obs_rms, dict):
        raise ValueError(f"{path} normalises a dict observation; scara-gym's observations are arrays")
    return Normalizer(np.asarray(stats.obs_rms.mean, dtype=np.float64), np.asarray(stats.obs_rms.var, dtype=np.float64),
                      float(stats.epsilon), float(stats.clip_obs))


def load_sb3_zip(path: Path):
    """An SB3 model file, by whichever of SAC, TD3, PPO reads it (a pickle load: trusted files only)."""
    algorithm("sac")  # a ValueError naming the extra if stable-baselines3 is not installed
    errors = []
    for name in ALGORITHMS:
        try:
            return load_model(path, name)
        except Exception as exc:  # noqa: BLE001 - try the next algorithm, report all at the end
            errors.append(f"{ALGORITHMS[name]}: {type(exc).__name__}")
    raise ValueError(f"policy file {str(path)!r} is not a readable stable-baselines3 model ({'; '.join(errors)})")


def load_sb3_run(folder: Path, base_kwargs: Callable[[str], dict[str, Any]] | None = None,
                 ) -> tuple[scara_policies.ResidualPolicy, dict[str, Any]]:
    """(policy, env kwargs) of a training run folder's SB3 ``model.zip`` (a pickle load: trusted folders only), with
    the observation normalisation of a ``vecnormalize.pkl`` beside it (if there is one)."""
    folder = Path(folder)
    cfg_path, model_path = folder / "config.json", folder / "model.zip"
    if not cfg_path.is_file() or not model_path.is_file():
        raise ValueError(f"{folder} is not a training run folder (needs config.json and model.zip)")
    try:
        config = files.load_json(cfg_path, str(cfg_path))
        model = load_model(model_path, config["algo"])
    except Exception as exc:  # noqa: BLE001 - any unreadable file is reported the same way
        raise ValueError(f"run folder {folder} cannot be loaded: {type(exc).__name__}: {exc}") from None
    stats = folder / VECNORMALIZE_FILE
    normalizer = load_vecnormalize(stats) if stats.is_file() else None
    policy = from_model(model, run_env(config), normalizer, name=config.get("name", "residual-id"))
    return policy, _kwargs(policy, base_kwargs)
