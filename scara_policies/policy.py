"""A residual policy as data: ``policy.json`` (format, architecture, features, env) + ``policy.safetensors`` (the
actor's weights), loaded into a numpy forward pass. Neither file can run code when it is read: JSON and safetensors
(a JSON header and raw little-endian numbers) hold no objects, unlike the pickles inside a stable-baselines3 zip.

``policy.json``::

    {"format": "scara-gym-policy", "version": 1, "name": "residual-id", "algo": "sac",
     "architecture": {"layers": [35, 64, 64, 4], "activation": "relu", "output": "tanh",
                      "action_low": [-1, -1, -1, -1], "action_high": [1, 1, 1, 1]},
     "features": {"kind": "residual-v1", "control_dt": 0.01, ...},          (scara_policies.features.Features.spec)
     "env": {"inner_controller": "inverse_dynamics", "control_dt": 0.01, "residual_scale": [...], ...},
     "trained": {...}}                                                       (provenance only; not read)

``policy.safetensors`` holds float32 tensors ``layers.{i}.weight`` (out × in) and ``layers.{i}.bias`` of each
layer ``i``. The action is ``output(W_n h_{n−1} + b_n)`` with ``h_i = activation(W_i h_{i−1} + b_i)``, then mapped
to [action_low, action_high]: for ``"tanh"`` (SAC, TD3: the deterministic action) by the affine map SB3's
``unscale_action`` applies, for ``"clip"`` (PPO: the Gaussian's mean) by clipping.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from safetensors import SafetensorError
from safetensors.numpy import load_file

import scara_baselines
import scara_gym
from scara_gym import files
from scara_gym.bounds import BOUNDS as ENV_BOUNDS
from scara_gym.bounds import Bound
from scara_policies.features import CONTROL_DT, FEATURE_BOUNDS, Features, RawObservation, check_number, inside
from scara_policies.sidecar import ENV_IDS, NORMALIZE_BOUNDS, POLICY_KEYS, Normalizer, PolicyEnv

FORMAT, VERSION = "scara-gym-policy", 1
JSON_FILE, WEIGHTS_FILE = "policy.json", "policy.safetensors"
ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {"relu": lambda h: np.maximum(h, 0), "tanh": np.tanh}
OUTPUTS = ("tanh", "clip")
#: env kwargs a policy file may set (the rest of the env is the scenario's)
ENV_KEYS = tuple("inner_controller" if k == "base" else k for k in POLICY_KEYS)
MAX_LAYERS = 16  #: hidden layers of a policy's MLP (and of scara-train's --net)
MAX_LAYER_SIZE = 4096  #: the widest layer of a policy's MLP: its input (≤ 643 features) too
#: The largest |action bound| a policy file may give: the env's actions are in [−1, 1]; beyond this a bound is no
#: action (and ±1e300 is finite in float64 but infinite in the float32 the policy computes in).
MAX_ACTION_BOUND = 1e6
_ACTION = Bound(-MAX_ACTION_BOUND, MAX_ACTION_BOUND, "1", "the env's actions are in [−1, 1]; float32 holds this")
#: every number policy.json gives (field → its bound; docs/reliability.md#bounds, tests/test_bounds_cli.py)
POLICY_BOUNDS: dict[str, Bound] = {
    **FEATURE_BOUNDS,
    "architecture.layers": Bound(1, MAX_LAYER_SIZE, "units", f"a layer's width; 2 to {MAX_LAYERS + 2} layers"),
    "architecture.action_low": _ACTION,
    "architecture.action_high": _ACTION,
    "env.residual_scale": ENV_BOUNDS["residual_scale"],
    **NORMALIZE_BOUNDS,
}


class MLP:
    """The actor's deterministic forward pass in float32 (numpy): features (n,) → action (m,)."""

    def __init__(self, weights: list[np.ndarray], biases: list[np.ndarray], activation: str, output: str,
                 low: np.ndarray, high: np.ndarray) -> None:
        self.weights = [np.ascontiguousarray(w.T, dtype=np.float32) for w in weights]  # x @ Wᵀ, as torch does
        self.biases = [np.asarray(b, dtype=np.float32) for b in biases]
        self.activation, self.output = ACTIVATIONS[activation], output
        self.low, self.high = np.asarray(low, dtype=np.float32), np.asarray(high, dtype=np.float32)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        h = np.asarray(x, dtype=np.float32)
        for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            h = self.activation(h @ w + b)
        a = h @ self.weights[-1] + self.biases[-1]
        if self.output == "tanh":  # SB3's unscale_action of the squashed action
            return self.low + (0.5 * (np.tanh(a) + 1.0) * (self.high - self.low))
        return np.clip(a, self.low, self.high)


