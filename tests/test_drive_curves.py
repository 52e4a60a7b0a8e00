"""tools/drive_curves.py: what it refuses before any work, and the steps it reads from a run's kept models."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

import drive_curves  # noqa: E402


def test_a_run_that_kept_no_models_is_refused(tmp_path) -> None:
    with pytest.raises(ValueError, match="kept no evaluated models"):
        drive_curves.kept_steps(tmp_path)


def test_the_steps_are_the_kept_folders(tmp_path) -> None:
    for step in (0, 10_000, 40_000):
        (tmp_path / "evaluated" / f"step-{step:09d}").mkdir(parents=True)
    (tmp_path / "evaluated" / ".step-000050000.partial").mkdir()  # a crashed session's leftover is no step
    assert sorted(drive_curves.kept_steps(tmp_path)) == [0, 10_000, 40_000]
