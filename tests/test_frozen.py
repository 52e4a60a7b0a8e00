"""The default robot's behaviour frozen: every run of tests/frozen_runs.py gives the digest recorded before the
compiled step and the drives (tests/data/frozen_digests.json, taken at 3d72f71 on this machine's stack: numpy 2.4,
MuJoCo 4.2, numba 0.68). A differing digest means an observation, reward, flag or info entry changed in some bit."""

import json
from pathlib import Path

import frozen_runs
import pytest

RECORDED = json.loads((Path(__file__).parent / "data" / "frozen_digests.json").read_text())


def test_every_run_has_a_recorded_digest():
    assert sorted(RECORDED) == sorted(frozen_runs.RUNS)


@pytest.mark.parametrize("name", sorted(frozen_runs.RUNS))
def test_run_gives_the_recorded_digest(name):
    assert frozen_runs.RUNS[name]() == RECORDED[name]


@pytest.mark.parametrize("name, run", [
    ("open_report", lambda: frozen_runs.single(1500, 0.05, drive="ideal")),
    ("inner_adaptive_5ms", lambda: frozen_runs.single(400, 0.5, control_dt=0.005, drive="ideal",
                                                      **frozen_runs._inner("adaptive"))),
    ("vector_inner", lambda: frozen_runs.vector(600, 3, 0.5, seed=9, window=0.25, drive="ideal",
                                                **frozen_runs._inner("inverse_dynamics"))),
])
def test_the_ideal_drive_named_is_the_robot_before_drives(name, run):
    """drive="ideal" (and a Drive() of every effect off) is today's robot: the digests recorded before drives."""
    assert run() == RECORDED[name]
