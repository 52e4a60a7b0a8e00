"""scara-eval on what a user brings: a path file of their own (``--path FILE.toml``, read as data, every malformed
entry refused by name before anything runs) and a core install without matplotlib (figures skipped, said once)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from conftest import DOCS_PATH_FILE as GOOD  # the path file of docs/evals.md, as written there

from scara_evals import cli

QUICK = ["--controllers", "inverse_dynamics", "--ik", "none", "--workers", "1", "--quiet"]


def _metrics(folder: Path) -> dict:
    return json.loads((folder / "metrics.json").read_text())


def test_the_docs_path_file_is_the_path_the_controllers_run(tmp_path, capsys):
    (tmp_path / "mine.toml").write_text(GOOD)
    out = tmp_path / "ev"
    assert cli.main([*QUICK, "--no-figures", "--path", str(tmp_path / "mine.toml"), "--out", str(out)]) == 0
    (row,) = _metrics(out)["scenarios"]["report"]
    # two segments of 1.5 s and the 5 s hold: the file's path, not the report's 40 s one
    assert row["planned_duration_s"] == pytest.approx(2 * 1.5 + 5.0)
    assert row["condition"] == {"trajectory": str((tmp_path / "mine.toml").resolve())}
    # measured 0.64 mm: the 0.6 mm offset of the 3 kg unknown to the model
    assert row["termination"] in ("", None) and row["pos_max_mm"] < 1.0
    printed = capsys.readouterr().out
    assert "on the path of" in printed and "mine.toml" in printed
    assert "on the path of" in (out / "report.md").read_text()


BAD = [
    ("segment_time = 1.5\nspeed = 2\n[[points]]\nx = 0.6\ny = 0.0\nz = 0.1\n", "unknown key(s) ['speed']"),
    (GOOD.replace("x = 0.5\n", ""), "point 2 lacks ['x']"),
    (GOOD.replace("x = 0.5", 'x = "0.5"'), "point 2: x must be a number, got '0.5'"),
    (GOOD.replace("z = 0.3", "z = true"), "point 2: z must be a number"),
    (GOOD.replace('mark = "via"', 'mark = "loop"'), "loop"),
    (GOOD.replace("x = 0.3\ny = 0.4", "x = 3.0\ny = 0.4"), "point 3 [3.0, 0.4, 0.2, 0.0] is not reachable"),
    (GOOD.replace("segment_time = 1.5", "segment_time = [1.5]"), "segment_time"),
    ("[[points]\nx = 1", "not valid TOML"),
    ("segment_time = 2.0\n", "needs a [[points]] array"),
]


@pytest.mark.parametrize("text, match", BAD)
def test_a_malformed_path_file_is_refused_by_name_before_anything_runs(text, match, tmp_path, capsys):
    (tmp_path / "bad.toml").write_text(text)
    out = tmp_path / "ev"
    assert cli.main([*QUICK, "--no-figures", "--path", str(tmp_path / "bad.toml"), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "--path" in err and "bad.toml" in err and match in err, err
    assert "Traceback" not in err and not out.exists()


@pytest.mark.parametrize("scenario, match", [("random", "draws its own paths"),
                                             ("pick_place", "scenario pick_place")])
def test_a_scenario_that_cannot_run_on_the_path_is_refused(scenario, match, tmp_path, capsys):
    (tmp_path / "mine.toml").write_text(GOOD)
    out = tmp_path / "ev"
    assert cli.main([*QUICK, "--no-figures", "--scenarios", scenario, "--path", str(tmp_path / "mine.toml"),
                     "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert match in err and "--path" in err, err
    assert not out.exists()


def test_a_path_file_that_is_code_is_data_only(tmp_path, capsys):
    """A TOML file cannot run code: a Python file named as a path is refused as not TOML, its code never run."""
    marker = tmp_path / "ran"
    (tmp_path / "evil.toml").write_text(f"import pathlib; pathlib.Path({str(marker)!r}).write_text('x')\n")
    assert cli.main([*QUICK, "--no-figures", "--path", str(tmp_path / "evil.toml"), "--out",
                     str(tmp_path / "ev")]) == 1
    assert "not valid TOML" in capsys.readouterr().err and not marker.exists()


def test_without_matplotlib_a_bare_run_evaluates_and_says_the_figures_were_skipped(tmp_path, monkeypatch, capsys,
                                                                                  short_path):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # what a core install looks like to an import
    out = tmp_path / "ev"
    assert cli.main([*QUICK, "--path", short_path, "--out", str(out)]) == 0
    err = capsys.readouterr().err
    notes = [line for line in err.splitlines() if "figures skipped" in line]
    assert len(notes) == 1 and "pip install 'scara-gym[plots]'" in notes[0], err
    assert _metrics(out)["scenarios"]["report"][0]["name"] == "inverse_dynamics"
    assert not list(out.glob("*.png")) and "## Figures" not in (out / "report.md").read_text()
