"""Figures: the min/max decimation against closed forms, and what one narrow scara-eval run writes and plots."""

import numpy as np
import pytest
from PIL import Image

from scara_baselines import clik
from scara_evals import cli, plots
from scara_evals.runner import envelope, ik_log
from scara_gym.params import ScaraParams
from scara_gym.trajectory import report_trajectory

# --- envelope decimation --------------------------------------------------------------------------------------------


def test_a_chattering_signal_keeps_its_full_amplitude_where_a_stride_aliases_it():
    # a ±A square wave switching at every 1 ms sample (the chattering of a 1 kHz loop) on an offset c
    t = 1e-3 * np.arange(1000)
    c, a = -59.0, 35.0
    y = c + a * (-1.0) ** np.arange(1000)
    te, ye = envelope(t, y, 10)
    assert len(te) == len(ye) == 200
    assert np.array_equal(ye[0::2], np.full(100, c + a)) and np.array_equal(ye[1::2], np.full(100, c - a))
    assert np.array_equal(te[0::2], t[0::10]) and np.array_equal(te[1::2], t[9::10])
    assert np.ptp(y[::10]) == 0.0  # the stride sees one phase only: the chattering vanishes


def test_a_signal_monotone_over_each_bin_comes_out_as_its_bin_edges():
    t = np.linspace(0.0, 2.0, 1001)  # 2 ms steps, 101 bins of 10 (the last one of 1 sample)
    y = t**2 - 3.02 * t  # decreasing, then increasing: the turn at t = 1.51 s is sample 755, inside bin 75
    te, ye = envelope(t, y, 10)
    others = np.array([b for b in range(101) if b != 75])
    first, last = 10 * others, np.minimum(10 * others + 9, 1000)
    assert np.array_equal(ye[2 * others], y[first]) and np.array_equal(ye[2 * others + 1], y[last])
    assert np.array_equal(te[2 * others], t[first]) and np.array_equal(te[2 * others + 1], t[last])
    assert ye[150] == y[750] and ye[151] == y[755] == y.min()  # bin 75: its maximum, then its minimum


def test_each_column_keeps_its_own_order_and_a_partial_last_bin_is_kept():
    t = 1e-3 * np.arange(25)
    s = np.sin(2.0 * np.pi * np.arange(25) / 20.0)  # in bin 0 (n = 20): max at sample 5, then min at sample 15
    _, ye = envelope(t, np.stack([s, -s], axis=1), 20)
    assert ye.shape == (4, 2)
    assert np.allclose(ye[:2, 0], [1.0, -1.0]) and np.allclose(ye[:2, 1], [-1.0, 1.0])
    tail = s[20:]  # samples 20..24: sin rising from 0 to 1
    assert np.allclose(ye[2:, 0], [tail.min(), tail.max()])
    te, _ = envelope(t, s, 20)
    assert te.tolist() == [t[0], t[19], t[20], t[24]]


@pytest.mark.parametrize("n", [0, -3])
def test_a_bin_of_no_rows_is_refused(n):
    with pytest.raises(ValueError, match="n must be >= 1"):
        envelope(np.arange(3.0), np.arange(3.0), n)


def test_manipulability_along_the_path_keeps_the_closed_form_extremes():
    p = ScaraParams()
    traj = report_trajectory(p)
    result = clik.ALGORITHMS["clik_inverse"](traj, p)
    log = ik_log(result, traj, p)
    w = p.a1 * p.a2 * np.abs(np.sin(result.q[:, 1]))  # the report's w = a1 a2 |sin θ2|
    assert log["manipulability"].max() == pytest.approx(w.max(), rel=1e-12)
    assert log["manipulability"].min() == pytest.approx(w.min(), rel=1e-12)
    assert log["pos_error"].max() == np.linalg.norm(result.error[:, :3], axis=1).max()


def test_the_true_adapted_parameters_are_the_robots_not_the_controllers():
    # docs/model.md's table: quill 2 kg + wrist 1 kg + payload; I_zz wrist 1.25e-3 + payload 3e-3 (a 3 kg load)
    assert plots.true_parameters(3.0) == pytest.approx({"m_l3": 6.0, "I_l4": 4.25e-3}, rel=1e-12)
    assert plots.true_parameters(0.0) == pytest.approx({"m_l3": 3.0, "I_l4": 1.25e-3}, rel=1e-12)


# --- one narrow scara-eval run ----------------------------------------------------------------------------------------

