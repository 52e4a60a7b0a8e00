"""scara-eval: files, figures, agreement with the baselines' rollouts, and bad input."""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

import scara_baselines
import scara_policies
from scara_evals import cli
from scara_evals.metrics import metrics
from scara_evals.rollout import rollout


def _tiny_sb3_model(path):
    from stable_baselines3 import PPO

    import scara_gym  # noqa: F401

    path.parent.mkdir(parents=True, exist_ok=True)
    PPO("MlpPolicy", "Scara-Track-v0", n_steps=64, batch_size=32, seed=0, device="cpu",
        policy_kwargs={"net_arch": [8]}).save(path)
    return path


def test_cli_writes_tables_files_and_figures(tmp_path, capsys):
    out = tmp_path / "ev"
    code = cli.main(["--controllers", "inverse_dynamics,robust", "--ik", "clik_inverse", "--out", str(out),
                     "--workers", "1", "--quiet"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "inverse_dynamics" in printed and "clik_inverse" in printed and "RMS ‖e‖ mm" in printed
    for name in ("metrics.json", "metrics.csv", "report.md", "compare_error.png", "manipulability.png",
                 "controller_inverse_dynamics.png", "controller_robust.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    data = json.loads((out / "metrics.json").read_text())
    row = next(m for m in data["scenarios"]["report"] if m["name"] == "inverse_dynamics")
    # the same rollout code as the baselines' tests: the numbers agree exactly
    direct = metrics(rollout(scara_baselines.make("inverse_dynamics"), seed=0, payload_mass=3.0))
    assert row["pos_rms_mm"] == direct["pos_rms_mm"] and row["pos_max_mm"] == direct["pos_max_mm"]
    assert 0.57 < row["steady_state_mm"] < 0.63  # the analytic gravity offset, the report's ≈ 0.6 mm
    ik = data["ik"][0]
    assert ik["name"] == "clik_inverse" and ik["pos_max_mm_during"] < 1e-2
    report = (out / "report.md").read_text()
    assert "| inverse_dynamics |" in report and "![compare_error](compare_error.png)" in report
    assert not list(tmp_path.glob(".*partial*"))


def test_python_module_entry_point_and_own_policy(tmp_path):
    # three lines of Python evaluate any callable
    log = rollout(lambda obs, info: np.zeros(4, dtype=np.float32), seed=0, hold_time=0.0, window=0.5)
    m = metrics(log)
    assert m["pos_max_mm"] > 100.0 and log.termination == "position_error"  # without torque the quill falls
    res = subprocess.run([sys.executable, "-m", "scara_evals", "--help"], capture_output=True, text=True)
    assert res.returncode == 0 and "--scenarios" in res.stdout


def test_sb3_policy_file_with_trust_pickle(tmp_path, capsys):
    path = _tiny_sb3_model(tmp_path / "ppo.zip")
    out = tmp_path / "ev"
    code = cli.main(["--controllers", "none", "--ik", "none", "--policy", str(path), "--out", str(out),
                     "--workers", "1", "--quiet", "--no-figures", "--trust-pickle"])
    assert code == 0
    data = json.loads((out / "metrics.json").read_text())
    assert data["scenarios"]["report"][0]["name"] == "ppo"
    assert f"warning: --trust-pickle: loading {path}, a pickle that can run any code" in capsys.readouterr().err


def _no_jobs(monkeypatch) -> list:
    """Replace the job runner: the policies are checked (and loaded) in prepare(), nothing is run."""
    ran: list = []
    monkeypatch.setattr(cli, "run_jobs", lambda jobs, *a, **k: ran.append(jobs) or iter(()))
    return ran


def test_a_crafted_sb3_zip_is_refused_unread_and_runs_only_with_trust_pickle(tmp_path, capsys, monkeypatch,
                                                                              malicious):
    ran = _no_jobs(monkeypatch)
    evil = malicious.sb3_zip(_tiny_sb3_model(tmp_path / "ppo.zip"), tmp_path / "evil.zip")
    run = tmp_path / "run"  # a run folder without policy.json: its model.zip is the pickle
    run.mkdir()
    (run / "config.json").write_text('{"algo": "ppo"}')
    (run / "model.zip").write_bytes(evil.read_bytes())
    base = ["--controllers", "none", "--ik", "none", "--workers", "1", "--quiet", "--no-figures"]
    for policy, what in ((evil, "it"), (run, "its model.zip")):
        assert cli.main([*base, "--policy", str(policy), "--out", str(tmp_path / "o")]) == 1
        err = capsys.readouterr().err.strip()
        assert err == f"scara-eval: --policy {policy}: {what} is a pickle (a stable-baselines3 zip), which can run " \
            "any code when it is loaded; pass --trust-pickle to load it anyway (only a file you trust), or give a " \
            "policy folder with policy.json (python -m scara_training.export)"
        assert not malicious.marker.exists() and not (tmp_path / "o").exists() and ran == []
    # with the flag SB3 loads it (the payload runs: this is the code path the flag opens) after a warning
    assert cli.main([*base, "--policy", str(evil), "--out", str(tmp_path / "o"), "--trust-pickle"]) == 0
    assert malicious.marker.read_text() == "this pickle ran code"
    assert "warning: --trust-pickle: loading" in capsys.readouterr().err and len(ran) == 1


def test_a_policy_folder_is_read_without_its_pickles(tmp_path, capsys, monkeypatch, malicious):
    ran = _no_jobs(monkeypatch)
    folder = tmp_path / "residual-id"
    shutil.copytree(scara_policies.SHIPPED["residual-id"], folder)
    malicious.sb3_zip(folder / "model.zip", tmp_path / "evil.zip")
    (tmp_path / "evil.zip").replace(folder / "model.zip")  # a crafted zip beside the safe files is never read
    assert cli.main(["--controllers", "none", "--ik", "none", "--policy", str(folder), "--out", str(tmp_path / "o"),
                     "--quiet"]) == 0
    assert not malicious.marker.exists() and [j.name for j in ran[0]] == [str(folder)]
    assert "warning" not in capsys.readouterr().err


@pytest.mark.parametrize("argv, match", [
    (["--controllers", "nope"], "--controllers: unknown controller 'nope'; valid: pd_gravity"),
    (["--scenarios", "mars"], "--scenarios: unknown scenario 'mars'; valid: report, nominal"),
    (["--ik", "clik_magic"], "--ik: unknown IK algorithm"),
    (["--policy", "/no/such/file.zip"], "--policy '/no/such/file.zip' does not exist"),
])
def test_bad_names_list_the_valid_ones(argv, match, tmp_path, capsys):
    assert cli.main(argv + ["--out", str(tmp_path / "x")]) == 1
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_opt_in_controllers_run_by_name_only(tmp_path):
    """``--controllers all`` is the default list; the opt-in baselines are valid names but not in it."""
    def planned(value: str) -> set[str]:
        args = cli.parse_args(["--controllers", value, "--ik", "none", "--out", str(tmp_path / value)])
        return {job.name for job in cli.prepare(args).jobs}

    every = planned("all")
    assert set(scara_baselines.names()) <= every and not every & set(scara_baselines.OPT_IN)
    assert planned(",".join(scara_baselines.OPT_IN)) == set(scara_baselines.OPT_IN)


@pytest.mark.parametrize("option, value", [("--workers", "0"), ("--workers", "-1"), ("--seeds", "0"),
                                           ("--seeds", "-2")])
def test_numeric_options_name_their_bound_before_any_work(option, value, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cli, "run_jobs", lambda *a, **k: pytest.fail("a job ran"))
    with pytest.raises(SystemExit) as exc:
        cli.main(["--controllers", "pd_gravity", "--ik", "none", option, value, "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    assert f"argument {option}: must be >= 1, got {value}" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_bad_policy_is_reported_before_any_baseline_runs(tmp_path, capsys, monkeypatch):
    ran = _no_jobs(monkeypatch)
    good = _tiny_sb3_model(tmp_path / "good.zip")
    (tmp_path / "broken.zip").write_bytes(b"not a model")
    code = cli.main(["--controllers", "pd_gravity,adaptive", "--policy", str(good), "--policy",
                     str(tmp_path / "broken.zip"), "--out", str(tmp_path / "o"), "--workers", "1", "--quiet",
                     "--trust-pickle"])
    err = [line for line in capsys.readouterr().err.splitlines() if "warning: --trust-pickle" not in line]
    assert code == 1 and ran == []
    assert err[0].startswith(f"scara-eval: --policy {tmp_path / 'broken.zip'}: ") and len(err) == 1
    assert "not a readable stable-baselines3 model" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.zip", "good.zip"]


@pytest.mark.parametrize("make, match", [
    (lambda d: d.mkdir(), "is neither a policy folder (policy.json + policy.safetensors) nor a training run folder"),
    (lambda d: (d.mkdir(), (d / "policy.json").write_text("{}")), "is not a policy folder: it has no "
                                                                   "policy.safetensors"),
])
def test_a_folder_that_is_no_policy_is_a_one_line_error(make, match, tmp_path, capsys):
    make(tmp_path / "p")
    assert cli.main(["--controllers", "none", "--ik", "none", "--policy", str(tmp_path / "p"), "--out",
                     str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1


def test_a_model_inside_a_training_run_folder_asks_for_the_folder(tmp_path, capsys):
    run = tmp_path / "runs" / "mine"
    for name in ("checkpoints/step-000000100/model.zip", "model.zip", "final.zip"):
        (run / name).parent.mkdir(parents=True, exist_ok=True)
        (run / name).write_bytes(b"whatever")
    (run / "config.json").write_text("{}")
    for name in ("model.zip", "final.zip", "checkpoints/step-000000100/model.zip"):
        code = cli.main(["--controllers", "none", "--ik", "none", "--policy", str(run / name), "--out",
                         str(tmp_path / "o")])
        err = capsys.readouterr().err
        assert code == 1 and f"pass the folder (--policy {run})" in err, err


def test_policies_with_the_same_file_name_get_distinct_rows_and_figures(tmp_path):
    a, b = _tiny_sb3_model(tmp_path / "a" / "ppo.zip"), _tiny_sb3_model(tmp_path / "b" / "ppo.zip")
    out = tmp_path / "ev"
    code = cli.main(["--controllers", "none", "--ik", "none", "--policy", str(a), "--policy", str(b), "--policy",
                     str(a), "--out", str(out), "--workers", "1", "--quiet", "--trust-pickle"])
    assert code == 0
    rows = json.loads((out / "metrics.json").read_text())["scenarios"]["report"]
    assert sorted(r["name"] for r in rows) == ["a/ppo", "b/ppo"]  # the same file given twice runs once
    assert (out / "controller_a_ppo.png").is_file() and (out / "controller_b_ppo.png").is_file()


def test_existing_folder_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "exists").mkdir()
    code = cli.main(["--out", str(tmp_path / "exists"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code != 0 and "exists" in err and len(err.splitlines()) == 1


def test_process_exit_code_for_bad_input(tmp_path):
    res = subprocess.run([sys.executable, "-m", "scara_evals", "--controllers", "nope", "--out", str(tmp_path / "o")],
                         capture_output=True, text=True)
    assert res.returncode != 0 and "valid:" in res.stderr


def test_interrupted_run_leaves_no_result_files(tmp_path, monkeypatch):
    real = cli.run_jobs

    def interrupted(jobs, workers, progress=None):
        gen = real(jobs, workers, progress)
        yield next(gen)
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "run_jobs", interrupted)
    out = tmp_path / "ev"
    code = cli.main(["--controllers", "pd_gravity,inverse_dynamics", "--ik", "none", "--out", str(out),
                     "--workers", "1", "--quiet", "--no-figures"])
    assert code == 130
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []
