"""What a policy needs beside its weights to be evaluated: the env it acts in (id and kwargs, hence its control
period and observation) and its observation normalisation.

Sources, each read without running code: a policy folder's ``policy.json`` (:mod:`scara_policies.policy`), an RL Zoo
run folder's ``<env>/args.yml`` + ``config.yml`` (YAML read with a loader that builds mappings, lists and scalars
only — RL Zoo writes OrderedDicts as python tags, which this loader reads as plain mappings), or the
``--env-id`` / ``--env-kwargs`` of ``scara-eval``. RL Zoo's ``vecnormalize.pkl`` is a pickle: its statistics are read
only by a caller that trusts the folder.

Of the training env's kwargs only those that shape the policy's task are kept (:data:`POLICY_KEYS`: the base
controller, period, ρ, reward settings); paths, payloads, windows and noise are the evaluation scenario's.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import scara_baselines
import scara_gym
from scara_gym import files
from scara_gym.bounds import Bound
from scara_gym.env import substeps
from scara_gym.mjcf import PHYSICS_DT
from scara_policies.features import Features, RawObservation, check_history, check_number, finite_number
from scara_policies.residual_env import BASE_CONTROLLER, NO_BASE, TASK_DEFAULTS

ENV_IDS = (scara_gym.ENV_ID, scara_gym.RESIDUAL_ENV_ID)
#: kwargs of the training env that a policy's task keeps in evaluation (``history`` shapes the features only: a
#: policy file records it in its features, not in its env)
POLICY_KEYS = ("base", "control_dt", "residual_scale", "position_scale", "orientation_scale", "reward_weights",
               "history")


MAX_MOMENT = 1e15  #: the largest |mean| or variance a normaliser may give a feature (a 1000 m error is 1e6 mm)
MAX_NORMALIZE_CLIP = 1e6  #: the largest clip of the normalised features (SB3's default: 10)
#: policy.json's numbers of ``normalize`` (field → its bound; docs/reliability.md#bounds)
NORMALIZE_BOUNDS: dict[str, Bound] = {
    "normalize.mean": Bound(-MAX_MOMENT, MAX_MOMENT, "feature", "a feature's running mean"),
    "normalize.var": Bound(0.0, MAX_MOMENT, "feature²", "a feature's running variance"),
    "normalize.epsilon": Bound(0.0, 1.0, "feature²", "added to the variance (SB3's 1e-8)", low_open=True),
    "normalize.clip": Bound(0.0, MAX_NORMALIZE_CLIP, "1", "the normalised features' clip (SB3's 10)",
                            low_open=True),
}


@dataclass(frozen=True)
class Normalizer:
    """SB3's ``VecNormalize`` of observations: clip((o − mean) / √(var + ε), −clip, clip)."""

    mean: np.ndarray
    var: np.ndarray
    epsilon: float = 1e-8
    clip: float = 10.0

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip, self.clip).astype(np.float32)

    def spec(self) -> dict[str, Any]:
        """As JSON data (a policy file's ``normalize`` entry)."""
        return {"mean": self.mean.tolist(), "var": self.var.tolist(), "epsilon": self.epsilon, "clip": self.clip}

    @classmethod
    def from_spec(cls, spec: Any, size: int) -> Normalizer:
        """The normaliser of :meth:`spec` data for observations of ``size``; ValueError naming the field."""
        if not isinstance(spec, dict):
            raise ValueError("normalize must be an object with mean, var, epsilon, clip")
        mean: Any
        var: Any
        mean, var = (spec.get(k) for k in ("mean", "var"))
        for key, values in (("mean", mean), ("var", var)):
            if not isinstance(values, list) or len(values) != size:
                raise ValueError(f"normalize.mean and normalize.var must be lists of {size} finite numbers")
            for x in values:
                check_number(x, f"normalize.{key}", NORMALIZE_BOUNDS)
        eps = check_number(spec.get("epsilon"), "normalize.epsilon", NORMALIZE_BOUNDS)
        clip = check_number(spec.get("clip"), "normalize.clip", NORMALIZE_BOUNDS)
        return cls(np.array(mean, dtype=np.float64), np.array(var, dtype=np.float64), float(eps), float(clip))


