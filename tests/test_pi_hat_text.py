"""The text under the adaptive π̂(t) figure (docs/baselines.md) quotes the numbers of the figure's own data: the
report scenario's adaptive run as scara-eval keeps it for its figures (runner.run_unit, its min/max envelope)."""

import re
from pathlib import Path

import numpy as np
import pytest

from scara_evals.runner import Job, run_unit
from scara_evals.scenarios import jobs_for
from scara_gym.params import DYNAMIC_PARAMETER_NAMES, ScaraParams, dynamic_parameters

DOC = Path(__file__).resolve().parents[1] / "docs" / "baselines.md"
NUMBER = r"([0-9.]+(?:e-?[0-9]+)?)"


@pytest.fixture(scope="module")
def text() -> str:
    block = re.search(r"<!-- pi-hat-text -->\n(.*?)<!-- /pi-hat-text -->", DOC.read_text(), re.S)
    assert block is not None
    return " ".join(block.group(1).split())


@pytest.fixture(scope="module")
def figure_data() -> dict:
    """The enveloped log the figure is drawn from: t [s], π̂ (rows × 14), the payload [kg]."""
    job = jobs_for("report")[0]
    result = run_unit([Job("controller", "adaptive", "report", job["seed"], job["env"], job["mode"],
                           keep_log=True)])[0]
    return result["log"]


def _quoted(text: str, pattern: str) -> list[float]:
    found = re.search(pattern, text)
    assert found is not None, pattern
    return [float(g) for g in found.groups()]


def test_the_inertia_estimate_quoted_is_the_figures(text, figure_data):
    est = figure_data["internal"]["pi_hat"][:, DYNAMIC_PARAMETER_NAMES.index("I_l4")]
    start, low, high, end = _quoted(text, rf"Î_l4 starts at {NUMBER} kg m², swings between {NUMBER} and "
                                          rf"{NUMBER} and ends at {NUMBER},")
    for quoted, value in ((start, est[0]), (low, est.min()), (high, est.max()), (end, est[-1])):
        assert quoted == pytest.approx(value, rel=5e-3)  # three significant digits
    true = dynamic_parameters(ScaraParams().with_payload(figure_data["payload_mass"]))[
        DYNAMIC_PARAMETER_NAMES.index("I_l4")]
    side = "past" if est[-1] > true else "short of"
    (quoted_true,) = _quoted(text, rf"{side} the true {NUMBER} \(")
    assert quoted_true == pytest.approx(true, rel=5e-3)
    (closed,) = _quoted(text, rf"\({NUMBER} % of its initial error closed\)")
    assert closed == pytest.approx(100 * (1 - abs(est[-1] - true) / abs(est[0] - true)), abs=0.5)


def test_the_mass_estimate_quoted_is_the_figures(text, figure_data):
    est = figure_data["internal"]["pi_hat"][:, DYNAMIC_PARAMETER_NAMES.index("m_l3")]
    t = figure_data["t"]
    true = dynamic_parameters(ScaraParams().with_payload(figure_data["payload_mass"]))[
        DYNAMIC_PARAMETER_NAMES.index("m_l3")]
    start, peak, band, true_quoted, since, end = _quoted(
        text, rf"leaves the nominal {NUMBER} kg .*? overshoots to {NUMBER} kg, stays within {NUMBER} % of {NUMBER} "
              rf"kg from t = {NUMBER} s and ends at {NUMBER} kg;")
    assert (start, true_quoted) == (pytest.approx(est[0]), pytest.approx(true))
    assert peak == pytest.approx(est.max(), abs=0.05) and end == pytest.approx(est[-1], abs=5e-4)
    # the band from `since` on: the envelope's bins that start after it bound it from below, all from the bin
    # holding it from above
    rel = np.abs(est - true) / true
    assert rel[t > since + 0.02].max() * 100 <= band + 0.05 <= rel[t >= since - 0.02].max() * 100 + 0.1
