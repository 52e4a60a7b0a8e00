"""tools/profile_figures.py: the performance profiles against counts by hand, rliable's own score distribution, and
the raw rows of the kept benchmark files."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

import profile_figures as pf  # noqa: E402

ERRORS = np.array([[0.3, 1.5, 7.0], [0.9, 2.5, 40.0]])  # runs × tasks [mm]


def test_the_profile_is_the_fraction_of_runs_at_or_under_each_tau():
    taus = np.array([0.1, 0.3, 1.0, 2.0, 7.0, 100.0])
    # by hand: ≤0.1 none; ≤0.3 {0.3}; ≤1 {0.3, 0.9}; ≤2 +1.5; ≤7 +2.5, 7.0; ≤100 all six
    assert np.array_equal(pf.profile(ERRORS, taus), np.array([0, 1, 2, 3, 5, 6]) / 6)


def test_the_profile_is_rliables_score_distribution_of_the_negated_errors():
    from rliable import library

    taus = np.array([0.2, 0.5, 1.2, 3.0, 10.0, 50.0])  # no τ equals an error: P(−e > −τ) = P(e ≤ τ) there
    assert np.allclose(pf.profile(ERRORS, taus), library.score_distributions(-ERRORS, -taus), atol=0, rtol=0)


def test_a_run_that_ended_early_reaches_no_tau():
    rows = [{"name": "a", "seed": s, "pos_rms_mm": e, "termination": t}
            for s, (e, t) in enumerate([(0.1, ""), (0.2, "position_error"), (5.0, "")])]
    errors = pf.error_matrices(rows)["a"]
    assert errors.shape == (1, 3) and errors[0, 1] == np.inf
    assert np.array_equal(pf.profile(errors, np.array([0.15, 1.0, 1e9])), np.array([1, 1, 2]) / 3)


def test_the_runs_of_a_method_are_pooled_as_one_method():
    rows = [{"name": f"m[{k}]", "method": "m", "run": k, "seed": s, "pos_rms_mm": 1.0 + k + s}
            for k in range(2) for s in range(3)] + [{"name": "c", "seed": s, "pos_rms_mm": 1.0} for s in range(3)]
    matrices = pf.error_matrices(rows)
    assert sorted(matrices) == ["c", "m"]
    assert np.array_equal(matrices["m"], [[1.0, 2.0, 3.0], [2.0, 3.0, 4.0]])


def test_the_band_holds_the_point_and_a_single_run_gets_one_over_its_tasks():
    taus = np.logspace(-1, 2, 7)
    points, bands = pf.profiles({"two": ERRORS, "one": ERRORS[:1]}, taus, reps=200)
    for name in ("two", "one"):
        assert np.all(bands[name][0] <= points[name] + 1e-12) and np.all(points[name] <= bands[name][1] + 1e-12)
    assert np.any(bands["one"][1] > bands["one"][0])  # task bootstrap: one run still has an interval


def test_the_drawn_profile_of_the_drive_method_is_the_count_of_its_rows_in_the_kept_file():
    """residual-drive's five seeds on random_industrial, from the raw rows of docs/learned_metrics.json."""
    rows = json.loads((pf.ROOT / "docs" / "learned_metrics.json").read_text())["scenarios"]["random_industrial"]
    mine = [r["pos_rms_mm"] if not r["ended_early"] else float("inf") for r in rows
            if r["name"].startswith("residual-drive[")]
    assert len(mine) == 100
    matrices = pf.error_matrices(pf.scenario_rows("random_industrial"))
    assert matrices["residual-drive"].shape == (5, 20)
    taus = np.array([0.3, 0.4, 0.6])
    assert np.array_equal(pf.profile(matrices["residual-drive"], taus),
                          [sum(e <= t for e in mine) / len(mine) for t in taus])


def test_the_chosen_methods_are_the_best_classical_then_every_learned():
    matrices = pf.error_matrices(pf.scenario_rows("random_industrial"))
    names = pf.chosen(matrices, pf.tau_grid(matrices), n_classical=2)
    # classical by hand: the two of lowest median RMS there (none ended early): the identified CTI, then pid_gravity
    assert names[:2] == ["computed_torque_integral_identified", "pid_gravity"]
    assert {"residual-drive", "residual-drive-tuned", "plain-ppo"} <= set(names[2:])
    assert "pd_gravity" not in names


@pytest.mark.parametrize("scenario", ["random_worn"])
def test_the_tool_writes_the_figure(tmp_path, scenario):
    pf.main(["--scenarios", scenario, "--out", str(tmp_path), "--reps", "50"])
    with Image.open(tmp_path / f"profile_{scenario}.png") as im:
        assert im.size[0] > 400 and im.size[1] > 300


def test_every_method_drawn_has_its_own_colour_in_every_figure():
    colors = pf.method_colors(pf.SCENARIOS)
    assert len(colors) >= 12 and len(set(colors.values())) == len(colors)
    alone = pf.method_colors(["random_worn"])
    assert all(name in colors for name in alone)
