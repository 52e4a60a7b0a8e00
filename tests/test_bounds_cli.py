"""Every row of the table of bounds of the numbers given outside the env kwargs (docs/reliability.md#bounds:
scara-train's settings, scara-eval's counts, policy.json's fields) tried at its bound and beyond (issue 28).

The rows come from ``tools/doc_tables.input_bounds`` (the docs' table), so a new row is tried here by itself. Nothing
is trained or evaluated: the commands' argument parsing, a ``--config`` file's reading and a policy's loading only.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import sys
from pathlib import Path
from typing import Any, get_args, get_origin

import numpy as np
import pytest

from scara_evals import cli as eval_cli
from scara_policies import policy as policy_file
from scara_policies.features import Features, n_features
from scara_policies.policy import POLICY_BOUNDS
from scara_training import cli as train_cli
from scara_training import config as settings

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

import doc_tables  # noqa: E402

ROWS = doc_tables.input_bounds()
IDS = [f"{r.kind}:{r.name}" for r in ROWS]
#: the hostile values every row is also given (those inside a row's range are left out of it)
ABSURD: tuple[Any, ...] = (1e308, -1e308, 10**400, -(10**400), 2**70, -1, math.nan, math.inf, -math.inf)


def at_bounds(row: doc_tables.InputBound) -> list[float]:
    """The values at the row's bounds that it accepts: high, and low unless it is open."""
    return [row.high] + ([] if row.low_open else [row.low])


def beyond(row: doc_tables.InputBound) -> list[Any]:
    """Values just beyond each bound, and the absurd ones outside the range."""
    if row.integer:
        near = [row.high + 1, row.low if row.low_open else row.low - 1]
    else:
        near = [row.high * (1 + 1e-9) + 1e-12, row.low if row.low_open else row.low - abs(row.low) * 1e-9 - 1e-12]
    return near + [v for v in ABSURD if not _inside(row, v)]


def _inside(row: doc_tables.InputBound, v: Any) -> bool:
    return bool((v > row.low if row.low_open else v >= row.low) and v <= row.high)


def _bound_pattern(row: doc_tables.InputBound) -> str:
    return re.escape(row.range)


# --- scara-train: an option and a --config key per TrainConfig field ------------------------------------------------

def _setting(name: str, v: Any) -> Any:
    """The value of the setting ``name`` whose number(s) are ``v``: a list field holds ``v`` in every place."""
    hint = settings.hints()[name]
    if get_origin(hint) is tuple:
        args = get_args(hint)
        return (v,) if args[-1] is Ellipsis else (v,) * len(args)
    return v


def _text(v: Any) -> str:
    """``v`` as one would type it on the command line."""
    if isinstance(v, tuple):
        return ",".join(_text(x) for x in v)
    return repr(v) if isinstance(v, float) else str(v)


TRAIN = [r for r in ROWS if r.kind == "train"]
TRAIN_IDS = [r.name for r in TRAIN]


def _train_argv(tmp_path: Path, name: str, text: str) -> list[str]:
    return ["--out", str(tmp_path / "r"), f"{settings.option(name)}={text}"]  # (= : "-inf" is no flag)


def _toml(tmp_path: Path, name: str, value: Any) -> Path:
    path = tmp_path / "c.toml"
    path.write_text(f"{name} = {settings.toml_value(value)}\n")
    return path


@pytest.mark.parametrize("row", TRAIN, ids=TRAIN_IDS)
def test_a_train_setting_at_its_bound_is_taken_as_option_and_config_key(row, tmp_path):
    for v in at_bounds(row):
        value = _setting(row.name, v)
        args = train_cli.parse_args(_train_argv(tmp_path, row.name, _text(value)))
        config = settings.layered({}, settings.given_options(args))
        assert getattr(config, row.name) == settings.as_type(settings.hints()[row.name], value)
        from_file = settings.layered(settings.read_file(_toml(tmp_path, row.name, value)), {})
        assert getattr(from_file, row.name) == getattr(config, row.name)
    assert list(p.name for p in tmp_path.iterdir()) == ["c.toml"]  # (nothing created but the config file)


