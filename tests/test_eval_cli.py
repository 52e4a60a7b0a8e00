"""scara-eval: files, figures, agreement with the baselines' rollouts, and bad input."""

import json
import shutil
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

import scara_baselines
import scara_policies
from scara_evals import cli
from scara_evals.metrics import metrics
from scara_evals.rollout import rollout
from scara_evals.scenarios import Scenario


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
                     "--workers", "1", "--quiet", "--no-figures", "--trust-pickle", "--env-id", "Scara-Track-v0"])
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
            "any code when loaded; pass --trust-pickle to load it anyway (only a file you trust), or give a " \
            "policy folder with policy.json (python -m scara_training.export FOLDER --trust-pickle)"
        assert not malicious.marker.exists() and not (tmp_path / "o").exists() and ran == []
    # with the flag SB3 loads it (the payload runs: this is the code path the flag opens) after a warning
    assert cli.main([*base, "--policy", str(evil), "--out", str(tmp_path / "o"), "--trust-pickle", "--env-id",
                     "Scara-Track-v0"]) == 0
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


@pytest.mark.parametrize("option, value", [("--workers", "0"), ("--workers", "-1"), ("--seeds", "0"),
                                           ("--seeds", "-2")])
def test_numeric_options_name_their_bound_before_any_work(option, value, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cli, "run_jobs", lambda *a, **k: pytest.fail("a job ran"))
    with pytest.raises(SystemExit) as exc:
        cli.main(["--controllers", "pd_gravity", "--ik", "none", option, value, "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    assert f"argument {option}: must be in [1, " in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_bad_policy_is_reported_before_any_baseline_runs(tmp_path, capsys, monkeypatch):
    ran = _no_jobs(monkeypatch)
    good = _tiny_sb3_model(tmp_path / "good.zip")
    (tmp_path / "broken.zip").write_bytes(b"not a model")
    code = cli.main(["--controllers", "pd_gravity,adaptive", "--policy", str(good), "--policy",
                     str(tmp_path / "broken.zip"), "--out", str(tmp_path / "o"), "--workers", "1", "--quiet",
                     "--trust-pickle", "--env-id", "Scara-Track-v0"])
    err = [line for line in capsys.readouterr().err.splitlines() if "warning: --trust-pickle" not in line]
    assert code == 1 and ran == []
    assert err[0].startswith(f"scara-eval: --policy {tmp_path / 'broken.zip'}: ") and len(err) == 1
    assert "not a readable stable-baselines3 model" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.zip", "good.zip"]


@pytest.mark.parametrize("make, match", [
    (lambda d: d.mkdir(), "is neither a policy folder (policy.json + policy.safetensors), a training run folder"),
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


def test_policies_with_the_same_file_name_get_distinct_rows_and_figures(tmp_path, short_path):
    a, b = _tiny_sb3_model(tmp_path / "a" / "ppo.zip"), _tiny_sb3_model(tmp_path / "b" / "ppo.zip")
    out = tmp_path / "ev"
    code = cli.main(["--controllers", "none", "--ik", "none", "--policy", str(a), "--policy", str(b), "--policy",
                     str(a), "--out", str(out), "--workers", "1", "--quiet", "--trust-pickle", "--env-id",
                     "Scara-Track-v0", "--path", short_path])
    assert code == 0
    rows = json.loads((out / "metrics.json").read_text())["scenarios"]["report"]
    assert sorted(r["name"] for r in rows) == ["a/ppo", "b/ppo"]  # the same file given twice runs once
    figures = [out / f"controller_{cli._file_name(label)}.png" for label in ("a/ppo", "b/ppo")]
    assert all(f.is_file() for f in figures) and figures[0] != figures[1]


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

    def interrupted(jobs, workers, progress=None, pool=None):
        gen = real(jobs, workers, progress, pool)
        yield next(gen)
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "run_jobs", interrupted)
    spec = cli.SCENARIOS["report"]
    # what is left on disk, not tracking: 1 s
    monkeypatch.setitem(cli.SCENARIOS, "report", replace(spec, env={**spec.env, "window": 1.0}))
    out = tmp_path / "ev"
    code = cli.main(["--controllers", "pd_gravity,inverse_dynamics", "--ik", "none", "--out", str(out),
                     "--workers", "1", "--quiet", "--no-figures"])
    assert code == 130
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def _table_lines(printed: str, scenario: str) -> list[str]:
    """The printed table of ``scenario``: its header and rows (up to the blank line after it)."""
    block = printed.split(f"== {scenario}:", 1)[1].split("\n\n", 1)[0]
    return block.splitlines()[1:]


#: A short scenario in which inverse dynamics leaves a 0.5 mm error bound within its first 0.3 s, adaptive does not.
TIGHT = Scenario("2 s of the report's path, terminated past 0.5 mm",
                 env={"payload_mass": 3.0, "max_position_error": 5e-4, "window": 2.0})


def test_a_run_that_ends_early_shows_why_when_and_starred_metrics(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(cli.SCENARIOS, "tight", TIGHT)
    out = tmp_path / "ev"
    assert cli.main(["--controllers", "inverse_dynamics,adaptive", "--ik", "none", "--scenarios", "tight",
                     "--out", str(out), "--workers", "1", "--quiet", "--no-figures"]) == 0
    rows = {m["name"]: m for m in json.loads((out / "metrics.json").read_text())["scenarios"]["tight"]}
    ended, full = rows["inverse_dynamics"], rows["adaptive"]
    assert ended["termination"] == "position_error" and ended["ended_early"] == 1.0
    assert ended["duration_s"] < 0.5 and ended["planned_duration_s"] == pytest.approx(2.0)
    assert full["termination"] == "" and full["duration_s"] == pytest.approx(full["planned_duration_s"])
    lines = _table_lines(capsys.readouterr().out, "tight")
    head, id_line, ad_line = lines[0], *(next(x for x in lines if x.startswith(n)) for n in ("inverse_dynamics",
                                                                                            "adaptive "))
    assert "end" in head and "sim s" in head and " n " not in head  # one run each: no count column
    assert f"position_error at {ended['duration_s']:.2f} s" in id_line
    assert f"{ended['duration_s']:.2f} / 2.00" in id_line and f"{ended['pos_rms_mm']:.4f}*" in id_line
    assert " ok " in ad_line and "2.00 / 2.00" in ad_line and "*" not in ad_line
    report = (out / "report.md").read_text()
    md_id = next(x for x in report.splitlines() if x.startswith("| inverse_dynamics |"))
    assert f"| position_error at {ended['duration_s']:.2f} s | {ended['duration_s']:.2f} / 2.00 |" in md_id
    assert f"| {ended['pos_rms_mm']:.4f}* |" in md_id
    assert "| adaptive | ok | 2.00 / 2.00 |" in report and "`*` ended early (see `end`)" in report


def test_random_gives_one_row_per_controller_the_mean_of_its_paths(tmp_path, capsys, monkeypatch):
    spec = cli.SCENARIOS["random"]
    # the same paths and payloads, 1 s of each
    monkeypatch.setitem(cli.SCENARIOS, "random", replace(spec, env={**spec.env, "window": 1.0}))
    out = tmp_path / "ev"
    assert cli.main(["--controllers", "pd_gravity,inverse_dynamics", "--ik", "none", "--scenarios", "random",
                     "--seeds", "3", "--out", str(out), "--workers", "1", "--quiet", "--no-figures"]) == 0
    runs = json.loads((out / "metrics.json").read_text())["scenarios"]["random"]
    lines = _table_lines(capsys.readouterr().out, "random")
    report = (out / "report.md").read_text().split("## Scenario `random`", 1)[1]
    for name in ("pd_gravity", "inverse_dynamics"):
        paths = [m for m in runs if m["name"] == name]
        assert sorted(m["seed"] for m in paths) == [0, 1, 2] and len({m["payload_mass"] for m in paths}) == 3
        rms = sorted(m["pos_rms_mm"] for m in paths)
        mean = sum(rms) / 3
        printed = [x for x in lines if x.split()[0] == name]
        assert len(printed) == 1 and printed[0].split()[1] == "3"  # one row, n = 3
        assert f"{mean:.4f} {rms[1]:.4f} [{rms[0]:.4f}–{rms[2]:.4f}]" in " ".join(printed[0].split())
        md = [x for x in report.splitlines() if x.startswith(f"| {name} |")]
        assert len(md) == 1 and md[0].startswith(f"| {name} | 3 | ok | 1.00 / 1.00 | {mean:.4f} |")
    csv_rows = [r for r in (out / "metrics.csv").read_text().splitlines()[1:] if ",random," in r]
    assert len(csv_rows) == 6  # the per-path rows stay in the files


def test_video_prints_its_playing_and_simulated_time_and_report_links_it(tmp_path, capsys, monkeypatch):
    import re

    import imageio.v3 as iio

    monkeypatch.setitem(cli.VIDEO, "env", {**cli.VIDEO["env"], "width": 160, "height": 128, "window": 1.0})
    monkeypatch.setitem(cli.SCENARIOS, "report", replace(cli.SCENARIOS["report"], env={**cli.SCENARIOS["report"].env,
                                                                                   "window": 1.0}))
    out = tmp_path / "ev"
    assert cli.main(["--controllers", "pd_gravity", "--ik", "none", "--video", "--out", str(out), "--workers", "1",
                     "--quiet", "--no-figures"]) == 0
    printed = capsys.readouterr().out
    frames = iio.imread(out / "video_pd_gravity.mp4", index=None).shape[0]
    match = re.search(r"video video_pd_gravity\.mp4: (\d+) frames at 25 fps = ([\d.]+) s of video, showing "
                      r"t = ([\d.]+)–([\d.]+) s simulated \(([\d.]+) s, ×([\d.]+) real time\)", printed)
    assert match, printed
    n, play, t0, t1, sim, speed = (float(g) for g in match.groups())
    assert n == frames == 26 and play == pytest.approx(frames / 25, abs=0.01)  # a frame per 40 ms step
    assert sim == pytest.approx(1.0) and t1 - t0 == pytest.approx(sim, abs=0.01)
    assert speed == pytest.approx(sim / play, abs=0.01)
    report = (out / "report.md").read_text()
    links = re.findall(r"\]\(([^)]+\.mp4)\)", report)
    assert links == ["video_pd_gravity.mp4"] and all((out / link).is_file() for link in links)
    assert "## Videos" in report and "26 frames at 25 fps" in report


def _row(name: str, seed: int, rms: float, condition: dict | None = None, termination: str = "",
         duration: float = 10.0) -> dict:
    return {"name": name, "scenario": "s", "condition": condition or {}, "seed": seed, "pos_rms_mm": rms,
            "payload_mass": 1.0 + seed, "termination": termination, "ended_early": float(termination != ""),
            "duration_s": duration, "planned_duration_s": 10.0}


def test_every_scenario_condition_is_one_row_and_a_sweeps_payloads_stay_apart():
    from scara_evals.scenarios import condition, jobs_for
    from scara_evals.tables import FOOTNOTE, scenario_table

    assert {repr(condition("sweep", r["env"])) for r in jobs_for("sweep", 2)} == \
        {f"{{'payload_mass': {p}}}" for p in cli.SCENARIOS["sweep"].payloads}
    assert all(condition(s, r["env"]) == {} for s in ("random", "report", "noisy") for r in jobs_for(s, 3))
    sweep = [_row(n, s, 1.0 + p + s, {"payload_mass": p}) for n in ("a", "b") for p in (0.0, 2.0) for s in (0, 1)]
    lines = scenario_table(sweep, markdown=False).splitlines()  # (rich: the header, a rule, a line per row)
    assert lines[0].split()[:3] == ["controller", "payload", "kg"] and len(lines) == 6
    assert set(lines[1]) <= {"─", " "} and len(lines[1]) >= len(lines[0]) - 5
    assert lines[2].split()[:5] == ["a", "0", "2", "ok", "10.00"] and "1.5000 1.5000 [1.0000–2.0000]" in \
        " ".join(lines[2].split())
    assert lines[5].split()[:3] == ["b", "2", "2"]
    # every column starts where its header does, in every row (a table, not words)
    starts = [lines[0].index(h) for h in ("controller", "payload kg", "n ", "end", "sim s")]
    assert all(row[i - 1] == " " and row[i] != " " for row in lines[2:] for i in starts[1:])
    # 2 of 3 runs ended early: counted, reasons named, the row's metrics starred, the footnote under the table
    runs = [_row("c", 0, 1.0), _row("c", 1, 5.0, termination="position_error", duration=2.6),
            _row("c", 2, 6.0, termination="diverged", duration=4.0)]
    text = scenario_table(runs)
    assert "| c | 3 | 2/3 ended early (diverged, position_error) | 5.53 / 10.00 | 4.0000* | 5.0000 [1.0000–6.0000]* |" \
        in text and text.endswith(FOOTNOTE)
    one = scenario_table([_row("d", 0, 2.0, termination="velocity", duration=2.6)])
    assert "| d | velocity at 2.60 s | 2.60 / 10.00 | 2.0000* |" in one


MY_LAW = '''
from dataclasses import dataclass

from scara_baselines.joint_space import PDGravity


@dataclass
class Stiffer(PDGravity):
    """PD + gravity at twice the default bandwidth."""

    omega: float = 60.0


def not_a_controller():
    return object()
'''


def test_a_users_controller_by_import_path_joins_the_table(tmp_path, short_path):
    (tmp_path / "mylaw.py").write_text(MY_LAW)
    res = subprocess.run([sys.executable, "-m", "scara_evals", "--controllers", "mylaw:Stiffer,pd_gravity", "--ik",
                          "none", "--no-figures", "--quiet", "--workers", "2", "--path", short_path, "--out", "ev"],
                         cwd=tmp_path,
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    rows = {r["name"]: r for r in json.loads((tmp_path / "ev" / "metrics.json").read_text())["scenarios"]["report"]}
    assert set(rows) == {"mylaw:Stiffer", "pd_gravity"}
    assert rows["mylaw:Stiffer"]["pos_rms_mm"] < rows["pd_gravity"]["pos_rms_mm"]  # a stiffer PD tracks closer
    assert "mylaw:Stiffer" in (tmp_path / "ev" / "report.md").read_text()


@pytest.mark.parametrize("spec, match", [
    ("mylaw:not_a_controller", "made a object, not a scara_baselines.Controller"),
    ("mylaw:Nope", "cannot be imported"), ("nosuchmodule:X", "cannot be imported"),
])
def test_a_bad_import_path_is_refused_before_anything_runs(spec, match, tmp_path):
    (tmp_path / "mylaw.py").write_text(MY_LAW)
    res = subprocess.run([sys.executable, "-m", "scara_evals", "--controllers", spec, "--ik", "none", "--out", "ev"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert res.returncode == 1 and match in res.stderr and not (tmp_path / "ev").exists()


def test_seeds_set_the_runs_of_multi_seed_scenarios_only(tmp_path):
    args = cli.parse_args(["--controllers", "pd_gravity", "--ik", "none", "--scenarios", "report,random,sweep",
                           "--seeds", "4", "--out", str(tmp_path / "ev")])
    runs = {}
    for job in cli.prepare(args).jobs:
        runs[job.scenario] = runs.get(job.scenario, 0) + 1
    assert runs == {"report": 1, "random": 4, "sweep": len(cli.SCENARIOS["sweep"].payloads)}


def test_the_plan_is_one_rollout_per_controller_and_scenario_whatever_the_workers():
    """A scenario's runs of one controller or policy are one vector rollout (one run: the single env); every IK job
    a unit of its own; each job once; and nothing of it depends on a timed constant or the number of workers."""
    from scara_baselines.clik import ALGORITHMS
    from scara_evals.runner import Job, plan, unit_size

    ctrl = [Job("controller", n, scenario="report", env={"payload_mass": 3.0}) for n in scara_baselines.names()]
    others = [Job("ik", n) for n in ALGORITHMS] + [Job("policy", str(p), scenario="report") for p in
                                                   scara_policies.shipped().values()]
    assert plan(ctrl) == [[j] for j in ctrl]
    sweep = [Job("controller", n, scenario="sweep", env={"payload_mass": float(m)})
             for n in scara_baselines.names() for m in range(7)]
    assert plan(sweep) == [[j for j in sweep if j.name == n] for n in scara_baselines.names()]
    random = [Job("controller", n, scenario="random", seed=s, env={"trajectory": "random"})
              for n in scara_baselines.names() for s in range(5)]
    jobs = ctrl + sweep + random + others
    units = plan(jobs)
    assert sorted(id(j) for u in units for j in u) == sorted(id(j) for j in jobs)  # each job once
    assert all(len({(j.kind, j.name, j.scenario) for j in u}) == 1 for u in units)
    assert unit_size(plan(random)[0]) == 10.0 and unit_size(plan(sweep)[0]) == 7.0
    assert unit_size([others[0]]) == 0.0 < unit_size([others[-1]])  # an IK simulates no arm: it fills the tail
    folder = str(next(iter(scara_policies.shipped().values())))
    seeded = [Job("policy", folder, scenario="random", seed=s, env={"trajectory": "random"}) for s in range(4)]
    assert plan(seeded) == [seeded]  # one policy's runs of a scenario: one vector rollout
    trusted = [Job("policy", folder, scenario="random", seed=9, env={"trajectory": "random"}, trust_pickle=True)]
    assert plan(seeded + trusted) == [seeded, trusted]  # a different trust setting loads differently: its own unit


def test_a_policys_runs_as_the_arms_of_a_vector_env_log_what_each_single_env_run_logs():
    """rollout_policies: each arm its own copy of the policy (its episode state) and its own payload; the log of
    arm i is the single env's rollout of that policy, seed and payload, to the bit (compute time aside)."""
    from scara_evals.rollout import rollout, rollout_policies
    from scara_policies.loading import load_policy

    folder = scara_policies.SEEDS[0]
    kwargs = {"hold_time": 0.0, "window": 0.3, "trajectory": "random", "drive": "industrial"}
    seeds, payloads = [4, 5, 6], [1.5, 0.0, 4.0]
    env = load_policy(folder)[1]
    batch = rollout_policies([load_policy(folder)[0] for _ in seeds], seeds, "p",
                             [{"payload_mass": m} for m in payloads], **kwargs, **env)
    for seed, payload, log in zip(seeds, payloads, batch, strict=True):
        single = rollout(load_policy(folder)[0], seed=seed, name="p", reset_options={"payload_mass": payload},
                         **kwargs, **load_policy(folder)[1])
        assert log.payload_mass == payload == single.payload_mass
        for key in ("t", "q", "qd", "x", "x_ref", "error", "tau", "reward", "q_measured", "clipped", "saturated"):
            np.testing.assert_array_equal(getattr(log, key), getattr(single, key), err_msg=key)
        assert log.drive == single.drive and log.termination == single.termination
    assert not np.array_equal(batch[0].error, batch[1].error)  # (the arms ran their own paths)


def test_a_controller_in_the_single_env_logs_what_its_arm_of_a_vector_rollout_logs():
    """rollout() runs one controller arm in the single env: its log is the vector rollout's to the bit (the internal
    state too), but for the reward's last bit (math.exp against numpy's exp) and the measured compute time."""
    from scara_evals.rollout import rollout, rollout_batch

    kwargs = {"hold_time": 0.0, "window": 0.4, "payload_range": (1.0, 5.0), "position_noise": 1e-5}
    for name in ("inverse_dynamics", "adaptive"):
        single = rollout(scara_baselines.make(name), seed=3, **kwargs)
        (batch,) = rollout_batch(scara_baselines.make(name), [3], None, **kwargs)
        assert single.name == batch.name == name
        for field in ("t", "q", "qd", "x", "x_ref", "error", "tau", "clipped", "saturated", "carrying"):
            assert np.array_equal(getattr(single, field), getattr(batch, field)), (name, field)
        assert (single.payload_mass, single.termination, single.knot_times.tolist()) == \
            (batch.payload_mass, batch.termination, batch.knot_times.tolist())
        assert single.internal.keys() == batch.internal.keys()
        for key in single.internal:
            assert np.array_equal(single.internal[key], batch.internal[key]), (name, key)
        np.testing.assert_allclose(single.reward, batch.reward, rtol=1e-12, atol=0)
        assert single.compute_time.shape == batch.compute_time.shape and np.all(single.compute_time[1:] > 0)


def test_the_summary_keeps_the_scenarios_in_the_order_asked_not_the_order_they_finished():
    from scara_evals.runner import Job, summarise

    arrived = [{"job": Job("controller", "pd_gravity", scenario=s), "metrics": {"name": "pd_gravity"}}
               for s in ("heavy", "report", "nominal")]
    assert list(summarise(arrived, ["report", "nominal", "heavy"])["scenarios"]) == ["report", "nominal", "heavy"]
    assert list(summarise(arrived)["scenarios"]) == ["heavy", "report", "nominal"]


def test_drive_option_sets_every_run_on_a_preset():
    """--drive puts every run of every scenario on a preset ('ideal': none at all, so the runs are today's) and
    replaces a drive scenario's own; an unknown preset is refused by the parser; --seeds counts under a drive."""
    from scara_evals.scenarios import jobs_for

    assert all(r["env"]["drive"] == "worn" for r in jobs_for("random", 3, "worn"))
    assert jobs_for("report", None, "ideal") == jobs_for("report")
    assert "drive" not in jobs_for("industrial", None, "ideal")[0]["env"]
    assert jobs_for("industrial", None, "worn")[0]["env"]["drive"] == "worn"
    # a drive draws per seed: --seeds counts even on a single-seed scenario
    assert [r["seed"] for r in jobs_for("report", 4, "industrial")] == [0, 1, 2, 3]
    assert len(jobs_for("report", 4)) == 1
    with pytest.raises(SystemExit):
        cli.parse_args(["--drive", "rusty"])


def test_the_makefiles_drive_scenarios_are_the_packages():
    """make benchmark-drives runs scara_evals.scenarios.DRIVE_SCENARIOS, each a scenario on a preset or a named range
    of drives about one."""
    from pathlib import Path

    from scara_evals.scenarios import DRIVE_SCENARIOS, SCENARIOS

    makefile = (Path(__file__).resolve().parents[1] / "Makefile").read_text()
    (line,) = [x for x in makefile.splitlines() if x.startswith("DRIVE_SCENARIOS ?=")]
    assert tuple(line.split("=", 1)[1].strip().split(",")) == DRIVE_SCENARIOS
    from scara_gym.drive import RANGES

    assert all(SCENARIOS[s].env.get("drive") in ("industrial", "worn") or SCENARIOS[s].env.get("drive_range") in RANGES
               for s in DRIVE_SCENARIOS)
