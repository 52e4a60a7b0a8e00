"""scara-train's settings: one TrainConfig, a command-line option per field, TOML and YAML config files over the
defaults and under the options, each value checked against its bound before anything is created."""

import argparse
import dataclasses
import json
import tomllib
from pathlib import Path

import pytest

from scara_training import cli
from scara_training import config as settings
from scara_training.config import TrainConfig

ROOT = Path(__file__).resolve().parents[1]

#: a value other than the default for every setting
OTHER = {"algo": "td3", "steps": 77, "seed": 9, "n_envs": 3, "vector_env": True, "window": 1.5,
         "payload_range": (1.0, 2.5), "n_train_paths": 4, "zero_payload_fraction": 0.5, "train_path_seed": 11,
         "eval_every": 123, "eval_paths": 2, "eval_path_seed": 12, "checkpoint_every": 456, "net": (32, 16, 8),
         "learning_rate": 1e-4, "batch_size": 64, "gamma": 0.9, "learning_starts": 10, "buffer_size": 5000,
         "control_dt": 0.02, "position_scale": 5e-4, "init": "runs/base", "quick_eval": True,
         "base": "inverse_dynamics", "history": 2, "train_freq": 2, "gradient_steps": 3, "torch_threads": 0,
         "eval_at_start": False, "eval_torque_delay": 0.002, "train_torque_delay": 0.001,
         "residual_scale": (0.05, 0.05, 0.3, 0.05), "drive": "industrial",
         "drive_range": "industrial_wide", "keep_evaluated": True}

#: a tiny run that never evaluates on its own and never updates (what the config file tests train)
TINY = {"steps": 20, "learning_starts": 1000, "eval_every": 100_000, "checkpoint_every": 100_000, "quick_eval": True,
        "n_train_paths": 1, "window": 0.5, "buffer_size": 1000, "batch_size": 16, "net": [8]}


def test_every_setting_has_a_docstring_an_option_and_a_default_of_its_type():
    ap = argparse.ArgumentParser()
    settings.add_options(ap)
    options = {s: a for a in ap._actions for s in a.option_strings}
    assert set(OTHER) == set(settings.NAMES), "OTHER must cover every setting"
    for f in dataclasses.fields(TrainConfig):
        assert len(f.metadata["doc"]) > 20, f.name
        assert settings.option(f.name) in options and f.metadata["doc"] in options[settings.option(f.name)].help
        assert settings.as_type(settings.hints()[f.name], f.default) == f.default, f.name
        assert OTHER[f.name] != f.default, f.name


def test_every_setting_reaches_the_config_from_its_option_and_from_a_file():
    argv = ["--out", "x"]
    for name, value in OTHER.items():
        option = settings.option(name)
        argv += [option] if value is True else [f"--no-{option[2:]}"] if value is False else [option,
                                                                                             settings.text_form(value)]
    assert settings.layered({}, settings.given_options(cli.parse_args(argv))) == TrainConfig(**OTHER)
    toml = tomllib.loads(TrainConfig(**OTHER).to_toml())
    assert settings.layered(toml, {}) == TrainConfig(**OTHER)
    assert settings.layered(tomllib.loads(TrainConfig().to_toml()), {}) == TrainConfig()  # (init: none, a comment)


def test_options_beat_the_file_which_beats_the_defaults_and_init_starts_learning_at_once():
    file = {"seed": 3, "gamma": 0.9}
    assert settings.layered(file, {"seed": 7}) == TrainConfig(seed=7, gamma=0.9)
    assert settings.layered({"init": "r"}, {}).learning_starts == 0  # fine-tuning: no random warm-up
    assert settings.layered({}, {"init": "r"}).learning_starts == 0
    assert settings.layered({"learning_starts": 5}, {"init": "r"}).learning_starts == 5
    assert settings.layered({"init": "r"}, {"learning_starts": 6}).learning_starts == 6
    assert TrainConfig(init="r").learning_starts == 2000  # (the Python API takes what it is given)


def test_the_defaults_are_the_shipped_method_and_plain_rl_drops_the_history():
    shipped = TrainConfig.from_run(ROOT / "scara_policies" / "residual-adaptive" / "config.json")  # make train's
    assert TrainConfig() == shipped
    toml = settings.read_file(ROOT / "scara_training" / "configs" / "residual_adaptive.toml")  # make train's file
    assert settings.layered(toml, {}) == shipped and toml  # (it restates the settings)
    assert settings.layered({}, {"base": "none"}) == dataclasses.replace(shipped, base="none", history=0)
    with pytest.raises(ValueError, match=r"history \(--history\) belongs to the residual features"):
        settings.layered({"history": 2}, {"base": "none"})


def test_print_config_writes_a_toml_file_of_the_settings(capsys):
    assert cli.main(["--print-config"]) == 0
    assert TrainConfig.from_dict(tomllib.loads(capsys.readouterr().out)) == TrainConfig()
    assert cli.main(["--print-config", "--seed", "4", "--net", "8,8", "--no-quick-eval"]) == 0
    assert TrainConfig.from_dict(tomllib.loads(capsys.readouterr().out)) == TrainConfig(seed=4, net=(8, 8))