@pytest.mark.parametrize("row", TRAIN, ids=TRAIN_IDS)
def test_a_train_option_beyond_its_bound_exits_2_naming_it_and_the_bound(row, tmp_path, capsys):
    option = settings.option(row.name)
    for v in [*beyond(row), "x", "true"]:
        text = _text(_setting(row.name, v))
        with pytest.raises(SystemExit) as exc:
            train_cli.parse_args(_train_argv(tmp_path, row.name, text))
        assert exc.value.code == 2, text
        err = capsys.readouterr().err
        assert f"argument {option}:" in err, (text, err)
        typed = not isinstance(v, str) and (not row.integer or isinstance(v, int))
        if typed:  # a number of the option's type: the message states the bound
            assert row.range in err, (text, err)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("row", TRAIN, ids=TRAIN_IDS)
def test_a_train_config_key_beyond_its_bound_is_a_value_error_naming_it_and_the_bound(row, tmp_path):
    for v in [*beyond(row), "x", True, None, [1.0]]:
        value = v if isinstance(v, list) or v is None else _setting(row.name, v)
        if value is None:
            text = f"{row.name} = {{}}\n"  # (TOML has no null: an empty table is the wrong type)
            (tmp_path / "c.toml").write_text(text)
        else:
            _toml(tmp_path, row.name, value)
        with pytest.raises(ValueError, match=rf"--config .*c\.toml: {row.name} \({settings.option(row.name)}\) "
                                             rf"must be .*{_bound_pattern(row)}"):
            settings.layered(settings.read_file(tmp_path / "c.toml"), {}, source=f"--config {tmp_path / 'c.toml'}")
        with pytest.raises(ValueError, match=rf"{row.name} \(.*{_bound_pattern(row)}"):  # and from Python
            settings.TrainConfig(**{row.name: value})


def test_every_numeric_setting_has_a_row():
    """A new number among TrainConfig's fields without a bound (a Range) fails here."""
    def numeric(hint: Any) -> bool:
        kinds = get_args(hint) if get_origin(hint) is tuple else (hint,)
        return any(k in (int, float) for k in kinds)

    fields = [f.name for f in dataclasses.fields(settings.TrainConfig) if numeric(settings.hints()[f.name])]
    assert fields == TRAIN_IDS
    assert all(settings.TrainConfig.__dataclass_fields__[n].metadata["bound"].range for n in fields)


def test_a_list_of_layers_is_capped_in_length_too():
    settings.TrainConfig(net=(1,) * policy_file.MAX_LAYERS)
    with pytest.raises(ValueError, match=rf"net \(--net\) must be a list of 1 to {policy_file.MAX_LAYERS}"):
        settings.TrainConfig(net=(1,) * (policy_file.MAX_LAYERS + 1))
    with pytest.raises(ValueError, match="payload_range .* lo <= hi"):
        settings.TrainConfig(payload_range=(2.0, 1.0))


# --- scara-eval: its counts ---------------------------------------------------------------------------------------

EVAL = [r for r in ROWS if r.kind == "eval"]


@pytest.mark.parametrize("row", EVAL, ids=[r.name for r in EVAL])
def test_an_eval_count_at_its_bound_is_taken(row):
    for v in at_bounds(row):
        args = eval_cli.parse_args([f"{row.name}={v}"])
        assert getattr(args, row.name.removeprefix("--")) == v


@pytest.mark.parametrize("row", EVAL, ids=[r.name for r in EVAL])
def test_an_eval_count_beyond_its_bound_exits_2_naming_it_and_the_bound(row, capsys):
    for v in [*beyond(row), "x", "1.5", ""]:
        with pytest.raises(SystemExit) as exc:
            eval_cli.parse_args([f"{row.name}={_text(v)}"])
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert f"argument {row.name}:" in err, err
        if isinstance(v, int):
            assert f"must be in {row.range}, got {v}" in err, err


def test_the_eval_options_take_their_counts_from_the_table():
    assert {r.name: r.high for r in EVAL} == {"--seeds": eval_cli.MAX_SEEDS, "--workers": eval_cli.MAX_WORKERS}


