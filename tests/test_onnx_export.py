"""The ONNX export of a policy's actor (``scara_policies.onnx_export``, ``python -m scara_training.export --onnx``):
the graph computes the numpy forward pass (``scara_policies.load(folder).actor``) on random and on real feature
vectors, holds the observation normalisation, passes ``onnx.checker``, and the CLI reads only the safe files.

Run by ``onnx.reference.ReferenceEvaluator`` (pure Python, the ``onnx`` extra of ``dev``: no runtime needed).
Tolerance: ``ATOL`` = 1e-5 on actions in [−1, 1], float32 accumulation. The graph does the numpy pass's float32
operations in its order, and the reference evaluator gives the same bits (a max |difference| of 0 on these
policies); a runtime may sum a layer's up to 129 products in another order and fuse MatMul + Add, each rounding
≈ 6e-8 relative to the layer's sums: onnxruntime 1.32 measured ≤ 4.1e-6 on the random features below (up to 100×
their scale, hidden sums of 1e2–1e3) and ≤ 5e-7 on real ones. A perturbed weight moves the action by more than
100 × ``ATOL`` (asserted).
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import onnx  # the onnx extra, in dev: not skipped where it is missing, so a test install without it fails
import pytest
from onnx.reference import ReferenceEvaluator
from safetensors.numpy import load_file, save_file

import scara_policies
from scara_policies import onnx_export
from scara_policies.features import Features
from scara_policies.policy import JSON_FILE, WEIGHTS_FILE, make_env_kwargs
from scara_training import export

ATOL = 1e-5
ROOT = Path(__file__).resolve().parents[1]
#: (folder, what it covers): history features and tanh squashing on a learned base; the shipped method's; the raw
#: observation with tanh activations and the clip output (PPO's mean)
POLICIES = {"residual-drive-seeds/seed-0": "history 8, relu, tanh output",
            "residual-adaptive": "history 4, relu, tanh output",
            "plain-ppo": "raw observation, tanh, clip output"}


def run(model, x: np.ndarray) -> np.ndarray:
    """The ONNX model's action of the features ``x`` (batch × n)."""
    return ReferenceEvaluator(model).run(None, {onnx_export.INPUT: np.asarray(x, dtype=np.float32)})[0]


def random_features(n: int, size: int = 512, seed: int = 0) -> np.ndarray:
    """Features of every magnitude the network may meet: unit ones, large ones (saturating tanh and the clip)."""
    rng = np.random.default_rng(seed)
    return (rng.normal(0, 1, (size, n)) * rng.choice([0.1, 1, 10, 100], (size, 1))).astype(np.float32)


def real_features(policy, steps: int = 40) -> np.ndarray:
    """The features the policy sees in a closed-loop episode (on its base; a learned base's nominal twin)."""
    env = dict(policy.env)
    if env.get("inner_controller", "").endswith("_identified"):
        env["inner_controller"] = env["inner_controller"].removesuffix("_identified")
    track = gym.make("Scara-Track-v0", **make_env_kwargs(env), window=0.5)
    obs, _ = track.reset(seed=3)
    policy.features.reset()
    out = []
    for k in range(steps):
        feats = policy.features(obs, step=k > 0)
        out.append(feats)
        obs, _, term, trunc, _ = track.step(policy.actor(feats))
        if term or trunc:
            break
    return np.array(out)


@pytest.mark.parametrize("name", POLICIES)
def test_the_graph_is_the_numpy_forward_pass_on_random_and_real_features(name):
    folder = scara_policies.HERE / name
    policy, model = scara_policies.load(folder), onnx_export.onnx_model(folder)
    onnx.checker.check_model(model, full_check=True)
    for x in (random_features(policy.features.size), real_features(policy)):
        assert x.shape[1] == policy.features.size and len(x) >= 20
        got, want = run(model, x), policy.actor(x)
        assert got.shape == want.shape == (len(x), 4) and got.dtype == np.float32
        np.testing.assert_allclose(got, want, rtol=0, atol=ATOL)
        assert np.ptp(want, axis=0).min() > 1e-3  # the actions vary: the comparison is not of constants
    one = run(model, x[:1])  # a batch of one, as a deployment calls it
    np.testing.assert_allclose(one[0], policy.actor(x[0]), rtol=0, atol=ATOL)


def test_the_model_carries_what_a_deployment_needs_to_compute_its_input():
    folder = scara_policies.HERE / "residual-drive-seeds" / "seed-0"
    model = onnx_export.onnx_model(folder)
    props = {p.key: p.value for p in model.metadata_props}
    policy = scara_policies.load(folder)
    assert Features.from_spec(json.loads(props["features"])).spec() == policy.features.spec()
    assert props["name"] == "seed-0" and props["input"] == "features" and len(props["weights_sha256"]) == 64
    assert [o.version for o in model.opset_import] == [onnx_export.OPSET] and model.ir_version == 8
    (inp,), (out,) = model.graph.input, model.graph.output
    assert (inp.name, out.name) == ("features", "action")
    dims = [[d.dim_param or d.dim_value for d in v.type.tensor_type.shape.dim] for v in (inp, out)]
    assert dims == [["batch", 129], ["batch", 4]]


