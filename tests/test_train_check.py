"""tools/train_check.py: the shipped seeds' range it checks a fresh `make train` against, from the benchmark's
metrics, against rliable's IQM and a hand count."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

import train_check  # noqa: E402


def test_the_iqm_is_rliables() -> None:
    from rliable import metrics

    x = np.random.default_rng(0).lognormal(size=20)
    assert train_check.iqm(x) == pytest.approx(float(metrics.aggregate_iqm(x[:, None])), rel=1e-12)
    assert train_check.iqm(np.arange(1.0, 21.0)) == pytest.approx(np.mean(np.arange(6.0, 16.0)))  # the middle ten


def test_the_seeds_range_is_each_seeds_iqm_over_the_benchmark_paths(tmp_path) -> None:
    rows = [{"name": f"residual-drive[{k}]", "pos_rms_mm": float(v)} for k in range(2) for v in range(k, k + 20)]
    rows += [{"name": "computed_torque_integral_identified", "pos_rms_mm": 99.0}]
    path = tmp_path / "m.json"
    path.write_text(json.dumps({"scenarios": {"random_industrial": rows}}))
    assert train_check.shipped_iqms(path) == {0: pytest.approx(9.5), 1: pytest.approx(10.5)}


def test_a_benchmark_without_the_seeds_whole_runs_is_refused(tmp_path) -> None:
    path = tmp_path / "m.json"
    path.write_text(json.dumps({"scenarios": {"random_industrial": [{"name": "residual-drive[0]", "pos_rms_mm": 1}]}}))
    with pytest.raises(ValueError, match="expected 20 random_industrial runs"):
        train_check.shipped_iqms(path)


def test_the_shipped_benchmark_holds_five_seeds() -> None:
    assert sorted(train_check.shipped_iqms()) == [0, 1, 2, 3, 4]


def test_a_folder_without_a_policy_is_refused(tmp_path, capsys) -> None:
    assert train_check.main([str(tmp_path)]) == 2
    assert "has no policy.json" in capsys.readouterr().err