# --- scara-tune: its [tune] keys -------------------------------------------------------------------------------------

TUNE = [r for r in ROWS if r.kind == "tune"]
#: a valid search file but for its [tune] table
TUNE_SPACE = "[train]\nsteps = 160\neval_every = 80\n[search]\nlearning_rate = { loguniform = [1e-4, 1e-2] }\n"


def _tune_file(tmp_path: Path, key: str, value: Any) -> Path:
    path = tmp_path / "space.toml"
    path.write_text(f"{TUNE_SPACE}[tune]\n{key} = {settings.toml_value(value)}\n")
    return path


@pytest.mark.parametrize("row", TUNE, ids=[r.name for r in TUNE])
def test_a_tune_key_at_its_bound_is_taken(row, tmp_path):
    from scara_training.tune.space import read_space

    for v in at_bounds(row):
        assert read_space(_tune_file(tmp_path, row.name, v)).tune[row.name] == v


@pytest.mark.parametrize("row", TUNE, ids=[r.name for r in TUNE])
def test_a_tune_key_beyond_its_bound_is_a_value_error_naming_it_and_the_bound_before_ray_starts(row, tmp_path,
                                                                                                capsys, monkeypatch):
    from scara_training.tune import cli as tune_cli
    from scara_training.tune.space import read_space

    monkeypatch.setattr(tune_cli, "connected", lambda *a: pytest.fail("Ray was started"))
    fractions = [row.low + 0.5] if row.integer else []
    for v in [*beyond(row), *fractions, "x", True, [1]]:
        path = _tune_file(tmp_path, row.name, v)
        with pytest.raises(ValueError, match=rf"--space .*space\.toml \[tune\] {row.name} must be "
                                             rf"a{' whole' if row.integer else ''} number in {_bound_pattern(row)}"):
            read_space(path)
        assert tune_cli.main(["--space", str(path), "--out", str(tmp_path / "out")]) == 1
        assert f"[tune] {row.name} must be" in capsys.readouterr().err
        assert not (tmp_path / "out").exists()


def test_every_tune_key_has_a_row():
    """A new [tune] number without a bound fails here."""
    from scara_training.tune.space import TUNE_DEFAULTS

    assert [r.name for r in TUNE] == list(TUNE_DEFAULTS)


# --- policy.json: every number it gives ------------------------------------------------------------------------------

def _meta() -> dict[str, Any]:
    """A valid residual policy.json (two layers of 8), its normaliser included."""
    features = Features().spec()
    n = n_features()
    return {"format": policy_file.FORMAT, "version": policy_file.VERSION, "name": "t",
            "architecture": {"layers": [n, 8, 4], "activation": "relu", "output": "tanh",
                             "action_low": [-1.0] * 4, "action_high": [1.0] * 4},
            "features": features,
            "env": {"inner_controller": "inverse_dynamics", "control_dt": features["control_dt"],
                    "residual_scale": [0.02, 0.02, 0.2, 0.02]},
            "normalize": {"mean": [0.0] * n, "var": [1.0] * n, "epsilon": 1e-8, "clip": 10.0}}


def _put_history(meta: dict, v: Any) -> None:
    meta["features"]["history"] = v
    if isinstance(v, int) and 0 <= v <= 50:
        n = n_features(history=v)
        meta["architecture"]["layers"][0] = n
        meta["normalize"].update(mean=[0.0] * n, var=[1.0] * n)


def _put_normalize(key: str) -> Any:
    def put(meta: dict, v: Any) -> None:
        meta["normalize"][key][0] = v
    return put


