"""Statistics over seeds: rliable's IQM, stratified bootstrap intervals and probability of improvement, reproduced
exactly; and ``scara-eval --method`` putting them in metrics.json, report.md and a figure."""

import json
import shutil
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("rliable")

from rliable import library as rly  # noqa: E402
from rliable import metrics as rlm  # noqa: E402

import scara_policies  # noqa: E402
from scara_evals import cli  # noqa: E402
from scara_evals import statistics as st  # noqa: E402


def _rliable_aggregates(scores):
    return np.array([rlm.aggregate_iqm(scores), rlm.aggregate_median(scores), rlm.aggregate_mean(scores)])


def test_the_iqm_of_a_uniform_grid_is_the_mean_of_its_middle_half():
    errors = np.arange(1.0, 17.0).reshape(4, 4)  # 16 values: the IQM drops 1..4 and 13..16, the mean of 5..12
    out = st.interval_estimates(errors, reps=200)
    assert out["iqm"] == 8.5 and out["mean"] == 8.5 and out["n_runs"] == 4 and out["n_tasks"] == 4
    assert out["median"] == np.median(errors.mean(axis=0)) == 8.5  # the median over tasks of the runs' means
    for name in st.AGGREGATES:
        assert out[f"{name}_ci_low"] <= out[name] <= out[f"{name}_ci_high"]


def test_the_intervals_are_rliables_own_to_the_bit_and_leave_the_global_rng_as_it_was():
    errors = np.random.default_rng(3).lognormal(size=(3, 5))
    np.random.seed(123)  # noqa: NPY002 - the global state a caller had
    before = np.random.get_state()  # noqa: NPY002
    ours = st.interval_estimates(errors)
    after = np.random.get_state()  # noqa: NPY002
    assert all(np.array_equal(a, b) for a, b in zip(before[1:3], after[1:3], strict=True))
    np.random.seed(st.SEED)  # noqa: NPY002 - what rliable's bootstrap draws from
    point, interval = rly.get_interval_estimates({"x": errors}, _rliable_aggregates, reps=st.REPS,
                                                 confidence_interval_size=st.CONFIDENCE, task_bootstrap=True)
    for i, name in enumerate(st.AGGREGATES):
        assert ours[name] == point["x"][i]
        assert (ours[f"{name}_ci_low"], ours[f"{name}_ci_high"]) == (interval["x"][0, i], interval["x"][1, i])
    assert st.interval_estimates(errors) == ours  # seeded: the same run gives the same numbers


def test_a_method_of_one_run_gets_an_interval_over_the_tasks_only():
    one = np.array([[1.0, 2.0, 3.0, 4.0, 5.0]])
    out = st.interval_estimates(one, reps=500)
    assert out["n_runs"] == 1 and out["iqm_ci_low"] < out["iqm"] < out["iqm_ci_high"]
    flat = st.interval_estimates(np.full((1, 5), 2.5), reps=100)  # the same on every task: nothing to resample
    assert flat["iqm_ci_low"] == flat["iqm"] == flat["iqm_ci_high"] == 2.5


def test_the_pair_count_is_rliables_probability_of_improvement_to_the_bit():
    rng = np.random.default_rng(1)
    for _ in range(200):
        x = rng.integers(0, 4, size=(rng.integers(1, 6), 6)).astype(float)  # small integers: many ties
        y = x.copy() if rng.random() < 0.2 else rng.integers(0, 4, size=(rng.integers(1, 6), 6)).astype(float)
        assert st.probability_of_improvement(x, y) == rlm.probability_of_improvement(x, y)


def test_lower_error_everywhere_is_probability_one_identical_is_one_half():
    rng = np.random.default_rng(2)
    a = rng.uniform(0.1, 0.9, size=(3, 4))
    b = a + rng.uniform(1.0, 2.0, size=(3, 4))  # every run of b worse than every run of a on every task
    better = st.probability_of_lower_error(a, b, reps=300)
    assert better == {"probability": 1.0, "ci_low": 1.0, "ci_high": 1.0}
    assert st.probability_of_lower_error(b, a, reps=300)["probability"] == 0.0
    same = st.probability_of_lower_error(a, a.copy(), reps=300)
    assert same["probability"] == 0.5 and same["ci_low"] <= 0.5 <= same["ci_high"]
    c = rng.uniform(0.0, 3.0, size=(2, 4))
    assert (st.probability_of_lower_error(a, c, reps=10)["probability"]
            + st.probability_of_lower_error(c, a, reps=10)["probability"]) == pytest.approx(1.0, abs=1e-15)