CONFIGS = {
    "toml": ("train.toml", 'seed = 3\nlearning_rate = 1e-4\npayload_range = [1, 4]\nalgo = "sac"\n' +
             "".join(f"{k} = {settings.toml_value(tuple(v) if isinstance(v, list) else v)}\n"
                     for k, v in TINY.items())),
    "yaml": ("train.yaml", "seed: 3\nlearning_rate: 1e-4   # (PyYAML alone reads this as a string)\n"
             "payload_range: [1, 4]\nalgo: sac\ninit: null\n" + "".join(f"{k}: {json.dumps(v)}\n"
                                                                        for k, v in TINY.items())),
}


@pytest.mark.parametrize("kind", CONFIGS)
def test_a_config_file_reaches_the_run_config_whole_and_an_option_beats_it(kind, tmp_path, capsys):
    name, text = CONFIGS[kind]
    (tmp_path / name).write_text(text)
    assert cli.main(["--out", str(tmp_path / "run"), "--config", str(tmp_path / name), "--seed", "7",
                     "--no-progress"]) == 0, capsys.readouterr().err
    saved = json.loads((tmp_path / "run" / "config.json").read_text())
    expected = {**TrainConfig().to_dict(), **TINY, "learning_rate": 1e-4, "payload_range": [1.0, 4.0], "seed": 7}
    assert saved == expected and list(saved) == list(settings.NAMES)  # every setting, in the order of the fields
    # a resume takes the run's own settings: a config file is refused like any option
    assert cli.main(["--out", str(tmp_path / "run"), "--resume", "--steps", "40", "--config",
                     str(tmp_path / name)]) == 1
    assert "--config cannot be given with it" in capsys.readouterr().err


