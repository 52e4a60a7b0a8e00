"""Files read defensively (scara_gym.files, issue 28): endless, exploding, nested and duplicated inputs are refused
with a ValueError naming the file, before memory or time run out."""

from __future__ import annotations

import json
import shutil
import struct
from pathlib import Path

import pytest

import scara_policies
from scara_gym import files
from scara_gym.trajectory import load_path
from scara_training.config import read_file
from scara_training.tune.space import read_space

ALIAS_BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True))


@pytest.fixture
def endless(tmp_path):
    link = tmp_path / "endless"
    link.symlink_to("/dev/zero")
    return link


@pytest.mark.parametrize("suffix", [".toml", ".yaml", ".json"])
def test_an_endless_file_is_refused_at_its_cap(endless, tmp_path, suffix):
    link = tmp_path / f"cfg{suffix}"
    link.symlink_to("/dev/zero")
    reader = {".toml": read_file, ".yaml": read_file, ".json": lambda p: files.load_json(p, str(p))}[suffix]
    with pytest.raises(ValueError, match="larger than 1048576 bytes"):
        reader(link)


def test_endless_space_and_path_files(tmp_path):
    for name in ("space.toml", "path.toml"):
        (tmp_path / name).symlink_to("/dev/zero")
    with pytest.raises(ValueError, match="larger than"):
        read_space(tmp_path / "space.toml")
    with pytest.raises(ValueError, match="larger than"):
        load_path(tmp_path / "path.toml")


def test_a_yaml_alias_bomb_is_refused(tmp_path):
    assert len(ALIAS_BOMB) < 400  # it would expand to 9⁹ ≈ 4e8 elements
    cfg = tmp_path / "bomb.yaml"
    cfg.write_text(ALIAS_BOMB)
    with pytest.raises(ValueError, match=r"aliases \(\*name\) are refused"):
        read_file(cfg)


def test_an_rl_zoo_args_file_with_aliases_is_refused(tmp_path):
    from scara_policies.sidecar import _safe_yaml

    (tmp_path / "args.yml").write_text(ALIAS_BOMB)
    with pytest.raises(ValueError, match="aliases"):
        _safe_yaml(tmp_path / "args.yml")


def test_yaml_duplicate_keys_are_refused(tmp_path):
    cfg = tmp_path / "dup.yaml"
    cfg.write_text("steps: 100\nsteps: 200\n")
    with pytest.raises(ValueError, match="duplicate key 'steps'"):
        read_file(cfg)


@pytest.mark.parametrize("depth", [40, 5000, 100_000])
def test_deep_nesting_is_refused(tmp_path, depth):
    (tmp_path / "deep.json").write_text("[" * depth + "]" * depth)
    (tmp_path / "deep.yaml").write_text("a: " + "[" * depth + "]" * depth + "\n")
    (tmp_path / "deep.toml").write_text("a = " + "[" * depth + "]" * depth + "\n")
    with pytest.raises(ValueError, match="nests deeper than 32 levels"):
        files.load_json(tmp_path / "deep.json", "deep.json")
    with pytest.raises(ValueError, match="nests deeper than 32 levels|not valid YAML"):
        read_file(tmp_path / "deep.yaml")
    with pytest.raises(ValueError, match="nests deeper than 32 levels"):
        read_file(tmp_path / "deep.toml")


def test_a_sparse_safetensors_with_a_huge_tensor_is_refused_before_reading(tmp_path):
    folder = shutil.copytree(scara_policies.SHIPPED["residual-id"], tmp_path / "p")
    weights = folder / "policy.safetensors"
    raw = weights.read_bytes()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8:8 + n])
    body = raw[8 + n:]
    huge = 6 << 30
    header["extra"] = {"dtype": "F32", "shape": [huge // 4], "data_offsets": [len(body), len(body) + huge]}
    text = json.dumps(header).encode()
    with weights.open("wb") as f:
        f.write(struct.pack("<Q", len(text)) + text + body)
        f.truncate(8 + len(text) + len(body) + huge)  # sparse: a 6 GB file of a few kB on disk
    with pytest.raises(ValueError, match="more than 67108864"):
        scara_policies.load(folder)
    assert weights.stat().st_blocks * 512 < 1 << 20  # (it was never written out)


def test_a_truncated_safetensors_header_is_refused(tmp_path):
    bad = tmp_path / "w.safetensors"
    bad.write_bytes(struct.pack("<Q", 10**9) + b"{}")
    with pytest.raises(ValueError, match="not a readable safetensors file"):
        files.safetensors_header(bad, str(bad))


def test_plain_files_still_read(tmp_path):
    (tmp_path / "a.yaml").write_text("steps: 100\nlearning_rate: 1e-4\nnet: [64, 64]\n")
    assert read_file(tmp_path / "a.yaml") == {"steps": 100, "learning_rate": 1e-4, "net": [64, 64]}
    assert files.load_json(Path(scara_policies.SHIPPED["residual-id"]) / "policy.json", "p")["format"]
