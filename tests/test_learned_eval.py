"""The evaluation's bridge to the learned baselines (scara_evals.learned) and scara-identify's refusals."""

from __future__ import annotations

import math

import pytest

import scara_baselines
from scara_baselines.datasheet import RIGID
from scara_evals import identify, learned
from scara_evals.cli import _select
from scara_evals.scenarios import jobs_for
from scara_gym import drive as drives


def test_datasheet_is_the_catalogue_and_the_servo_cycles():
    ind, worn, ideal = (learned.datasheet_of(d) for d in ("industrial", "worn", None))
    assert ind.stiffness == (2.5e4, 5.7e3, RIGID, RIGID)
    assert worn.stiffness == ind.stiffness  # the catalogue's, though the worn drive is softer
    assert drives.WORN.stiffness[0] < ind.stiffness[0]
    assert math.isclose(ind.loop_delay, 1e-3 + 1e-3 + 0.5e-3 + 2e-4)
    assert math.isclose(worn.loop_delay, 2e-3 + 2e-3 + 0.5e-3 + 1e-3)
    assert ideal.elastic == () and math.isclose(ideal.loop_delay, 0.5e-3)
    assert learned.datasheet_of("ideal") == ideal


def test_gains_only_for_the_learned_baselines(monkeypatch):
    assert learned.gains_for("computed_torque_integral", {"drive": "industrial"}) == {}
    monkeypatch.setattr(learned, "identified_on", lambda drive: type("I", (), {"model": f"model of {drive}",
                                                                             "robot_seconds": 70.0})())
    g = learned.gains_for("computed_torque_integral_identified", {"drive": "worn"})
    assert g["identified"] == "model of worn" and g["datasheet"] == learned.datasheet_of("worn")
    assert "identified" not in learned.gains_for("computed_torque_integral_tuned", {})
    assert learned.robot_seconds("computed_torque_integral_identified", {"drive": "worn"}) == 70.0
    assert learned.robot_seconds("computed_torque_integral_tuned", {}) == 0.0


def test_a_range_scenarios_learned_baselines_are_identified_on_the_preset_the_range_is_about(monkeypatch):
    monkeypatch.setattr(learned, "identified_on", lambda drive: type("I", (), {"model": f"model of {drive}",
                                                                             "robot_seconds": 70.0})())
    env = next(iter(jobs_for("random_industrial_wide", seeds=1)))["env"]
    assert env["drive_range"] == "industrial_wide" and "drive" not in env
    g = learned.gains_for("computed_torque_integral_identified", env)
    assert g["identified"] == "model of industrial" and g["datasheet"] == learned.datasheet_of("industrial")
    assert learned.robot_seconds("computed_torque_integral_identified", env) == 70.0
    assert "drive_range" not in next(iter(jobs_for("random_industrial_wide", seeds=1, drive="worn")))["env"]


def test_learned_names_are_accepted_but_not_in_all():
    valid = scara_baselines.names()
    also = list(scara_baselines.LEARNED)
    assert _select("all", valid, "controller", "--controllers", also) == valid
    assert _select("adaptive_identified", valid, "controller", "--controllers", also) == ["adaptive_identified"]


def test_scara_identify_refuses_before_any_work(tmp_path, capsys):
    assert identify.main(["--drive", "rusty", "--out", str(tmp_path / "a")]) == 2
    assert "--drive must be one of" in capsys.readouterr().err
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "model.json").write_text("mine")
    assert identify.main(["--drive", "ideal", "--out", str(tmp_path / "b")]) == 2
    assert "--force" in capsys.readouterr().err
    assert (tmp_path / "b" / "model.json").read_text() == "mine"
    (tmp_path / "c").write_text("a file")
    assert identify.main(["--drive", "ideal", "--out", str(tmp_path / "c")]) == 2


def test_truth_of_a_drive_carries_its_friction():
    theta = identify.truth_of("industrial", 1.1)
    assert theta[14:18].tolist() == pytest.approx([2.2, 1.1, 6.6, 0.22])
    assert identify.truth_of("ideal", 1.0)[14:].tolist() == [0.0] * 8