@pytest.mark.parametrize("name, text, message", [
    ("c.toml", "lerning_rate = 1e-4\nseed = 1\n", "unknown settings lerning_rate; known: algo, steps, seed, n_envs"),
    ("c.yaml", "train:\n  seed: 1\n", "unknown settings train; known: algo, steps"),
    ("c.toml", "gamma = 1.5\n", "gamma (--gamma) must be in [0, 1], got 1.5"),
    ("c.yaml", "learning_rate: -1e-3\n", "learning_rate (--learning-rate) must be in (0, 1], got -0.001"),
    ("c.toml", "net = []\n", "net (--net) must be a list of 1 to 16 layer sizes each in [1, 4096], got []"),
    ("c.toml", 'steps = "100"\n', "steps (--steps) must be in [1, 10**9], got '100' (not an integer)"),
    ("c.yaml", "n_envs: 2.5\n", "n_envs (--n-envs) must be in [1, 64], got 2.5 (not an integer)"),
    ("c.toml", "payload_range = [3, 1]\n",
     "payload_range (--payload-range) must be [lo, hi] with lo <= hi, each in [0, 100]"),
    ("c.yaml", "quick_eval: yes please\n", "quick_eval (--quick-eval) must be true or false, got 'yes please'"),
    ("c.toml", 'drive = "worn2"\n', "drive (--drive) must be one of ideal, industrial, worn, got 'worn2'"),
    ("c.toml", 'drive_range = "industrial"\n',
     "drive_range (--drive-range) must be none or one of industrial_train, industrial_wide, got 'industrial'"),
    ("c.toml", 'drive_range = "industrial_train"\n',
     "drive (--drive) must be the preset the drive range is drawn about ('industrial' for industrial_train"),
    ("c.toml", "seed = \n", "not valid TOML"),
    ("c.yaml", "- seed\n", "must be a table of settings (name = value), not a list"),
    ("c.json", "{}", "a config file is .toml, .yaml or .yml"),
])
def test_a_bad_config_file_is_refused_with_the_setting_and_its_bound_before_anything_is_created(
        name, text, message, tmp_path, capsys):
    (tmp_path / name).write_text(text)
    assert cli.main(["--out", str(tmp_path / "run"), "--config", str(tmp_path / name)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"scara-train: --config {tmp_path / name}: ") and message in err, err
    assert len(err.splitlines()) == 1 and [p.name for p in tmp_path.iterdir()] == [name]


def test_a_missing_config_file_is_named(tmp_path, capsys):
    assert cli.main(["--out", str(tmp_path / "run"), "--config", str(tmp_path / "none.toml")]) == 1
    assert f"--config {tmp_path / 'none.toml'}: cannot be read: No such file or directory" in capsys.readouterr().err


def test_the_config_json_of_the_shipped_policy_and_of_older_runs_still_load(tmp_path):
    shipped = ROOT / "scara_policies" / "residual-id" / "config.json"
    config = TrainConfig.from_run(shipped)
    written = json.loads(shipped.read_text())
    assert {k: v for k, v in config.to_dict().items() if k in written} == written  # every value it holds
    assert config.base == "inverse_dynamics" and "base" not in written  # trained before there was a choice
    older = {k: v for k, v in json.loads(shipped.read_text()).items() if k not in settings.LEGACY}
    (tmp_path / "config.json").write_text(json.dumps(older))
    assert TrainConfig.from_run(tmp_path / "config.json") == dataclasses.replace(
        config, **settings.LEGACY)  # what a run of an older scara-train trained with
    del older["gamma"]
    (tmp_path / "config.json").write_text(json.dumps(older))
    with pytest.raises(ValueError, match="config.json is damaged: it lacks gamma"):
        TrainConfig.from_run(tmp_path / "config.json")


def _n_updates(run: Path) -> int:
    """SB3's own count of gradient updates, from the JSON "data" entry of the kept model.zip (read without
    unpickling anything)."""
    import zipfile

    with zipfile.ZipFile(run / "model.zip") as z:
        return int(json.loads(z.read("data"))["_n_updates"])


def _train(tmp_path: Path, capsys, name: str, **given) -> tuple[Path, list[str]]:
    """A tiny run through the command line: its folder and the warning lines it printed."""
    tiny = {**TINY, "steps": 40, "learning_starts": 20, "eval_every": 20, "checkpoint_every": 20, **given}
    args = []
    for k, v in tiny.items():
        if isinstance(v, bool):
            args.append(settings.option(k) if v else settings.option(k).replace("--", "--no-", 1))
        else:
            args += [settings.option(k), ",".join(map(str, v)) if isinstance(v, list) else str(v)]
    out = tmp_path / name
    assert cli.main(["--out", str(out), "--no-progress", *args]) == 0
    return out, [line for line in capsys.readouterr().err.splitlines() if line.startswith("scara-train: warning:")]


def test_a_run_too_short_to_update_or_evaluate_says_so_and_does_what_it_says(tmp_path, capsys):
    # long enough: SB3 updates past learning_starts, evaluations at 0, 20, 40; no warning
    run, warned = _train(tmp_path, capsys, "ok")
    assert warned == [] and _n_updates(run) > 0
    assert [e["steps"] for e in json.loads((run / "eval.json").read_text())] == [0, 20, 40]
    # steps <= learning_starts and < eval_every: both said, and true of the run
    run, warned = _train(tmp_path, capsys, "short", learning_starts=40, eval_every=100)
    assert len(warned) == 2, warned
    assert "--steps 40 <= --learning-starts 40" in warned[0] and "no update" in warned[0]
    assert "--eval-every 100" in warned[1] and "the step-0 model" in warned[1]
    assert _n_updates(run) == 0
    assert [e["steps"] for e in json.loads((run / "eval.json").read_text())] == [0]
    assert json.loads((run / "summary.json").read_text())["best_step"] == 0
    # never evaluated: the kept model is the last one
    run, warned = _train(tmp_path, capsys, "last", eval_every=100, eval_at_start=False)
    assert len(warned) == 1 and "the last one, never evaluated" in warned[0], warned
    assert json.loads((run / "eval.json").read_text()) == [] and _n_updates(run) > 0


def test_the_warnings_follow_the_algorithm_and_a_resumed_runs_steps():
    assert settings.run_warnings(TrainConfig(algo="ppo", steps=100, learning_starts=1000, eval_every=50)) == []
    assert settings.run_warnings(TrainConfig(algo="td3", steps=100, learning_starts=100, eval_every=50))[0] \
        .startswith("--steps 100 <= --learning-starts 100")
    resumed = TrainConfig(steps=12_000, eval_every=5_000, learning_starts=10)
    assert settings.run_warnings(resumed, done=10_000) != [] and settings.run_warnings(resumed, done=9_000) == []
    assert "best so far" in settings.run_warnings(resumed, done=10_000)[0]


def test_help_says_what_a_short_run_does_and_which_env_it_trains(capsys):
    with pytest.raises(SystemExit):
        cli.parse_args(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "Scara-Residual-v0 on --base" in text and "makes no update" in text and "below --eval-every" in text


def test_a_runs_robot_time_is_its_training_seconds_plus_each_evaluations_whole_runs():
    import numpy as np

    from scara_gym.trajectory import random_path
    from scara_training.train import robot_seconds

    report_only = TrainConfig(eval_paths=0, eval_torque_delay=0.0)
    assert robot_seconds(report_only, 1000, 3) == 1000 * 0.01 + 3 * (40.0 + 5.0)  # the report's path: 40 s, 5 s hold
    one = TrainConfig(eval_paths=1, eval_torque_delay=0.0)
    first = random_path(np.random.default_rng(one.eval_path_seed))
    assert robot_seconds(one, 0, 2) == 2 * (45.0 + first.duration + 5.0)
    assert robot_seconds(TrainConfig(eval_paths=0, eval_torque_delay=0.003), 0, 1) == 2 * 45.0  # + the delayed one
