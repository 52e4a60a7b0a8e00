"""A policy's actor as an ONNX graph, for users who deploy it outside Python (``python -m scara_training.export
--onnx FOLDER`` writes ``FOLDER/policy.onnx``; the format of the files it reads: :mod:`scara_policies.policy`).

The graph is the network only: input ``features`` (batch × n, float32) → output ``action`` (batch × 4, float32,
in [action_low, action_high]: the env's action as ``env.step`` takes it, for a residual policy the residual
before ρ). It holds the
policy's observation normalisation (``normalize`` in ``policy.json``, SB3's ``VecNormalize``) when it has one, so
its input is the features exactly as :mod:`scara_policies.features` computes them; the normalisation is done in
float64 as the numpy pass does it, the layers in float32. The features themselves — the observation parts and
their scales, the error integral, the history of past periods, reset at each episode — are not in the graph: they
stay ``scara_policies.features.Features`` (its ``spec()`` is in the model's ``metadata_props["features"]``), e.g.::

    import onnxruntime, scara_policies
    policy = scara_policies.load(folder)                       # its features and the env it was trained in
    session = onnxruntime.InferenceSession(f"{folder}/policy.onnx")
    feats = policy.features(obs, step=not new_episode)         # (n,) float32, with its history state
    action = session.run(["action"], {"features": feats[None]})[0][0]

The nodes are opset-17 ``MatMul``/``Add``, ``Relu``/``Tanh``, ``Tanh``/``Add``/``Mul`` (the ``tanh`` output's
rescale) or ``Max``/``Min`` (the ``clip`` output), ``Cast``/``Sub``/``Div``/``Clip`` (the normalisation): any ONNX
runtime runs them. Built from the weights with ``onnx.helper`` (no torch, no SB3); ``onnx`` is imported inside
:func:`onnx_model` (the ``onnx`` extra).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

import scara_gym
from scara_policies.policy import ACTIVATIONS, MLP, WEIGHTS_FILE, ResidualPolicy, load

if TYPE_CHECKING:
    import onnx

#: the ONNX operator set of the graph (ONNX 1.12, 2022: every current runtime reads it) and its IR version
OPSET, IR_VERSION = 17, 8
INPUT, OUTPUT = "features", "action"
ONNX_FILE = "policy.onnx"


def _import_onnx() -> ModuleType:
    """The onnx package, or ImportError naming the extra that installs it."""
    try:
        import onnx
    except ImportError as exc:
        raise ImportError("an ONNX export needs the onnx package: pip install 'scara-gym[onnx]'") from exc
    return onnx


def onnx_model(policy: ResidualPolicy | str | Path, normalize: bool = True) -> onnx.ModelProto:
    """The ONNX model of a policy's actor: features (batch × n) → action (batch × 4), checked by
    ``onnx.checker``.

    ``policy``: a policy folder (read as :func:`scara_policies.load` reads it: JSON and safetensors, no pickle) or
    a loaded policy whose actor is the numpy :class:`~scara_policies.policy.MLP`. ``normalize``: put the policy's
    observation normalisation in the graph (its input the raw features); False: the input is the normalised
    features. ValueError for a policy that is not an MLP of the safe format.
    """
    onnx = _import_onnx()
    from onnx import TensorProto, helper, numpy_helper

    source = None
    if not isinstance(policy, ResidualPolicy):
        source = Path(policy) / WEIGHTS_FILE
        policy = load(policy)
    mlp = policy.actor
    if not isinstance(mlp, MLP):
        raise ValueError(f"policy {policy.__name__}: only an actor read from a policy folder (the numpy MLP) can "
                         f"be exported to ONNX, not {type(mlp).__name__}")
    activation = next(name for name, f in ACTIVATIONS.items() if f is mlp.activation).capitalize()
    n_in, n_out = mlp.weights[0].shape[0], mlp.weights[-1].shape[1]
    nodes, inits = [], []

    def const(name: str, value: np.ndarray) -> str:
        inits.append(numpy_helper.from_array(np.ascontiguousarray(value), name))
        return name

    def node(op: str, inputs: list[str], out: str, **attrs) -> str:
        nodes.append(helper.make_node(op, inputs, [out], name=out, **attrs))
        return out

    h = INPUT
    norm = policy.normalizer if normalize else None
    if norm is not None:  # clip((x − mean) / √(var + ε), ±clip) in float64, as Normalizer computes it
        std = np.sqrt(norm.var + norm.epsilon)
        h = node("Cast", [h], "norm/x64", to=TensorProto.DOUBLE)
        h = node("Sub", [h, const("norm/mean", norm.mean.astype(np.float64))], "norm/centred")
        h = node("Div", [h, const("norm/std", std.astype(np.float64))], "norm/scaled")
        h = node("Clip", [h, const("norm/low", np.array(-norm.clip)), const("norm/high", np.array(norm.clip))],
                 "norm/clipped")
        h = node("Cast", [h], "norm/out", to=TensorProto.FLOAT)
    last = len(mlp.weights) - 1
    for i, (w, b) in enumerate(zip(mlp.weights, mlp.biases, strict=True)):  # w: in × out (x @ Wᵀ, as the MLP)
        h = node("MatMul", [h, const(f"layers.{i}.weight_t", w)], f"layers.{i}/matmul")
        h = node("Add", [h, const(f"layers.{i}.bias", b)], f"layers.{i}/out")
        if i < last:
            h = node(activation, [h], f"layers.{i}/{activation.lower()}")
    low, high = mlp.low, mlp.high
    if mlp.output == "tanh":  # low + 0.5 (tanh(a) + 1) (high − low), SB3's unscale_action, in the MLP's order
        h = node("Tanh", [h], "out/tanh")
        h = node("Add", [h, const("out/one", np.array(1.0, np.float32))], "out/shifted")
        h = node("Mul", [const("out/half", np.array(0.5, np.float32)), h], "out/unit")
        h = node("Mul", [h, const("out/range", (high - low).astype(np.float32))], "out/scaled")
        node("Add", [const("out/low", low), h], OUTPUT)
    else:  # clip to the bounds (per action: Max/Min, as ONNX's Clip takes scalars only)
        h = node("Max", [h, const("out/low", low)], "out/above_low")
        node("Min", [h, const("out/high", high)], OUTPUT)
    graph = helper.make_graph(
        nodes, f"{policy.__name__}-actor",
        [helper.make_tensor_value_info(INPUT, TensorProto.FLOAT, ["batch", n_in])],
        [helper.make_tensor_value_info(OUTPUT, TensorProto.FLOAT, ["batch", n_out])], inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], ir_version=IR_VERSION,
                              producer_name="scara-gym", producer_version=scara_gym.__version__,
                              doc_string=f"The actor of the scara-gym policy {policy.__name__}: {INPUT} "
                                         f"(scara_policies.features, metadata 'features') -> {OUTPUT} in "
                                         f"[action_low, action_high]")
    meta = {"name": policy.__name__, "features": json.dumps(policy.features.spec()),
            "input": "normalized features" if norm is None and policy.normalizer is not None else "features"}
    if source is not None:
        meta["weights_sha256"] = hashlib.sha256(source.read_bytes()).hexdigest()
    helper.set_model_props(model, meta)
    onnx.checker.check_model(model, full_check=True)
    return model