class ResidualPolicy:
    """``policy(obs, info) -> action`` on the residual env's base observation: the features (with their episode
    state, reset when ``info["t"]`` does not advance) fed to ``actor``; :meth:`env_kwargs` is the env to run it in."""

    model: Any  #: the SB3 model of a policy made by :func:`from_model` (no such attribute otherwise)

    def __init__(self, actor: Callable[[np.ndarray], np.ndarray], features: Features | RawObservation | None = None,
                 env: dict[str, Any] | None = None, name: str = "residual-id",
                 normalizer: Normalizer | None = None) -> None:
        self.actor = actor
        self.features = features if features is not None else Features()
        self.env = dict(env) if env is not None else residual_env(self.features.control_dt)
        self.normalizer = normalizer  #: the observation normalisation the actor was trained with (VecNormalize)
        self.__name__ = name
        self._last_t: float | None = None

    def reset(self) -> None:
        """Forget the episode: the next call starts a new one."""
        self._last_t = None
        self.features.reset()

    def __call__(self, obs: np.ndarray, info: dict) -> np.ndarray:
        t = info["t"]
        new_episode = self._last_t is None or t <= self._last_t
        if new_episode:
            self.features.reset()
        self._last_t = t
        features = self.features(obs, step=not new_episode)
        return self.actor(features if self.normalizer is None else self.normalizer(features))

    def env_kwargs(self, **base_kwargs: Any) -> dict[str, Any]:
        """``Scara-Track-v0`` kwargs of the env the policy was trained in (a fresh inner controller each call, made
        with ``base_kwargs``: a learned base's ``identified=``, ``datasheet=``)."""
        return make_env_kwargs(self.env, **base_kwargs)

    @property
    def base(self) -> str | None:
        """The name of the controller the residual is added to (None: the policy's action is the torque)."""
        return self.env.get("inner_controller")


def predict_actor(model) -> Callable[[np.ndarray], np.ndarray]:
    """features → the deterministic action of a model with SB3's ``predict`` (imports nothing of SB3)."""
    return lambda feats: model.predict(feats, deterministic=True)[0]


def from_model(model, env: PolicyEnv, normalizer: Normalizer | None = None, name: str = "policy") -> ResidualPolicy:
    """``policy(obs, info)`` of an SB3-like model (``predict``, ``observation_space``) trained in ``env``; ValueError
    if the model's observation size is not the env's, naming the env that would fit."""
    features = env.features()
    shape = tuple(getattr(getattr(model, "observation_space", None), "shape", None) or ())
    if shape != (features.size,):
        sizes = {PolicyEnv(i).features().size: i for i in reversed(ENV_IDS)}
        fit = sizes.get(shape[0]) if len(shape) == 1 else None
        hint = f"--env-id {fit}" if fit and fit != env.env_id else "the env id and kwargs it was trained with"
        raise ValueError(f"the model {name} observes {shape} but {env.env_id} gives ({features.size},): pass "
                         f"{hint} (--env-id / --env-kwargs)")
    check_normalizer(normalizer, features.size, env.env_id)
    policy = ResidualPolicy(predict_actor(model), features, env.spec(), name=name, normalizer=normalizer)
    policy.model = model
    return policy