def test_the_improvement_interval_is_rliables_bootstrap_of_its_own_function():
    rng = np.random.default_rng(4)
    a, b = rng.lognormal(size=(3, 4)), rng.lognormal(size=(1, 4))
    ours = st.probability_of_lower_error(a, b, reps=200)
    np.random.seed(st.SEED)  # noqa: NPY002
    _, interval = rly.get_interval_estimates({"ab": [-a, -b]}, rlm.probability_of_improvement, reps=200)
    assert (ours["ci_low"], ours["ci_high"]) == (interval["ab"][0, 0], interval["ab"][1, 0])
    c = b * rng.uniform(0.5, 1.5, size=b.shape)
    one = st.probability_of_lower_error(b, c)  # one run each: not bootstrapped, the interval is the point
    np.random.seed(st.SEED)  # noqa: NPY002 - and that is what rliable's bootstrap gives
    _, interval = rly.get_interval_estimates({"ab": [-b, -c]}, rlm.probability_of_improvement, reps=20)
    assert one["ci_low"] == one["probability"] == one["ci_high"] == interval["ab"][0, 0] == interval["ab"][1, 0]


def _rows(name, values, method=None, condition=None):
    """Metric rows of one run: a value per seed."""
    extra = {"method": method[0], "run": method[1]} if method else {}
    return [{"name": name, "seed": s, "condition": condition or {}, "pos_rms_mm": v, "termination": "", **extra}
            for s, v in enumerate(values)]


def test_scenario_rows_become_runs_by_tasks_matrices_and_pairs():
    rows = (_rows("learned[0]", [1.0, 2.0, 3.0], ("learned", 0)) + _rows("learned[1]", [1.5, 2.5, 3.5], ("learned", 1))
            + _rows("pd", [5.0, 6.0, 7.0]) + _rows("id", [0.5, 0.6, 0.7]))
    matrices, tasks, _ = st.score_matrices(rows)
    assert tasks == [("", 0), ("", 1), ("", 2)]
    assert matrices["learned"].shape == (2, 3) and matrices["pd"].shape == (1, 3)
    stats = st.scenario_statistics(rows, first=["learned"], reps=100)
    assert list(stats["methods"]) == ["learned", "id", "pd"] and stats["methods"]["learned"]["runs"] == \
        ["learned[0]", "learned[1]"]
    assert [(c["a"], c["b"]) for c in stats["probability_of_improvement"]] == [("learned", "id"), ("learned", "pd")]
    by_pair = {(c["a"], c["b"]): c["probability"] for c in stats["probability_of_improvement"]}
    assert by_pair[("learned", "pd")] == 1.0 and by_pair[("learned", "id")] == 0.0
    alone = st.scenario_statistics([r for r in rows if r["name"] != "id"], first=["learned"], reps=100)
    assert alone["methods"]["learned"] == stats["methods"]["learned"]  # an interval does not depend on the others
    assert st.pairs(["a", "b", "c"]) == [("a", "b"), ("a", "c"), ("b", "c")]
    assert st.scenario_statistics(_rows("pd", [5.0]) + _rows("id", [1.0])) is None  # one task: nothing to bootstrap
    with pytest.raises(ValueError, match="method id: no run on seed=2"):
        st.score_matrices(rows[:-1])
    text = st.method_table(stats, markdown=False)
    assert "IQM mm [95% CI]" in text and "learned" in text.splitlines()[2]  # (rich: the header, a rule, the rows)


@pytest.fixture
def short_random(monkeypatch):
    spec = cli.SCENARIOS["random"]
    # the same paths and payloads, 1 s of each
    monkeypatch.setitem(cli.SCENARIOS, "random", replace(spec, env={**spec.env, "window": 1.0}))