def _copy(name: str, tmp_path: Path) -> Path:
    return Path(shutil.copytree(scara_policies.HERE / name, tmp_path / Path(name).name))


def test_a_perturbed_weight_changes_the_graphs_action(tmp_path):
    """The comparison can fail: one weight moved by 0.5 in a copy moves the ONNX action off the original's."""
    folder = _copy("residual-adaptive", tmp_path)
    original = scara_policies.load(folder)
    tensors = load_file(folder / WEIGHTS_FILE)
    tensors["layers.2.weight"][1, 3] += 0.5
    save_file(tensors, folder / WEIGHTS_FILE)
    x = random_features(original.features.size, size=64)
    got = run(onnx_export.onnx_model(folder), x)
    assert np.abs(got - original.actor(x)).max() > 100 * ATOL
    np.testing.assert_allclose(got, scara_policies.load(folder).actor(x), rtol=0, atol=ATOL)


def test_the_observation_normalisation_is_in_the_graph(tmp_path):
    folder = _copy("residual-drive-seeds/seed-0", tmp_path)
    meta = json.loads((folder / JSON_FILE).read_text())
    n = meta["architecture"]["layers"][0]
    rng = np.random.default_rng(1)
    meta["normalize"] = {"mean": rng.normal(0, 5, n).tolist(), "var": (10.0 ** rng.uniform(-4, 2, n)).tolist(),
                         "epsilon": 1e-8, "clip": 5.0}  # small variances: some features reach the clip
    (folder / JSON_FILE).write_text(json.dumps(meta))
    policy = scara_policies.load(folder)
    assert policy.normalizer is not None
    x = np.concatenate([random_features(n, size=256), real_features(policy)])
    normalized = policy.normalizer(x)
    assert (np.abs(normalized) == 5.0).any() and (np.abs(normalized) < 5.0).any()
    with_norm, without = onnx_export.onnx_model(folder), onnx_export.onnx_model(folder, normalize=False)
    np.testing.assert_allclose(run(with_norm, x), policy.actor(normalized), rtol=0, atol=ATOL)
    np.testing.assert_allclose(run(without, normalized), policy.actor(normalized), rtol=0, atol=ATOL)
    assert np.abs(run(without, x) - run(with_norm, x)).max() > 100 * ATOL
    assert {p.key: p.value for p in without.metadata_props}["input"] == "normalized features"
    # the in-memory policy gives the same graph as its folder
    same = onnx_export.onnx_model(policy)
    assert same.graph == with_norm.graph


def test_an_actor_that_is_not_the_numpy_mlp_is_refused():
    policy = scara_policies.ResidualPolicy(lambda f: np.zeros(4, np.float32), name="lambda-actor")
    with pytest.raises(ValueError, match="lambda-actor.*MLP"):
        onnx_export.onnx_model(policy)


def test_the_cli_writes_policy_onnx_from_the_safe_files_only(tmp_path, capsys):
    folder = _copy("plain-ppo", tmp_path)
    before = set(os.listdir(folder))
    assert export.main(["--onnx", str(folder)]) == 0
    path = folder / "policy.onnx"
    assert f"wrote {path}" in capsys.readouterr().out
    assert set(os.listdir(folder)) == before | {"policy.onnx"}  # no partial file left beside it
    model = onnx.load(path)
    onnx.checker.check_model(model, full_check=True)
    x = random_features(41, size=64)
    np.testing.assert_allclose(run(model, x), scara_policies.load(folder).actor(x), rtol=0, atol=ATOL)
    assert export.main([str(folder), "--onnx"]) == 0  # the flag either side of the folder; the file replaced


def test_the_cli_refuses_a_folder_without_policy_json_naming_it(tmp_path, capsys):
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "model.zip").write_bytes(b"not read")
    assert export.main(["--onnx", str(folder)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("python -m scara_training.export:") and str(folder) in err and "policy.json" in err
    assert os.listdir(folder) == ["model.zip"]
    with pytest.raises(SystemExit) as exc:
        export.main(["--onnx", "--trust-pickle", str(folder)])
    assert exc.value.code == 2 and "--onnx" in capsys.readouterr().err


def test_without_the_onnx_extra_the_cli_says_what_to_install(tmp_path, monkeypatch, capsys):
    folder = _copy("plain-ppo", tmp_path)
    monkeypatch.setitem(sys.modules, "onnx", None)  # what an install without the onnx extra has
    assert export.main(["--onnx", str(folder)]) == 1
    assert "scara-gym[onnx]" in capsys.readouterr().err and not (folder / "policy.onnx").exists()


def test_the_export_runs_without_torch_or_sb3(tmp_path):
    folder = _copy("residual-adaptive", tmp_path)
    code = f"""
import sys
for name in ("torch", "stable_baselines3"):
    sys.modules[name] = None  # any import of them fails
from scara_training import export
sys.exit(export.main(["--onnx", {str(folder)!r}]))
"""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                         env=env)
    assert res.returncode == 0, res.stderr
    assert (folder / "policy.onnx").is_file()