NEW_FIGURES = ("controller_robust_eps0.001.png", "controller_adaptive.png", "robust_phase_robust_eps0.001.png",
               "pi_hat_adaptive.png", "ik_clik_inverse.png", "ik_clik_pinv.png", "ik_pinv_path.png",
               "ik_manipulability.png", "compare_error.png", "manipulability.png")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """scara-eval for one robust and the adaptive controller, J⁻¹ and J†, in this process; the folder and the logs
    its figures were drawn from."""
    out = tmp_path_factory.mktemp("figures") / "ev"
    seen = {}
    real = cli.make_figures

    def spy(folder, summary, logs, workers=1):
        seen.update(logs=logs, summary=summary)
        return real(folder, summary, logs, workers)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(cli, "make_figures", spy)
        code = cli.main(["--controllers", "robust_eps0.001,adaptive", "--ik", "clik_inverse,clik_pinv", "--out",
                         str(out), "--workers", "1", "--quiet"])
    assert code == 0
    return out, seen["logs"], seen["summary"]


@pytest.mark.parametrize("name", NEW_FIGURES)
def test_the_run_writes_every_figure_as_a_png(run, name):
    out = run[0]
    with Image.open(out / name) as image:
        assert image.format == "PNG" and image.size[0] >= 500 and image.size[1] >= 300
        assert len(image.convert("RGB").getcolors(1 << 16)) > 16  # something is drawn on it
    assert f"![{name[:-4]}]({name})" in (out / "report.md").read_text()


def test_the_kept_torques_keep_the_peaks_the_metrics_measured(run):
    _, logs, summary = run
    row = next(m for m in summary["scenarios"]["report"] if m["name"] == "robust_eps0.001")
    tau = logs[("report", "robust_eps0.001")]["tau"]
    for i, joint in enumerate(("theta1", "theta2", "d3", "theta4")):
        assert np.abs(tau[:, i]).max() == row[f"tau_peak_{joint}"]


def test_the_phase_plane_ends_at_the_gravity_offset_of_the_quill(run):
    _, logs, _ = run
    phase = logs[("report", "robust_eps0.001")]["phase_plane"]
    p = ScaraParams()
    b33 = p.with_payload(0.0).tip_mass + p.armature[2]  # the nominal b̂33 (payload unknown)
    offset = -3.0 * p.gravity / (b33 * 2000.0)  # q̃3 = −Δm g0 / (b̂33 K_P,33) at rest, q̃ = q_d − q
    assert phase["q_err"][-1, 2] == pytest.approx(offset, rel=0.01)
    assert np.abs(phase["qd_err"][-1]).max() < 1e-4  # at rest, deep inside the 1e-2 rad/s band
    assert len(phase["t"]) == len(phase["q_err"]) == 45001  # every 1 ms step of the 45 s episode


def test_the_parameter_estimate_is_the_payload_mass_entry(run):
    _, logs, _ = run
    log = logs[("report", "adaptive")]
    m_l3 = log["internal"]["pi_hat"][:, 8]  # π's 9th entry, DYNAMIC_PARAMETER_NAMES order
    assert m_l3[0] == pytest.approx(3.0) and m_l3[-1] == pytest.approx(plots.true_parameters(3.0)["m_l3"], rel=0.01)


def test_ik_logs_are_kept_apart_from_the_controllers(run):
    _, logs, _ = run
    assert {k for k in logs if k[0] == "ik"} == {("ik", "clik_inverse"), ("ik", "clik_pinv")}
    assert logs[("ik", "clik_pinv")]["task"] == clik.RELAXED_TASK


def test_two_workers_draw_the_same_figures_beside_the_runs(run, tmp_path):
    """With a pool the figures of each run are drawn as its log arrives (cli.Figures), the comparisons after the
    last: the same files, pixel for pixel, as drawn here after every run."""
    out = tmp_path / "ev2"
    code = cli.main(["--controllers", "robust_eps0.001,adaptive", "--ik", "clik_inverse,clik_pinv", "--out", str(out),
                     "--workers", "2", "--quiet"])
    assert code == 0
    pngs = sorted(p.name for p in run[0].glob("*.png"))
    assert sorted(p.name for p in out.glob("*.png")) == pngs and set(NEW_FIGURES) <= set(pngs)
    for name in pngs:
        with Image.open(out / name) as a, Image.open(run[0] / name) as b:
            assert a.convert("RGB").tobytes() == b.convert("RGB").tobytes(), name