def test_cli_method_of_two_runs_beside_a_controller_writes_statistics_table_and_figure(tmp_path, short_random):
    runs = [tmp_path / f"seed{k}" for k in (0, 1)]
    for run in runs:
        shutil.copytree(scara_policies.SHIPPED["residual-id"], run)
    out = tmp_path / "ev"
    assert cli.main(["--controllers", "pd_gravity", "--ik", "none", "--scenarios", "random", "--seeds", "3",
                     "--method", f"resid={runs[0]},{runs[1]}", "--out", str(out), "--workers", "1", "--quiet"]) == 0
    data = json.loads((out / "metrics.json").read_text())
    rows = data["scenarios"]["random"]
    mine = sorted((m for m in rows if m.get("method") == "resid"), key=lambda m: (m["run"], m["seed"]))
    assert [(m["name"], m["run"], m["seed"]) for m in mine] == [(f"resid[{k}]", k, s) for k in (0, 1) for s in range(3)]
    pd_rows = {m["seed"]: m for m in rows if m["name"] == "pd_gravity"}
    assert all(m["payload_mass"] == pd_rows[m["seed"]]["payload_mass"] for m in mine)  # the same held-out tasks
    stats = data["statistics"]["random"]
    resid, pd = stats["methods"]["resid"], stats["methods"]["pd_gravity"]
    assert (resid["n_runs"], resid["n_tasks"], pd["n_runs"], pd["n_tasks"]) == (2, 3, 1, 3)
    assert resid["runs"] == ["resid[0]", "resid[1]"] and stats["tasks"] == ["seed=0", "seed=1", "seed=2"]
    errors = np.array([[m["pos_rms_mm"] for m in mine if m["run"] == k] for k in (0, 1)])
    assert resid == {**st.interval_estimates(errors), "runs": resid["runs"], "n_ended_early": 0}
    (pair,) = stats["probability_of_improvement"]
    assert (pair["a"], pair["b"]) == ("resid", "pd_gravity") and 0.0 <= pair["probability"] <= 1.0
    report = (out / "report.md").read_text()
    section = report.split("## Statistics over seeds", 1)[1].split("\n## ", 1)[0]
    assert "### `random`: runs × tasks" in section  # the first section, before the scenarios' tables
    assert f"| resid | 2 | 3 | {resid['iqm']:.4f} [{resid['iqm_ci_low']:.4f}–{resid['iqm_ci_high']:.4f}] |" in section
    assert "| pd_gravity | 1 | 3 |" in section and "| resid | pd_gravity |" in section
    assert "![statistics_random](statistics_random.png)" in section and (out / "statistics_random.png").is_file()
    assert "statistics_random" not in report.split("## Figures", 1)[1]  # shown once, in its section


@pytest.mark.parametrize("spec, match", [
    ("resid", "expected NAME=PATH[,PATH...]"),
    ("bad name={p}", "expected NAME=PATH[,PATH...]"),
    ("pd_gravity={p}", "--method pd_gravity: the name is taken"),
    ("residual-id={p}", "--method residual-id: the name is taken"),  # (a shipped policy that runs on its own)
    ("resid={p},{p}/", "is already a run of --method resid; a run belongs to one method"),
    ("resid={shipped}", "is already a --policy or a shipped policy in --controllers; a run belongs to one method"),
])
def test_a_bad_method_is_a_one_line_error_before_any_run(spec, match, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cli, "run_jobs", lambda *a, **k: pytest.fail("a job ran"))
    run = tmp_path / "run"
    shutil.copytree(scara_policies.SHIPPED["residual-id"], run)
    argv = ["--controllers", "residual-id", "--ik", "none", "--out", str(tmp_path / "o"), "--quiet",
            "--method", spec.format(p=run, shipped=scara_policies.SHIPPED["residual-id"])]
    assert cli.main(argv) == 1
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1 and not (tmp_path / "o").exists()


def test_without_rliable_method_is_refused_and_other_scenarios_get_a_note(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(st, "available", lambda: False)
    monkeypatch.setattr(cli, "run_jobs", lambda *a, **k: pytest.fail("a job ran"))
    run = tmp_path / "run"
    shutil.copytree(scara_policies.SHIPPED["residual-id"], run)
    assert cli.main(["--controllers", "none", "--ik", "none", "--method", f"m={run}", "--out", str(tmp_path / "o"),
                     "--quiet"]) == 1
    assert "--method needs rliable for its statistics: pip install 'scara-gym[stats]'" in capsys.readouterr().err
    summary = {"scenarios": {"random": _rows("pd", [1.0, 2.0]), "report": _rows("pd", [1.0])}}
    cli.add_statistics(summary, cli.Plan([], {}, None))
    assert summary["statistics"] == {}
    assert "no statistics over seeds for random without rliable" in capsys.readouterr().err
