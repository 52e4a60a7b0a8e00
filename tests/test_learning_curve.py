"""docs/training.md#learning-curve: the shipped method's five seeds' curve (docs/img/learning_curve.png and its
.json, tools/seed_curves.py) is current with the seeds' eval.json, and the text under it quotes them: the IQM
recomputed here by scipy's trimmed mean, the delayed run's errors and the kept steps read from the files."""

import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import trim_mean

import scara_policies

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

import seed_curves  # noqa: E402

CURVE = ROOT / "docs" / "img" / "learning_curve.json"


@pytest.fixture(scope="module")
def text() -> str:
    block = re.search(r"<!-- learning-curve-text -->\n(.*?)<!-- /learning-curve-text -->",
                      (ROOT / "docs" / "training.md").read_text(), re.S)
    assert block is not None
    return " ".join(block.group(1).split())


def _evals() -> list[list[dict]]:
    return [json.loads((f / "eval.json").read_text()) for f in scara_policies.SEEDS]


def test_the_figures_data_is_the_five_seeds_curve_now():
    assert len(scara_policies.SEEDS) == 5
    assert json.loads(CURVE.read_text()) == json.loads(json.dumps(seed_curves.curves(list(scara_policies.SEEDS))))


def test_the_quoted_iqms_are_the_trimmed_means_over_seeds_and_runs(text):
    quoted = [float(x) for x in re.search(r"The IQM goes ((?:[0-9.]+ → )+[0-9.]+) mm", text).group(1).split(" → ")]
    evals = _evals()
    steps = sorted({e["steps"] for e in evals[0]})
    assert len(quoted) == len(steps)
    for value, step in zip(quoted, steps, strict=True):
        grid = [v["pos_rms_mm"] for ev in evals for e in ev if e["steps"] == step
                for v in e.values() if isinstance(v, dict)]
        assert len(grid) == 25  # 5 seeds × 5 runs
        assert value == pytest.approx(trim_mean(grid, 0.25), abs=5e-4)  # three decimals
    assert quoted[-1] > 3 * quoted[0]  # the curve rises: the text says the later models are worse, as they are


def test_the_delayed_runs_and_the_kept_steps_quoted_are_the_seeds(text):
    evals = _evals()
    low, high, at, base = re.search(r"\(([0-9]+)–([0-9]+) mm at ([0-9 ]+) steps, against the base's ([0-9.]+) mm\)",
                                    text).groups()
    last = [ev[-1] for ev in evals]
    assert int(at.replace(" ", "")) == last[0]["steps"]
    delayed = [e["report_delayed"]["pos_rms_mm"] for e in last]
    assert (int(low), int(high)) == (round(min(delayed)), round(max(delayed)))
    assert float(base) == pytest.approx(evals[0][0]["report_delayed"]["pos_rms_mm"], abs=5e-4)
    kept = re.search(r"kept models are early ones \(steps ([0-9 ,]+) for seeds", text).group(1)
    summaries = [json.loads((f / "summary.json").read_text()) for f in scara_policies.SEEDS]
    assert [int(k.replace(" ", "")) for k in kept.split(", ")] == [s["best_step"] for s in summaries]
    # the kept step is each seed's best mean evaluation (which the delayed run is in)
    for ev, summary in zip(evals, summaries, strict=True):
        assert summary["best_step"] == min(ev, key=lambda e: e["mean_pos_rms_mm"])["steps"]
    first, then = (int(x.replace(" ", "")) for x in
                   re.search(r"break under the delay from ([0-9 ]+)–([0-9 ]+) steps on", text).groups())
    for ev in evals:  # from `then` on every seed's delayed run is > 10 × the base's; before `first`, none
        assert all(e["report_delayed"]["pos_rms_mm"] > 10 * float(base) for e in ev if e["steps"] >= then)
        assert all(e["report_delayed"]["pos_rms_mm"] < 2 * float(base) for e in ev if e["steps"] < first)
    assert np.isfinite(delayed).all()
