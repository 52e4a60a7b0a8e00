"""Ray (the ray extra) on a local 2-CPU cluster: seeds trained as Ray tasks are the runs a plain scara-train writes,
an evaluation on Ray writes the local metrics.json but for its timings, and a task that dies once is retried to the
same results as its local counterpart; bad options are refused before anything is written."""

import json
import os
import sys
import zipfile
from pathlib import Path

import pytest
import ray_faults

from scara_evals import cli, on_ray
from scara_training import cli as train_cli
from scara_training import run_folder, seeds, train
from scara_training.seeds import parse_seeds

#: a tiny training: two evaluations (and checkpoints), at steps 80 and 160
TINY = ["--steps", "160", "--learning-starts", "50", "--eval-every", "80", "--checkpoint-every", "80", "--quick-eval",
        "--n-train-paths", "1", "--window", "0.5", "--buffer-size", "1000", "--batch-size", "16", "--net", "8",
        "--no-progress"]
#: a tiny evaluation: two controllers on the payload sweep (7 payloads), 1 s of the path each
EVAL = ["--controllers", "pd_gravity,inverse_dynamics", "--ik", "none", "--scenarios", "sweep", "--no-figures",
        "--quiet"]
#: what differs between two runs of the same evaluation: how long things took, and where and how it ran
TIMINGS = {"compute_mean_us", "compute_p99_us", "compute_budget_fraction", "elapsed_s"}
WHERE = {"out", "workers", "ray"}


@pytest.fixture(scope="module")
def faults(tmp_path_factory):
    """A local Ray of 2 CPUs for the module, its tasks wrapped by ray_faults (the workers import it: this folder is
    on the path they inherit); the folder where a test arms a task to die once."""
    folder = tmp_path_factory.mktemp("faults")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(Path(__file__).parent),
                                                              os.environ.get("PYTHONPATH")])))
        mp.setattr(seeds, "seed_task", ray_faults.dying_seed_task(folder, seeds.seed_task))
        mp.setattr(on_ray, "unit_task", ray_faults.dying_unit_task(folder, on_ray.unit_task))
        import ray  # here, not at the top: the file's fast tests run without the ray extra (`make test`)

        ray.init(num_cpus=2, include_dashboard=False)
        try:
            yield folder
        finally:
            ray.shutdown()


@pytest.fixture(scope="module")
def plain(tmp_path_factory) -> Path:
    """The oracle: seeds 0 and 1 trained by plain ``scara-train --out .../seed-K --seed K`` in this process."""
    root = tmp_path_factory.mktemp("plain")
    for seed in (0, 1):
        assert train_cli.main(["--out", str(root / f"seed-{seed}"), "--seed", str(seed), *TINY]) == 0
    return root


def _files(folder: Path) -> list[str]:
    """The files of a run folder; TensorBoard's event files of SB3 by their folder (their names hold a time)."""
    names = []
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder)
        if p.is_file():
            names.append(str(rel.parent / "events") if rel.parts[:2] == ("tb", "run_1") else str(rel))
    return names


def _without(path: Path, keys: set[str]):
    """A JSON file's object (or list of objects) without ``keys``."""
    data = json.loads(path.read_text())
    if isinstance(data, list):
        return [{k: v for k, v in d.items() if k not in keys} for d in data]
    return {k: v for k, v in data.items() if k not in keys}


