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
