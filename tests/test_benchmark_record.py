"""The benchmark record (docs/benchmark_metrics.json, `make benchmark`) is of the shipped seeds, and it shows what the
residual-RL issue asks of every seed: median RMS at most the adaptive controller's on the held-out random paths,
better than inverse dynamics on each of them, at most 1.2x inverse dynamics at 0 kg, and no saturation or early end
in any scenario."""

import json
from pathlib import Path

import numpy as np
import pytest

import scara_policies
from scara_evals.metrics import metrics
from scara_evals.rollout import rollout
from scara_evals.scenarios import SCENARIOS
from scara_policies.loading import load_policy

RECORD = json.loads((Path(__file__).resolve().parents[1] / "docs" / "benchmark_metrics.json").read_text())["scenarios"]
SEEDS = [f"residual-adaptive[{k}]" for k in range(len(scara_policies.SEEDS))]


def _rms_by_seed(scenario: str, name: str) -> dict[int, float]:
    return {m["seed"]: m["pos_rms_mm"] for m in RECORD[scenario] if m["name"] == name}


@pytest.mark.parametrize("k", range(len(scara_policies.SEEDS)))
def test_the_record_is_of_the_shipped_weights(k):
    """Each seed's report-scenario row of the record is what the shipped folder gives now, run afresh."""
    policy, extra = load_policy(str(scara_policies.SEEDS[k]))
    row = next(m for m in RECORD["report"] if m["name"] == SEEDS[k])
    log = rollout(policy, seed=row["seed"], name=SEEDS[k], mode="inner", **{**SCENARIOS["report"].env, **extra})
    assert metrics(log)["pos_rms_mm"] == pytest.approx(row["pos_rms_mm"], rel=1e-9)


@pytest.mark.parametrize("name", SEEDS)
def test_every_seed_meets_the_issue_on_the_held_out_paths(name):
    adaptive, ident = _rms_by_seed("random", "adaptive"), _rms_by_seed("random", "inverse_dynamics")
    mine = _rms_by_seed("random", name)
    assert len(mine) >= 20 and mine.keys() == adaptive.keys() == ident.keys()
    assert np.median(list(mine.values())) <= np.median(list(adaptive.values()))
    assert all(mine[s] < ident[s] for s in mine)  # better than inverse dynamics on every path
    empty, empty_id = _rms_by_seed("random_empty", name), _rms_by_seed("random_empty", "inverse_dynamics")
    assert np.median(list(empty.values())) <= 1.2 * np.median(list(empty_id.values()))


@pytest.mark.parametrize("name", SEEDS)
def test_no_seed_saturates_or_ends_early_in_any_scenario(name):
    runs = [m for rows in RECORD.values() for m in rows if m["name"] == name]
    assert {m["scenario"] for m in runs} >= {"latency", "pick_place", "pick_place_random", "force_pulse"}
    assert max(m["saturation_fraction"] for m in runs) == 0.0
    assert not any(m.get("termination") for m in runs)