def assert_same_run(a: Path, b: Path) -> None:
    """Two run folders hold the same files, the same model bits (the safe files; the networks and optimisers of
    the SB3 zips) and the same records apart from wall times and the times files were written."""
    assert _files(a) == _files(b)
    for name in ("policy.safetensors", "policy.json", "config.json"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    for name in ("model.zip", "final.zip"):
        za, zb = zipfile.ZipFile(a / name), zipfile.ZipFile(b / name)
        members = [n for n in za.namelist() if n.endswith(".pth")]
        assert members and all(za.read(n) == zb.read(n) for n in members), name
    assert _without(a / "eval.json", {"wall_s"}) == _without(b / "eval.json", {"wall_s"})
    timings = {"wall_s", "profile_s"}
    assert _without(a / "summary.json", timings) == _without(b / "summary.json", timings)
    # the SHA-256 of the files that hold a time (the zips: when written; eval.json: wall_s) differ, and so does the
    # signature over them; each folder's signature is checked against its own files instead
    untimed = {"written", "signature"}
    state_a, state_b = _without(a / "state.json", untimed), _without(b / "state.json", untimed)
    for state in (state_a, state_b):
        state["sha256"] = {k: v for k, v in state["sha256"].items() if not k.endswith(".zip") and k != "eval.json"}
    assert state_a == state_b
    for folder in (a, b):
        state = json.loads((folder / "state.json").read_text())
        sums = run_folder.trusted_sums(state)
        assert sums and all(run_folder.sha256_file(folder / state["checkpoint"] / name) == h
                            for name, h in sums.items()), folder


@pytest.mark.slow  # Ray or real training
def test_seeds_on_ray_are_the_runs_plain_scara_train_writes(faults, plain, tmp_path, capsys):
    assert train_cli.main(["--out", str(tmp_path / "x"), "--seeds", "0-1", "--ray", *TINY]) == 0
    assert sorted(p.name for p in (tmp_path / "x").iterdir()) == ["seed-0", "seed-1"]
    for seed in (0, 1):
        assert_same_run(tmp_path / "x" / f"seed-{seed}", plain / f"seed-{seed}")
    summaries = json.loads(capsys.readouterr().out)
    assert sorted(summaries) == ["seed-0", "seed-1"] and all(s["complete"] for s in summaries.values())


@pytest.mark.slow  # Ray or real training
def test_seeds_here_are_the_runs_plain_scara_train_writes_and_need_no_ray(plain, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # what an install without the ray extra has
    assert train_cli.main(["--out", str(tmp_path / "x"), "--seeds", "0,1", *TINY]) == 0
    for seed in (0, 1):
        assert_same_run(tmp_path / "x" / f"seed-{seed}", plain / f"seed-{seed}")


@pytest.mark.slow  # Ray or real training
def test_a_seed_whose_worker_dies_is_retried_from_its_last_checkpoint(faults, plain, tmp_path):
    (faults / "seed-0.die").write_text("")  # dies as it starts: nothing written yet
    (faults / "seed-1.die").write_text("80")  # dies once the checkpoint of step 80 is written
    assert train_cli.main(["--out", str(tmp_path / "x"), "--seeds", "0-1", "--ray", *TINY]) == 0
    assert not list(faults.iterdir())  # both died once
    assert_same_run(tmp_path / "x" / "seed-0", plain / "seed-0")
    # the oracle of seed 1: a local run that ends abruptly once that checkpoint is written, then resumed
    oracle = tmp_path / "oracle" / "seed-1"  # (a run folder's name is its policy's)
    config = train_cli.new_config(train_cli.parse_args(["--out", str(oracle), "--seed", "1", *TINY]))
    with pytest.raises(Killed):
        train.train(config, oracle, progress=False, on_evaluation=_killed_at(80))
    assert not (oracle / "summary.json").exists()
    assert train_cli.main(["--out", str(oracle), "--resume", "--no-progress"]) == 0
    assert_same_run(tmp_path / "x" / "seed-1", oracle)


class Killed(Exception):
    """The end of a process, as far as its run folder can tell: nothing more is written."""


def _killed_at(step: int):
    def hook(evaluation: dict) -> None:
        if evaluation["steps"] >= step:
            raise Killed

    return hook


@pytest.fixture(scope="module")
def tiny_sweep():
    """The sweep's runs cut to 1 s each (jobs are data: the Ray tasks run them as the driver planned them)."""
    real = cli.jobs_for
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(cli, "jobs_for", lambda scenario, seeds=None, drive=None, path=None: [
            {**r, "env": {**r["env"], "window": 1.0}} for r in real(scenario, seeds, drive, path)])
        yield


@pytest.fixture(scope="module")
def local_eval(tiny_sweep, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("eval") / "local"
    assert cli.main([*EVAL, "--workers", "1", "--out", str(out)]) == 0
    return out


def _metrics_text(folder: Path) -> str:
    """metrics.json without its timings and the arguments that say where it ran, as JSON text."""
    def strip(obj):
        if isinstance(obj, dict):
            return {k: strip(v) for k, v in obj.items() if k not in TIMINGS}
        return [strip(v) for v in obj] if isinstance(obj, list) else obj

    data = strip(json.loads((folder / "metrics.json").read_text()))
    data["args"] = {k: v for k, v in data["args"].items() if k not in WHERE}
    return json.dumps(data, indent=1)


@pytest.mark.slow  # Ray or real training
def test_an_evaluation_on_ray_writes_the_local_metrics(faults, tiny_sweep, local_eval, tmp_path):
    assert cli.main([*EVAL, "--ray", "--out", str(tmp_path / "ray")]) == 0
    assert _metrics_text(tmp_path / "ray") == _metrics_text(local_eval)
    assert len(json.loads((local_eval / "metrics.json").read_text())["scenarios"]["sweep"]) == 14
    assert json.loads((tmp_path / "ray" / "metrics.json").read_text())["args"]["ray"] == ""


@pytest.mark.slow  # Ray or real training
def test_an_evaluation_task_that_dies_is_retried(faults, tiny_sweep, local_eval, tmp_path):
    (faults / "unit-0.die").write_text("")
    assert cli.main([*EVAL, "--ray", "--out", str(tmp_path / "ray")]) == 0
    assert not list(faults.iterdir())
    assert _metrics_text(tmp_path / "ray") == _metrics_text(local_eval)


def test_seeds_syntax():
    assert parse_seeds("0-4") == (0, 1, 2, 3, 4)
    assert parse_seeds("0,2,5") == (0, 2, 5)
    assert parse_seeds("7, 0-1") == (7, 0, 1)
    for bad, words in [("3-1", "ends below its start"), ("x", "neither a seed"), ("", "neither a seed"),
                       ("1,1", "given twice"), ("-1", "neither a seed"), ("0-5000", "more than"),
                       (str(2**32), "must be in")]:
        with pytest.raises(ValueError, match=f"--seeds {bad}: .*{words}"):
            parse_seeds(bad)


@pytest.mark.parametrize("options, words", [
    (["--seeds", "3-1"], "argument --seeds: the range 3-1 ends below its start"),
    (["--seeds", "x"], "argument --seeds: 'x' is neither a seed nor a range"),
    (["--seeds", "0-1", "--ray", "--cpus-per-run", "0"], "argument --cpus-per-run: must be > 0"),
    *[(["--seeds", "0-1", "--ray", "--cpus-per-run", bad], "argument --cpus-per-run: must be > 0 and at most 1024")
      for bad in ("1024.5", "1e308", "inf", "nan", "-1")],
    (["--seeds", "0-1", "--seed", "3"], "--seed and --seeds: give one"),
    (["--ray"], "--ray trains the seeds of --seeds"),
    (["--seeds", "0-1", "--cpus-per-run", "2"], "--cpus-per-run is the CPUs of a Ray task: give --ray too"),
])
def test_bad_seed_options_exit_2_before_anything_is_written(options, words, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        train_cli.main(["--out", str(tmp_path / "r"), *options, *TINY])
    assert exit_.value.code == 2 and words in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


@pytest.mark.slow  # Ray or real training
def test_seeds_into_a_taken_folder_are_refused_before_any_is_trained(plain, tmp_path, capsys):
    assert train_cli.main(["--out", str(plain), "--seeds", "1-2", *TINY]) == 1
    assert f"{plain / 'seed-1'} already holds a run" in capsys.readouterr().err
    assert not (plain / "seed-2").exists()


def test_a_ray_option_without_ray_names_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # what an install without the ray extra has
    for main, argv in [(train_cli.main, ["--out", str(tmp_path / "r"), "--seeds", "0-1", "--ray", *TINY]),
                       (cli.main, [*EVAL, "--ray", "--out", str(tmp_path / "e")])]:
        with pytest.raises(SystemExit) as exit_:
            main(argv)
        err = capsys.readouterr().err
        assert exit_.value.code == 2 and err.count("\n") == 1 and "pip install 'scara-gym[ray]'" in err, err
    assert not list(tmp_path.iterdir())