@dataclass(frozen=True)
class PolicyEnv:
    """The env a policy acts in: a scara-gym id and the kwargs of its task."""

    env_id: str = scara_gym.ENV_ID
    kwargs: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        if self.env_id not in ENV_IDS:
            raise ValueError(f"env id must be one of {', '.join(ENV_IDS)}, got {self.env_id!r}")
        kwargs = self.kwargs or {}
        if not isinstance(kwargs, dict):
            raise ValueError(f"env kwargs must be a mapping, got {type(kwargs).__name__}")
        for key in ("base", "history"):
            if key in kwargs and self.env_id != scara_gym.RESIDUAL_ENV_ID:
                raise ValueError(f"{key} is a {scara_gym.RESIDUAL_ENV_ID} kwarg, not one of {self.env_id}")
        check_history(kwargs.get("history", 0))
        _check_task(self.spec())

    def strict(self) -> PolicyEnv:
        """Itself, or ValueError if its kwargs hold a key that is not its task's (what --env-kwargs must not)."""
        unknown = sorted(set(self.kwargs or {}) - set(POLICY_KEYS))
        if unknown:
            raise ValueError(f"--env-kwargs: {', '.join(unknown)} not a policy's task setting (known: "
                             f"{', '.join(POLICY_KEYS)}; paths, payloads, windows and noise are the scenario's)")
        return self

    @property
    def residual(self) -> bool:
        return self.env_id == scara_gym.RESIDUAL_ENV_ID

    def features(self) -> Features | RawObservation:
        """What the policy observes: the residual features, or the track env's observation as it is."""
        dt = float(self.spec()["control_dt"])
        return Features(dt, history=(self.kwargs or {}).get("history", 0)) if self.residual else RawObservation(dt)

    def spec(self) -> dict[str, Any]:
        """A policy file's ``env`` entry: the task's kwargs (:data:`POLICY_KEYS`), the base as ``inner_controller``."""
        kwargs = {k: v for k, v in (self.kwargs or {}).items() if k in POLICY_KEYS and k != "history"}
        if not self.residual:
            return {"control_dt": PHYSICS_DT, **kwargs}
        spec = {**TASK_DEFAULTS, "base": BASE_CONTROLLER, **kwargs}
        rho = spec["residual_scale"]
        spec["residual_scale"] = [float(rho)] * 4 if _positive(rho) else list(rho) if isinstance(rho, tuple) else rho
        spec["inner_controller"] = spec.pop("base")
        return spec


def run_env(config: dict[str, Any]) -> PolicyEnv:
    """The env a ``scara-train`` run trained in, from its config (``config.json``): its base (the residual env's, or
    ``none``: the track env with the residual task's reward), period and reward scale."""
    kwargs = {k: config.get(k, TASK_DEFAULTS[k]) for k in ("control_dt", "position_scale")}
    base = config.get("base", BASE_CONTROLLER)
    if base == NO_BASE:
        reward = {k: TASK_DEFAULTS[k] for k in ("orientation_scale", "reward_weights")}
        return PolicyEnv(scara_gym.ENV_ID, {**reward, **kwargs})
    history = {"history": config["history"]} if config.get("history") else {}
    rho = {"residual_scale": tuple(config["residual_scale"])} if "residual_scale" in config else {}
    return PolicyEnv(scara_gym.RESIDUAL_ENV_ID, {"base": base, **kwargs, **rho, **history})


def _check_task(spec: dict[str, Any]) -> None:
    """ValueError naming the first bad setting of a policy's task: a registered base (never an import path: a
    file must not make this import code), a period of whole physics steps, ρ of four positive numbers."""
    if "inner_controller" in spec and spec["inner_controller"] not in scara_baselines.known():
        raise ValueError(f"base must be one of {', '.join(scara_baselines.known())}, got {spec['inner_controller']!r}")
    if not _positive(spec.get("control_dt")):
        raise ValueError(f"control_dt must be a positive number, got {spec.get('control_dt')!r}")
    substeps(spec["control_dt"])
    rho = spec.get("residual_scale", [1.0] * 4)
    if not isinstance(rho, list) or len(rho) != 4 or not all(_positive(v) for v in rho):
        raise ValueError(f"residual_scale must be one positive number or four, got {rho!r}")


def _positive(value: Any) -> bool:
    return finite_number(value) and value > 0


