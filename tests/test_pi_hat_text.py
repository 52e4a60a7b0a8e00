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


def test_the_payloads_table_row_of_the_scenarios_payload_is_the_figures_run(figure_data):
    """docs/baselines.md's table of the estimates over payloads: its row for the scenario's payload quotes the
    figure's run (one source for the text above and the table)."""
    rows = re.search(r"<!-- pi-hat-payloads -->\n(.*?)<!-- /pi-hat-payloads -->", DOC.read_text(), re.S)
    assert rows is not None
    mass = figure_data["payload_mass"]
    row = next(line for line in rows.group(1).splitlines() if line.startswith(f"| {mass:g} kg |"))
    t, pi = figure_data["t"], figure_data["internal"]["pi_hat"]
    true = dynamic_parameters(ScaraParams().with_payload(mass))
    m, i = (DYNAMIC_PARAMETER_NAMES.index(n) for n in ("m_l3", "I_l4"))
    along, end_rel, i_end, closed = _quoted(
        row, rf"within {NUMBER} % \| [0-9.]+ kg, rel\. error {NUMBER} \| [0-9.]+ g m² \| {NUMBER} g m² "
             rf"\(past it; {NUMBER} % of the error closed\)")
    rel = np.abs(pi[:, m] - true[m]) / true[m]
    path_end = figure_data["path_duration"]
    # the envelope's bins from 1 s to the path's end bound the quoted maximum (3 significant digits: 0.005 %)
    assert rel[(t > 1.02) & (t <= path_end - 0.02)].max() * 100 <= along + 0.005 <= rel[t > 0.98].max() * 100 + 0.01
    assert end_rel == pytest.approx(rel[-1], rel=0.5)  # one significant digit
    assert i_end == pytest.approx(1e3 * pi[-1, i], abs=5e-3)
    assert closed == pytest.approx(100 * (1 - abs(pi[-1, i] - true[i]) / abs(pi[0, i] - true[i])), abs=0.5)