#: policy.json field → how a test sets its number(s) to v
PUT = {
    "features.control_dt": lambda m, v: (m["features"].update(control_dt=v), m["env"].update(control_dt=v)),
    "features.joint_error_scale": lambda m, v: m["features"].update(joint_error_scale=v),
    "features.integral_scale": lambda m, v: m["features"].update(integral_scale=v),
    "features.integral_clip": lambda m, v: m["features"].update(integral_clip=v),
    "features.scales": lambda m, v: m["features"]["scales"][0].__setitem__(1, v),
    "features.history": _put_history,
    "architecture.layers": lambda m, v: m["architecture"]["layers"].__setitem__(1, v),
    "architecture.action_low": lambda m, v: m["architecture"].update(
        action_low=[v] * 4, action_high=[policy_file.MAX_ACTION_BOUND] * 4),
    "architecture.action_high": lambda m, v: m["architecture"].update(
        action_low=[-policy_file.MAX_ACTION_BOUND] * 4, action_high=[v] * 4),
    "env.residual_scale": lambda m, v: m["env"]["residual_scale"].__setitem__(0, v),
    "normalize.mean": _put_normalize("mean"),
    "normalize.var": _put_normalize("var"),
    "normalize.epsilon": lambda m, v: m["normalize"].update(epsilon=v),
    "normalize.clip": lambda m, v: m["normalize"].update(clip=v),
}

POLICY = [r for r in ROWS if r.kind == "policy"]


def _load(meta: dict) -> policy_file.ResidualPolicy:
    """``from_data`` with zero tensors of the layers the meta gives (none if they are not sizes)."""
    layers = meta["architecture"]["layers"]
    tensors = {}
    if all(type(n) is int and 1 <= n <= policy_file.MAX_LAYER_SIZE for n in layers):
        for i, (a, b) in enumerate(zip(layers[:-1], layers[1:], strict=True)):
            tensors[f"layers.{i}.weight"] = np.zeros((b, a), np.float32)
            tensors[f"layers.{i}.bias"] = np.zeros(b, np.float32)
    return policy_file.from_data(meta, tensors)


def test_every_policy_number_has_a_setter():
    assert sorted(PUT) == sorted(POLICY_BOUNDS) == sorted(r.name for r in POLICY)


@pytest.mark.parametrize("row", POLICY, ids=[r.name for r in POLICY])
def test_a_policy_number_at_its_bound_loads(row):
    for v in at_bounds(row):
        if (row.name, v) in (("architecture.action_low", row.high), ("architecture.action_high", row.low)):
            continue  # (low = high is no range: each end is tried as the other bound's)
        meta = _meta()
        PUT[row.name](meta, v)
        _load(meta)


@pytest.mark.parametrize("row", POLICY, ids=[r.name for r in POLICY])
def test_a_policy_number_beyond_its_bound_is_a_value_error_naming_it_and_the_bound(row):
    field = row.name.split(".")[-1] if row.name.startswith("architecture.action") else row.name
    for v in [*beyond(row), "1", True, None, [1.0]]:
        meta = copy.deepcopy(_meta())
        PUT[row.name](meta, v)
        with pytest.raises(ValueError, match=rf"{re.escape(field) if 'action' not in field else 'action_'}.*"
                                             rf"{_bound_pattern(row)}"):
            _load(meta)


def test_a_policy_file_beyond_its_bound_is_refused_naming_the_file(tmp_path):
    """Through the file: JSON has no NaN or 1e400 by the standard, but Python's json reads both."""
    from safetensors.numpy import save_file

    meta = _meta()
    layers = meta["architecture"]["layers"]
    save_file({f"layers.{i}.{k}": np.zeros((b, a) if k == "weight" else (b,), np.float32)
               for i, (a, b) in enumerate(zip(layers[:-1], layers[1:], strict=True)) for k in ("weight", "bias")},
              str(tmp_path / policy_file.WEIGHTS_FILE))
    import json

    text = json.dumps(meta).replace('"clip": 10.0}', '"clip": 1e400}')
    (tmp_path / policy_file.JSON_FILE).write_text(text)
    with pytest.raises(ValueError, match=r"policy\.json: normalize\.clip must be a positive number in \(0, 1e\+06\]"):
        policy_file.load(tmp_path)
    (tmp_path / policy_file.JSON_FILE).write_text(json.dumps(meta))
    policy_file.load(tmp_path)


def test_the_table_lists_every_row():
    text = doc_tables._input_bounds()
    assert all(r.given_as() in text for r in ROWS)
    assert f"{len(ROWS)} numbers." in text