def parse_env_kwargs(text: str) -> dict[str, Any]:
    """``--env-kwargs``: a JSON object; ValueError otherwise."""
    try:
        kwargs = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"--env-kwargs must be a JSON object, e.g. '{{\"control_dt\": 0.01}}' ({exc})") from None
    if not isinstance(kwargs, dict):
        raise ValueError(f"--env-kwargs must be a JSON object, got {type(kwargs).__name__}")
    return kwargs


@dataclass(frozen=True)
class ZooRun:
    """An RL Zoo run folder: its model, env and (if it normalised observations) the statistics' pickle."""

    model: Path
    env: PolicyEnv
    vecnormalize: Path | None


def is_zoo_run(path: str | Path) -> bool:
    """Whether ``path`` is an RL Zoo run folder (``<env>/args.yml`` beside ``<env>.zip``), or a model file in one."""
    folder = Path(path).parent if Path(path).is_file() else Path(path)
    return folder.is_dir() and any((sub / "args.yml").is_file() for sub in folder.iterdir() if sub.is_dir())


def read_zoo_run(path: str | Path) -> ZooRun:
    """The model, env and normalisation file of an RL Zoo run (no pickle is read); ValueError if it is not one.
    ``path``: the run folder (its final model ``<env>.zip``, as ``rl_zoo3.enjoy`` loads by default) or a model file
    in it (``best_model.zip``, a checkpoint)."""
    path = Path(path)
    folder = path.parent if path.is_file() else path
    params = [sub for sub in sorted(folder.iterdir()) if (sub / "args.yml").is_file()]
    if len(params) != 1:
        raise ValueError(f"{folder} is not an RL Zoo run folder (one <env>/args.yml)")
    args, config = (_safe_yaml(params[0] / name) for name in ("args.yml", "config.yml"))
    kwargs = [k for k in (config.get("env_kwargs"), args.get("env_kwargs")) if k is not None]
    if not all(isinstance(k, dict) for k in kwargs):
        raise ValueError(f"{params[0]}: env_kwargs must be a mapping")
    model = path if path.is_file() else folder / f"{params[0].name}.zip"
    if not model.is_file():
        raise ValueError(f"{folder} holds no final model {model.name} (pass a model file in it, e.g. best_model.zip)")
    vecnormalize = params[0] / "vecnormalize.pkl" if config.get("normalize") else None
    if vecnormalize is not None and not vecnormalize.is_file():
        raise ValueError(f"{folder}: its config.yml says normalize but {vecnormalize} is missing")
    # args.yml's env: the env id rl_zoo3 writes there
    env = PolicyEnv(args.get("env"), {k: v for d in kwargs for k, v in d.items()})  # type: ignore[arg-type]
    return ZooRun(model, env, vecnormalize)


def _safe_yaml(path: Path) -> dict[str, Any]:
    """A YAML mapping read with the safe loader plus RL Zoo's OrderedDict and tuple tags (as dict and list)."""
    try:
        import yaml  # noqa: F401  (files.strict_yaml_loader imports it: say which extra it needs first)
    except ImportError:  # pragma: no cover - depends on the installed extras
        raise ValueError("reading an RL Zoo run needs PyYAML: pip install 'scara-gym[train]'") from None

    Loader = files.strict_yaml_loader()  # a SafeLoader without aliases or duplicate keys
    Loader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered_dict)
    Loader.add_constructor("tag:yaml.org,2002:python/tuple", _sequence)
    data = files.parse_yaml(files.read_text(path, str(path)), str(path), Loader)
    if not isinstance(data, dict):
        raise ValueError(f"{path} is not a YAML mapping")
    return data


def _sequence(loader, node) -> list:
    """A YAML sequence node as a list (ValueError for any other node)."""
    import yaml

    if not isinstance(node, yaml.SequenceNode):
        raise ValueError(f"expected a sequence at line {node.start_mark.line + 1}")
    return loader.construct_sequence(node, deep=True)


def _ordered_dict(loader, node) -> dict:
    """RL Zoo's ``!!python/object/apply:collections.OrderedDict [[[key, value], ...]]`` as a dict."""
    (pairs,) = _sequence(loader, node) or [None]
    if not isinstance(pairs, list) or not all(isinstance(p, list) and len(p) == 2 for p in pairs):
        raise ValueError(f"an OrderedDict must be a list of [key, value] pairs (line {node.start_mark.line + 1})")
    return dict(pairs)
