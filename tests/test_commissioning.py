"""scara-eval --commission (scara_evals.commissioning): the gain rule, the path no scenario draws, and the runs it
gives against the base's and the uncommissioned policy's own runs."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest

from scara_evals import cli
from scara_evals.commissioning import GAINS, SEED, chosen, robot_of

POLICY = "scara_policies/residual-drive-seeds/seed-0"
#: per-run metrics that a run's compute time or label changes (the rest must match to the bit)
TIMED = {"name", "compute_mean_us", "compute_p99_us", "compute_budget_fraction", "learning_robot_s",
         "commission_gain"}


@pytest.mark.parametrize(("rms", "gain"), [
    ([0.03, 0.04, 0.05], 0.0),  # the residual hurts: the base alone
    ([0.9, 0.5, 0.3], 1.0),
    ([0.9, math.inf, 0.3], 1.0),  # an early end at g = 0.5 does not hide g = 1
    ([0.9, 0.3, math.inf], 0.5),
    ([0.3, 0.3, 0.5], 0.0),  # a tie keeps the smaller authority
    ([math.inf, math.inf, math.inf], 0.0),  # nothing reached the end: the base
])
def test_the_lowest_finite_rms_is_kept(rms: list[float], gain: float) -> None:
    assert chosen(rms) == gain


def test_one_rms_per_gain() -> None:
    with pytest.raises(ValueError, match="rms_mm must hold one RMS per gain"):
        chosen([0.1, 0.2])


def test_no_scenario_draws_the_commissioning_path() -> None:
    assert SEED >= cli.MAX_SEEDS  # --seeds N gives reset seeds 0 … N − 1


def test_the_robot_is_the_scenarios_type_and_cell() -> None:
    robot = robot_of({"trajectory": "random", "payload_range": (1.0, 5.0), "drive_range": "industrial_wide",
                      "torque_delay": 0.003, "pick_place": "random"})
    assert robot == {"drive": "industrial", "torque_delay": 0.003, "trajectory": "random", "payload_mass": 3.0}


def _runs(tmp_path, name: str, policy: str, base: str, *extra: str) -> list[dict]:
    out = tmp_path / name
    assert cli.main(["--scenarios", "random", "--seeds", "1", "--ik", "none", "--no-figures", "--quiet",
                     "--controllers", base, "--policy", policy, "--out", str(out), "--workers", "1", *extra]) == 0
    return json.loads((out / "metrics.json").read_text())["scenarios"]["random"]


def _same_run(a: dict, b: dict) -> None:
    def kept(run: dict) -> str:  # JSON: NaN equals NaN, every float to the bit
        return json.dumps({k: v for k, v in run.items() if k not in TIMED}, sort_keys=True)

    assert kept(a) == kept(b)


def _harmful(tmp_path) -> str:
    """The shipped residual-adaptive with its output layer replaced by large random weights: a residual that
    slams ±ρ·τ_max as its features move (on the adaptive base, which needs no identification)."""
    from safetensors.numpy import load_file, save_file

    folder = tmp_path / "harmful"
    shutil.copytree("scara_policies/residual-adaptive", folder)
    tensors = load_file(folder / "policy.safetensors")
    rng = np.random.default_rng(0)
    tensors["layers.2.weight"] = (50.0 * rng.standard_normal(tensors["layers.2.weight"].shape)).astype(np.float32)
    save_file(tensors, folder / "policy.safetensors")
    return str(folder)


def test_a_residual_that_hurts_leaves_the_base_alone(tmp_path, monkeypatch) -> None:
    from scara_evals import commissioning

    seen = []
    real = commissioning.commission
    monkeypatch.setattr(commissioning, "commission", lambda *a, **k: seen.append(real(*a, **k)) or seen[-1])
    rows = _runs(tmp_path, "out", _harmful(tmp_path), "adaptive", "--commission")
    base = sorted((r for r in rows if r["name"] == "adaptive"), key=lambda r: r["seed"])
    policy = sorted((r for r in rows if r["name"] == "harmful"), key=lambda r: r["seed"])
    assert [r["commission_gain"] for r in policy] == [0.0]
    for a, b in zip(policy, base, strict=True):  # the base's own evaluation is the oracle
        _same_run(a, b)
    # the robot time: three whole runs of the commissioning path, one per gain (the adaptive base learns none)
    assert len(GAINS) == 3
    assert policy[0]["learning_robot_s"] == pytest.approx(3 * _path_seconds(), rel=1e-12)
    # it does hurt: at g = 1 (the uncommissioned policy, tests below) against g = 0 (the base) on that path
    (kept,) = seen
    assert kept.rms_mm[GAINS.index(1.0)] > 2 * kept.rms_mm[GAINS.index(0.0)]


def _path_seconds() -> float:
    """The commissioning path's episode length [s], from the env."""
    import gymnasium as gym

    env = gym.make("Scara-Track-v0", trajectory="random", payload_mass=3.0)
    env.reset(seed=SEED)
    ep = env.unwrapped.episode  # type: ignore[attr-defined]
    return ep.n_steps * env.unwrapped.control_dt  # type: ignore[attr-defined]


@pytest.mark.slow  # two evaluations on the industrial drives
def test_on_the_industrial_robot_the_residual_runs_whole(tmp_path) -> None:
    def industrial(name: str, *extra: str) -> list[dict]:
        out = tmp_path / name
        assert cli.main(["--scenarios", "random_industrial", "--seeds", "1", "--ik", "none", "--no-figures",
                         "--quiet", "--controllers", "none", "--policy", POLICY, "--out", str(out), "--workers", "1",
                         *extra]) == 0
        return json.loads((out / "metrics.json").read_text())["scenarios"]["random_industrial"]

    plain, commissioned = industrial("plain"), industrial("commissioned", "--commission")
    assert commissioned[0]["commission_gain"] == 1.0
    _same_run(commissioned[0], plain[0])
