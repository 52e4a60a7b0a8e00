"""Write a trained SB3 model as a policy folder's safe files (``policy.json`` + ``policy.safetensors``), which
``scara_policies.load`` reads without pickle or torch (the format: :mod:`scara_policies.policy`).

Run: ``python -m scara_training.export FOLDER`` reads ``FOLDER/model.zip`` and ``FOLDER/config.json`` (a run folder or
``scara_policies/residual-id``), or an RL Zoo run folder (its model, ``<env>/args.yml``, ``config.yml`` and
``vecnormalize.pkl``: the env and the observation normalisation go into ``policy.json``), and writes the two files
beside them. It loads the zip — a pickle that can run code — only with ``--trust-pickle`` (``trust_pickle=True``):
give it on models you trust (your own runs, the shipped one).

A model trained under SB3's ``VecNormalize``: ``--vecnormalize FILE`` (what ``VecNormalize.save`` wrote; a
``vecnormalize.pkl`` beside ``model.zip`` is taken without it) folds its observation statistics (``obs_rms`` mean and
var, ``epsilon``, ``clip_obs``) into ``policy.json``'s ``normalize``, so that the policy folder sees the observations
SB3 fed the model. ``FOLDER`` can also be an SB3 ``.zip`` of one's own, with the env it was trained in
(``--env-id``, ``--env-kwargs``, as ``scara-eval`` takes them): the two files go beside it.

``python -m scara_training.export --onnx FOLDER`` writes ``FOLDER/policy.onnx``, the actor (with the observation
normalisation) as an ONNX graph, from ``policy.json`` and ``policy.safetensors`` only (no pickle, no torch; the
``onnx`` extra): :mod:`scara_policies.onnx_export`.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from scara_evals.output import atomic_write_bytes, atomic_write_text
from scara_gym import files
from scara_policies.loading import (
    ALGORITHMS,
    VECNORMALIZE_FILE,
    load_model,
    load_sb3_zip,
    load_vecnormalize,
    load_zoo_run,
    pickle_clause,
)
from scara_policies.policy import FORMAT, JSON_FILE, VERSION, WEIGHTS_FILE, check_normalizer
from scara_policies.sidecar import ENV_IDS, Normalizer, PolicyEnv, is_zoo_run, parse_env_kwargs, read_zoo_run, run_env

#: torch activation class name → the policy file's name for it
ACTIVATIONS = {"ReLU": "relu", "Tanh": "tanh"}
#: config.json keys recorded as the policy's provenance
PROVENANCE = ("algo", "steps", "seed", "net", "position_scale", "init", "learning_rate", "gamma", "batch_size")


def actor_layers(model) -> tuple[list, str, str]:
    """(the actor's Linear layers in order, their activation, the output squashing) of an SB3 SAC, TD3 or PPO
    MLP policy; ValueError for anything else (gSDE, another extractor, mixed activations)."""
    import torch

    policy = model.policy
    actor = getattr(policy, "actor", policy)
    extractor = getattr(actor, "features_extractor", None) or getattr(policy, "pi_features_extractor", None)
    if type(extractor).__name__ != "FlattenExtractor":
        raise ValueError(f"only a flat MLP policy can be exported, not {type(policy).__name__} with "
                         f"{type(extractor).__name__}")
    if getattr(policy, "use_sde", False) or getattr(actor, "use_sde", False):
        raise ValueError("a policy with gSDE cannot be exported (its deterministic action is not tanh of a mean)")
    if hasattr(actor, "latent_pi"):  # SAC: tanh of the mean
        modules, output = [*actor.latent_pi, actor.mu], "tanh"
    elif isinstance(getattr(actor, "mu", None), torch.nn.Sequential):  # TD3: an MLP ending in tanh
        modules, output = list(actor.mu), "tanh"
        if not isinstance(modules[-1], torch.nn.Tanh):
            raise ValueError("a TD3 actor must end in Tanh")
        modules = modules[:-1]
    elif hasattr(policy, "mlp_extractor") and hasattr(policy, "action_net"):  # PPO: the mean, clipped
        modules, output = [*policy.mlp_extractor.policy_net, policy.action_net], "clip"
    else:
        raise ValueError(f"cannot find the actor of {type(policy).__name__}")
    linears = [m for m in modules if isinstance(m, torch.nn.Linear)]
    acts = {type(m).__name__ for m in modules if not isinstance(m, torch.nn.Linear)}
    if len(acts) > 1 or not acts <= set(ACTIVATIONS) or len(modules) != 2 * len(linears) - 1:
        raise ValueError(f"the actor must alternate Linear layers and one activation ({', '.join(ACTIVATIONS)}); "
                         f"it has {', '.join(type(m).__name__ for m in modules)}")
    return linears, ACTIVATIONS[acts.pop()] if acts else "relu", output


def policy_files(model, config: dict[str, Any], name: str, env: PolicyEnv | None = None,
                 normalizer: Normalizer | None = None) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(policy.json data, the float32 tensors) of an SB3 model trained with ``config`` (a run's config.json; its
    provenance) in ``env`` (default: the one ``config`` names) with ``normalizer``."""
    linears, activation, output = actor_layers(model)
    space = model.action_space
    env = env or run_env(config)
    features = env.features()
    tensors: dict[str, np.ndarray] = {}
    for i, layer in enumerate(linears):
        tensors[f"layers.{i}.weight"] = layer.weight.detach().cpu().numpy().astype(np.float32)
        tensors[f"layers.{i}.bias"] = layer.bias.detach().cpu().numpy().astype(np.float32)
    sizes = [linears[0].in_features] + [layer.out_features for layer in linears]
    if sizes[0] != features.size:
        raise ValueError(f"the model takes {sizes[0]} inputs, the features of {env.env_id} are {features.size}")
    check_normalizer(normalizer, features.size, env.env_id)
    meta = {
        "format": FORMAT, "version": VERSION, "name": name, "algo": config.get("algo", type(model).__name__.lower()),
        "architecture": {"layers": sizes, "activation": activation, "output": output,
                         "action_low": space.low.tolist(), "action_high": space.high.tolist()},
        "features": features.spec(),
        "env": env.spec(),
        "trained": {k: config[k] for k in PROVENANCE if k in config},
    }
    if normalizer is not None:
        meta["normalize"] = normalizer.spec()
    return meta, tensors


def export(model, config: dict[str, Any], folder: str | Path, name: str | None = None,
           source: Path | None = None, env: PolicyEnv | None = None, normalizer: Normalizer | None = None) -> Path:
    """Write ``policy.json`` and ``policy.safetensors`` of ``model`` into ``folder`` (each atomically: the weights
    first, so that a ``policy.json`` never names weights that are not there); the folder.

    ``source``: the model file, whose SHA-256 is recorded as provenance.
    """
    from safetensors.numpy import save

    folder = Path(folder)
    meta, tensors = policy_files(model, config, name or folder.name, env, normalizer)
    if source is not None:
        meta["trained"]["source"] = {"file": source.name, "sha256": hashlib.sha256(source.read_bytes()).hexdigest()}
    atomic_write_bytes(folder / WEIGHTS_FILE, save(tensors))
    atomic_write_text(folder / JSON_FILE, json.dumps(meta, indent=1))
    return folder


def export_folder(folder: str | Path, trust_pickle: bool = False, vecnormalize: str | Path | None = None,
                  env: PolicyEnv | None = None) -> Path:
    """Export ``folder/model.zip`` trained with ``folder/config.json`` beside them, or the SB3 zip ``folder`` trained
    in ``env`` (into its folder), with the observation statistics of the ``VecNormalize.save`` file
    ``vecnormalize`` (default: ``vecnormalize.pkl`` beside the model, if there is one). Loads the zip and the
    statistics, pickles, so only with ``trust_pickle``; ValueError otherwise, before anything is read."""
    folder = Path(folder)
    if not trust_pickle:
        raise ValueError(f"{folder}: {pickle_clause(folder)}, which can run any code when loaded: pass "
                         "--trust-pickle to export it (only a model you trust: your own run, the shipped one)")
    if vecnormalize is not None and not Path(vecnormalize).is_file():
        raise ValueError(f"--vecnormalize {vecnormalize}: no such file")
    if folder.is_file() and not is_zoo_run(folder):
        return export_zip(folder, env, vecnormalize)
    if env is not None:
        raise ValueError(f"--env-id / --env-kwargs are for an SB3 .zip; {folder} records its env")
    if is_zoo_run(folder):
        if vecnormalize is not None:
            raise ValueError(f"{folder} is an RL Zoo run: its statistics are its own <env>/{VECNORMALIZE_FILE}, "
                             "drop --vecnormalize")
        return export_zoo_run(folder)
    model_path, config_path = folder / "model.zip", folder / "config.json"
    missing = [p.name for p in (model_path, config_path) if not p.is_file()]
    if missing:
        raise ValueError(f"{folder} has no {' or '.join(missing)} (python -m scara_training.export needs both)")
    config = files.load_json(config_path, str(config_path))
    if not isinstance(config, dict) or config.get("algo") not in ALGORITHMS:
        raise ValueError(f"{config_path} names no algo ({', '.join(ALGORITHMS)})")
    normalizer = _normalizer(vecnormalize, folder)
    return export(load_model(model_path, config["algo"]), config, folder, source=model_path, normalizer=normalizer)


def export_zip(path: Path, env: PolicyEnv | None, vecnormalize: str | Path | None = None) -> Path:
    """Export the SB3 zip ``path`` trained in ``env`` (with the statistics of ``vecnormalize``, default a
    ``vecnormalize.pkl`` beside it) into its folder; ValueError without ``env`` (a zip does not record it)."""
    if env is None:
        raise ValueError(f"{path} does not record the env it was trained in: pass --env-id ({', '.join(ENV_IDS)}) "
                         "and --env-kwargs (its period, base ...), e.g. --env-id Scara-Residual-v0 --env-kwargs '{}'")
    model = load_sb3_zip(path)
    return export(model, {"algo": type(model).__name__.lower()}, path.parent, name=path.stem, source=path, env=env,
                  normalizer=_normalizer(vecnormalize, path.parent))


def _normalizer(vecnormalize: str | Path | None, folder: Path) -> Normalizer | None:
    """The statistics of ``vecnormalize``, else of ``folder/vecnormalize.pkl`` if it is there, else None."""
    path = Path(vecnormalize) if vecnormalize is not None else folder / VECNORMALIZE_FILE
    return load_vecnormalize(path) if vecnormalize is not None or path.is_file() else None


def export_zoo_run(folder: Path) -> Path:
    """Export an RL Zoo run folder's model with its env and VecNormalize statistics (loads pickles)."""
    run, policy = read_zoo_run(folder), load_zoo_run(folder)
    model = policy.model
    algo = type(model).__name__.lower()
    return export(model, {"algo": algo}, folder, source=run.model, env=run.env, normalizer=policy.normalizer)


def export_onnx(folder: str | Path, normalize: bool = True) -> Path:
    """Write ``folder/policy.onnx`` (atomically), the ONNX graph of the actor of the policy folder ``folder``
    (:func:`scara_policies.onnx_export.onnx_model`: reads ``policy.json`` and ``policy.safetensors`` only); its path.
    ValueError naming the folder if it is not a policy folder; ImportError without the ``onnx`` extra."""
    from scara_policies.onnx_export import ONNX_FILE, onnx_model

    folder = Path(folder)
    model = onnx_model(folder, normalize=normalize)
    path = folder / ONNX_FILE
    atomic_write_bytes(path, model.SerializeToString())
    return path


def main(argv: list[str] | None = None) -> int:
    """``python -m scara_training.export FOLDER --trust-pickle`` or ``python -m scara_training.export --onnx
    FOLDER``: exit code 0, or 1 with a one-line message."""
    ap = argparse.ArgumentParser(prog="python -m scara_training.export", description=__doc__.splitlines()[0])
    ap.add_argument("folder", help="a folder with model.zip and config.json (a run folder, "
                                   "scara_policies/residual-id), an RL Zoo run folder, or an SB3 .zip (with --env-id "
                                   "and --env-kwargs); with --onnx, a policy folder (policy.json and "
                                   "policy.safetensors)")
    ap.add_argument("--trust-pickle", action="store_true",
                    help="load the folder's model.zip, a pickle that can run any code (only a model you trust)")
    ap.add_argument("--onnx", action="store_true",
                    help="write FOLDER/policy.onnx, the actor as an ONNX graph, from the folder's policy.json and "
                         "policy.safetensors (no pickle is read; needs the onnx extra)")
    ap.add_argument("--vecnormalize", metavar="FILE", default=None,
                    help="the model's VecNormalize statistics (VecNormalize.save's file, a pickle: with "
                         f"--trust-pickle), folded into policy.json; default: a {VECNORMALIZE_FILE} beside the model")
    ap.add_argument("--env-id", default=None, choices=ENV_IDS,
                    help="for an SB3 .zip: the id it was trained in (default with --env-kwargs: "
                         f"{PolicyEnv.env_id})")
    ap.add_argument("--env-kwargs", default=None, metavar="JSON",
                    help="for an SB3 .zip: its task's kwargs as a JSON object, e.g. '{\"control_dt\": 0.01}'")
    args = ap.parse_args(argv)
    if args.onnx and (args.vecnormalize or args.env_id or args.env_kwargs):
        ap.error("--onnx reads the policy folder's own normalisation and env; --vecnormalize, --env-id and "
                 "--env-kwargs are for the export of an SB3 model (without --onnx)")
    if args.onnx and args.trust_pickle:
        ap.error("--onnx reads only policy.json and policy.safetensors, it loads no model.zip: export the safe "
                 "files first (without --onnx), then pass --onnx without --trust-pickle")
    try:
        if args.onnx:
            path = export_onnx(args.folder)
        else:
            env = None
            if args.env_id is not None or args.env_kwargs is not None:
                env = PolicyEnv(args.env_id or PolicyEnv.env_id, parse_env_kwargs(args.env_kwargs or "{}")).strict()
            export_folder(args.folder, trust_pickle=args.trust_pickle, vecnormalize=args.vecnormalize, env=env)
    except (ValueError, OSError, ImportError) as exc:
        print(f"python -m scara_training.export: {exc}", file=sys.stderr)
        return 1
    if args.onnx:
        print(f"wrote {path}")
    else:
        out = Path(args.folder).parent if Path(args.folder).is_file() else Path(args.folder)
        print(f"wrote {out / JSON_FILE} and {out / WEIGHTS_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