def check_normalizer(normalizer: Normalizer | None, size: int, env_id: str) -> None:
    """ValueError unless ``normalizer`` (if any) normalises observations of ``size`` (those of ``env_id``)."""
    if normalizer is not None and normalizer.mean.shape != (size,):
        raise ValueError(f"the VecNormalize statistics are of observations {normalizer.mean.shape}, {env_id} gives "
                         f"({size},): they are not this policy's")


def residual_env(control_dt: float = CONTROL_DT, **more: Any) -> dict[str, Any]:
    """The residual env as JSON data (a policy file's ``env``): the base controller by name, the policy period, ρ
    and the reward settings, the residual task's defaults for what ``more`` does not set."""
    return PolicyEnv(scara_gym.RESIDUAL_ENV_ID, {"control_dt": control_dt, **more}).spec()


def make_env_kwargs(env: dict[str, Any], **base_kwargs: Any) -> dict[str, Any]:
    """The ``Scara-Track-v0`` kwargs of a policy's env data (:func:`residual_env`, or a plain track env's), with the
    inner controller built by name (with ``base_kwargs``)."""
    kw = dict(env)
    if "inner_controller" in env:
        base = env["inner_controller"]
        if base in scara_baselines.LEARNED and not base_kwargs:  # never silently on the nominal model
            raise ValueError(f"the policy's base {base} learns on the robot: make it with its identified= model and "
                             "datasheet= (as scara-eval does: scara_evals.learned.policy_loader)")
        kw["inner_controller"] = scara_baselines.make(base, **base_kwargs)
        kw["residual_scale"] = tuple(env["residual_scale"])
    return kw


def load(folder: str | Path) -> ResidualPolicy:
    """The policy of a folder with ``policy.json`` and ``policy.safetensors``, as a numpy forward pass.

    Reads JSON and safetensors only (no pickle, no torch); ValueError naming the file and the field that is wrong.
    """
    folder = Path(folder)
    meta_path, weights_path = folder / JSON_FILE, folder / WEIGHTS_FILE
    for path in (meta_path, weights_path):
        if not path.is_file():
            raise ValueError(f"{folder} is not a policy folder: it has no {path.name}")
    meta = files.load_json(meta_path, str(meta_path))
    files.safetensors_header(weights_path, str(weights_path))  # (its tensors' sizes, before any is read)
    try:
        tensors = load_file(weights_path)
    except (OSError, SafetensorError, ValueError, TypeError) as exc:
        raise ValueError(f"{weights_path} is not a readable safetensors file ({exc})") from None
    try:
        return from_data(meta, tensors)
    except ValueError as exc:
        raise ValueError(f"{meta_path}: {exc}") from None


def from_data(meta: Any, tensors: dict[str, np.ndarray]) -> ResidualPolicy:
    """The policy of a parsed ``policy.json`` and its tensors; ValueError naming what does not fit."""
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ValueError(f"format must be {FORMAT!r}")
    if meta.get("version") != VERSION:
        raise ValueError(f"version {meta.get('version')!r} is not one this scara-gym reads ({VERSION})")
    features = Features.from_spec(meta.get("features"))
    mlp = _mlp(meta.get("architecture"), tensors, features.size)
    env = _env(meta.get("env"), features)
    normalizer = None if meta.get("normalize") is None else Normalizer.from_spec(meta["normalize"], features.size)
    name = meta.get("name", "policy")
    return ResidualPolicy(mlp, features, env, name=str(name), normalizer=normalizer)


