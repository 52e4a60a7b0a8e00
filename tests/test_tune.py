"""scara-tune (the ray extra): a search file is checked before Ray starts; a tiny search on a local Ray writes the
best trial's settings as a config that scara-train reads and trains again to the same evaluations."""

import json
import re
import sys
from pathlib import Path

import pytest

from scara_training import cli as train_cli
from scara_training import config as settings
from scara_training.tune import cli
from scara_training.tune.space import read_space

ROOT = Path(__file__).resolve().parents[1]
TINY_TRAIN = """[train]
steps = 160
learning_starts = 50
eval_every = 80
checkpoint_every = 80
quick_eval = true
n_train_paths = 1
window = 0.5
buffer_size = 1000
batch_size = 16
net = [8]
"""
SEARCH = """[search]
learning_rate = { loguniform = [1e-4, 1e-2] }
history = { choice = [0, 2] }
"""


def _space(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "space.toml"
    path.write_text(text)
    return path


def test_the_shipped_search_file_reads():
    space = read_space(ROOT / "scara_training" / "tune" / "residual.toml")
    assert set(space.search) == {"learning_rate", "position_scale", "history", "residual_scale"}  # the knobs
    assert space.config({"residual_scale": [0.05, 0.05, 0.2, 0.05]}).residual_scale == (0.05, 0.05, 0.2, 0.05)
    assert space.config({name: values[0] for name, (_, values) in space.search.items()}).steps == space.steps


@pytest.mark.parametrize("text, words", [
    (TINY_TRAIN, "[search] names no setting"),
    (TINY_TRAIN + "[search]\nlearing_rate = { uniform = [0.1, 0.2] }\n", "[search] learing_rate: not a scara-train"),
    (TINY_TRAIN + "[search]\nlearning_rate = { loguniform = [0, 1e-3] }\n", "lo < hi and lo > 0"),
    (TINY_TRAIN + "[search]\nlearning_rate = { normal = [0, 1] }\n", "must be one of"),
    (TINY_TRAIN + "[search]\nhistory = { choice = [0, 99] }\n", "history (--history) must be in"),
    (TINY_TRAIN + "[search]\nsteps = { choice = [100] }\n", "steps both in [train] and [search]"),
    ("[train]\nstep = 3\n" + SEARCH, "unknown settings step"),
    (TINY_TRAIN + SEARCH + "[tune]\nsamples = 0\n", "[tune] samples must be a whole number in [1, 10**4]"),
    (TINY_TRAIN + SEARCH + "[tune]\nasha = 1\n", "[tune]: unknown keys asha"),
    (TINY_TRAIN + SEARCH + "[searh]\n", "unknown tables searh"),
])
def test_a_bad_search_file_is_refused_before_ray_starts(text, words, tmp_path, capsys):
    path = _space(tmp_path, text)
    assert cli.main(["--space", str(path), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert f"--space {path}" in err and words in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow  # Ray Tune
def test_a_search_writes_the_best_trials_config_and_scara_train_reproduces_it(tmp_path, capsys):
    space = _space(tmp_path, TINY_TRAIN + SEARCH + "[tune]\nsamples = 2\ngrace_period = 80\nreduction_factor = 2\n")
    out = tmp_path / "tune"
    assert cli.main(["--space", str(space), "--out", str(out)]) == 0
    # the oracle: what scara-train recorded in each trial's run folder
    folders = sorted((out / "trials").iterdir())
    assert len(folders) == 2
    best_of = {f: min(e["mean_pos_rms_mm"] for e in json.loads((f / "eval.json").read_text())) for f in folders}
    best = min(best_of, key=best_of.get)
    trained = json.loads((best / "config.json").read_text())
    written = settings.read_file(out / "best.toml")
    assert written == {k: v for k, v in trained.items() if v is not None}
    trials = {t["folder"]: t for t in json.loads((out / "trials.json").read_text())}
    assert {Path(f): t["best"] for f, t in trials.items()} == best_of
    # scara-train --config best.toml trains the best trial again: its evaluations, number for number
    again = tmp_path / best.name
    assert train_cli.main(["--config", str(out / "best.toml"), "--out", str(again), "--no-progress"]) == 0
    evaluations = _evaluations(best)
    assert _evaluations(again)[:len(evaluations)] == evaluations


def _evaluations(folder: Path) -> list[dict]:
    """A run's eval.json without the wall times."""
    return [{k: v for k, v in e.items() if k != "wall_s"} for e in json.loads((folder / "eval.json").read_text())]


def test_without_ray_scara_tune_names_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # what an install without the ray extra has
    with pytest.raises(SystemExit) as exit_:
        cli.main(["--space", str(_space(tmp_path, TINY_TRAIN + SEARCH)), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err == "scara-tune: scara-tune needs ray, which this install lacks: " \
        "pip install 'scara-gym[ray]'\n"
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("search, words", [
    ("control_dt = { uniform = [0.01, 0.02] }", "control_dt is a number and must be in (0, 1] and a whole multiple"),
    ("train_torque_delay = { uniform = [0.0, 0.002] }", "train_torque_delay is a number and must be in [0, 0.05]"),
    ("history = { uniform = [0, 4] }", "history is an integer and must be in [0, 50]"),
    ("residual_scale = { uniform = [0.01, 0.1] }", "residual_scale is a list of 4 numbers"),
])
def test_a_range_whose_ends_are_valid_but_whose_draws_are_not_is_refused(search, words, tmp_path):
    """Both ends are valid settings (each refused alone below would be a different test): what a range draws
    between them (0.0137 s is no whole number of 1 ms steps, 1.48 no history) is not, so the range is refused."""
    text = TINY_TRAIN + f"[search]\n{search}\n"
    with pytest.raises(ValueError, match=re.escape(words) + r".*give the values to try as \{ choice"):
        read_space(_space(tmp_path, text))
    name, ends = search.split(" = ")[0], re.findall(r"[\d.]+", search)
    if name != "residual_scale":
        for end in ends:  # each end alone is a valid setting: only the draws between them are not
            read_space(_space(tmp_path, TINY_TRAIN + f"[search]\n{name} = {{ choice = [{end}] }}\n"))


@pytest.mark.slow  # Ray's own draws: the ray extra, which `make test-all` installs
def test_every_value_ray_draws_from_a_checked_range_is_a_valid_setting(tmp_path):
    """The oracle: TrainConfig itself, given each of Ray Tune's own draws (its samplers, not this project's
    reasoning), up to the bound's very end (learning_rate's 1, gamma's 0 and 1, window's 2000 s)."""
    from ray import tune

    text = TINY_TRAIN.replace("window = 0.5\n", "") + """[search]
learning_rate = { loguniform = [1e-4, 1.0] }
gamma = { uniform = [0.0, 1.0] }
window = { loguniform = [0.01, 2000.0] }
position_scale = { uniform = [1e-9, 10.0] }
"""
    space = read_space(_space(tmp_path, text))
    make = {"loguniform": tune.loguniform, "uniform": tune.uniform}
    draws = {name: make[kind](*values).sample(size=2000) for name, (kind, values) in space.search.items()}
    for i in range(2000):
        values = {name: float(d[i]) for name, d in draws.items()}
        config = space.config(values)
        for name, v in values.items():  # each draw is the setting (clamped into [lo, hi] by an ulp at most)
            assert getattr(config, name) == pytest.approx(v, rel=1e-15, abs=0)


@pytest.mark.slow  # Ray
def test_a_trial_larger_than_the_cluster_is_refused_before_the_search(tmp_path, capsys):
    """cpus_per_trial within its bound but above the cluster's CPUs: Ray Tune would wait for ever."""
    import ray

    ray.init(num_cpus=1, include_dashboard=False)
    try:
        for cpus in (2, 1.5):
            path = _space(tmp_path, TINY_TRAIN + SEARCH + f"[tune]\ncpus_per_trial = {cpus}\n")
            assert cli.main(["--space", str(path), "--out", str(tmp_path / "out")]) == 1
            err = capsys.readouterr().err
            assert f"[tune] cpus_per_trial {cpus:g} exceeds the cluster's 1 CPU(s)" in err, err
            assert not (tmp_path / "out").exists()
    finally:
        ray.shutdown()