def _mlp(arch: Any, tensors: dict[str, np.ndarray], n_in: int) -> MLP:
    """The MLP of the ``architecture`` entry, its tensors checked against it."""
    if not isinstance(arch, dict):
        raise ValueError("architecture must be an object")
    layers = arch.get("layers")
    sizes = POLICY_BOUNDS["architecture.layers"]
    if not isinstance(layers, list) or not 2 <= len(layers) <= MAX_LAYERS + 2 or not all(
            isinstance(n, int) and inside(n, sizes) for n in layers):
        raise ValueError(f"architecture.layers must be a list of 2 to {MAX_LAYERS + 2} sizes in {sizes.text()}, "
                         f"got {layers!r}")
    if layers[0] != n_in or layers[-1] != 4:
        raise ValueError(f"architecture.layers must run from the {n_in} features to the 4 actions, got {layers}")
    if arch.get("activation") not in ACTIVATIONS:
        raise ValueError(f"architecture.activation must be one of {', '.join(ACTIVATIONS)}, "
                         f"got {arch.get('activation')!r}")
    if arch.get("output") not in OUTPUTS:
        raise ValueError(f"architecture.output must be one of {', '.join(OUTPUTS)}, got {arch.get('output')!r}")
    low, high = _bounds(arch.get("action_low"), arch.get("action_high"))
    expected: dict[str, tuple[int, ...]] = {}
    for i, (n_from, n_to) in enumerate(zip(layers[:-1], layers[1:], strict=True)):
        expected[f"layers.{i}.weight"], expected[f"layers.{i}.bias"] = (n_to, n_from), (n_to,)
    if sorted(tensors) != sorted(expected):
        raise ValueError(f"{WEIGHTS_FILE} must hold exactly {', '.join(expected)}; it holds {', '.join(tensors)}")
    for key, shape in expected.items():
        t = tensors[key]
        if t.shape != shape or t.dtype != np.float32 or not np.isfinite(t).all():
            raise ValueError(f"{WEIGHTS_FILE}: {key} must be finite float32 of shape {shape}, got {t.dtype} "
                             f"{t.shape}")
    n = len(layers) - 1
    return MLP([tensors[f"layers.{i}.weight"] for i in range(n)], [tensors[f"layers.{i}.bias"] for i in range(n)],
               arch["activation"], arch["output"], low, high)


def _bounds(low: Any, high: Any) -> tuple[np.ndarray, np.ndarray]:
    """The action bounds: four numbers each (no bool or string), low < high, within :data:`MAX_ACTION_BOUND`."""
    ok = all(isinstance(v, list | tuple) and len(v) == 4 and all(inside(x, _ACTION) for x in v) for v in (low, high))
    lo, hi = (np.array(low, dtype=np.float64), np.array(high, dtype=np.float64)) if ok else (np.zeros(0), np.zeros(0))
    if not ok or not (lo < hi).all():
        raise ValueError(f"architecture.action_low/action_high must be four finite numbers each with low < high, "
                         f"within ±{MAX_ACTION_BOUND:g} {_ACTION.text()}, got {low!r}, {high!r}")
    return lo.astype(np.float32), hi.astype(np.float32)


def _env(env: Any, features: Features | RawObservation) -> dict[str, Any]:
    """The ``env`` entry, checked: known keys, the features' control period, a registered base controller and ρ
    for residual features (none of them for the raw observation)."""
    if not isinstance(env, dict):
        raise ValueError("env must be an object")
    unknown = sorted(set(env) - set(ENV_KEYS))
    if unknown:
        raise ValueError(f"env: unknown keys {', '.join(unknown)} (known: {', '.join(ENV_KEYS)})")
    control_dt = features.control_dt
    if env.get("control_dt") != control_dt:
        raise ValueError(f"env.control_dt ({env.get('control_dt')!r}) must equal features.control_dt ({control_dt})")
    if isinstance(features, RawObservation):
        if "inner_controller" in env or "residual_scale" in env:
            raise ValueError("env.inner_controller and env.residual_scale belong to residual features, not to "
                             "features.kind 'observation-v1'")
        return env
    if env.get("inner_controller") not in scara_baselines.known():
        raise ValueError(f"env.inner_controller must be one of {', '.join(scara_baselines.known())}, "
                         f"got {env.get('inner_controller')!r}")
    rho = env.get("residual_scale")
    if not isinstance(rho, list) or len(rho) != 4:
        raise ValueError(f"env.residual_scale must be a list of four numbers, got {rho!r}")
    for v in rho:
        check_number(v, "env.residual_scale", POLICY_BOUNDS)
    return env
