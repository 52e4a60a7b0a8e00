"""The public controller API (reference_at, the nominal model's methods, effort) and the worked example of
docs/baselines.md, run as written: against the inverse-dynamics baseline (the same law), the path and the dynamics."""

from __future__ import annotations

import importlib
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import scara_baselines
from scara_baselines import Controller, InverseDynamics
from scara_evals import cli
from scara_gym import kinematics
from scara_gym.mjcf import PHYSICS_DT
from scara_gym.params import ScaraParams
from scara_gym.task import Task
from scara_gym.trajectory import report_trajectory

DOC = Path(__file__).resolve().parents[1] / "docs" / "baselines.md"
SECTION = DOC.read_text().split("## Your own controller: the public API", 1)[1].split("\n## ", 1)[0]
EXAMPLE = re.search(r"```python\n(.*?)```", SECTION, re.S).group(1)
P = ScaraParams()


@pytest.fixture
def mylaws(tmp_path, monkeypatch):
    """The docs' code block as the module ``mylaws`` in a folder on the path (the working folder too)."""
    (tmp_path / "mylaws.py").write_text(EXAMPLE)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)
    sys.modules.pop("mylaws", None)
    yield importlib.import_module("mylaws")
    sys.modules.pop("mylaws", None)


def _tasks() -> list[Task]:
    """Three arms on the report path: without payload, with 1.5 and 5 kg known to the model (their ĝ differ)."""
    traj = report_trajectory(P)
    return [Task(trajectory=traj, params=P.with_payload(m), dt=PHYSICS_DT, physics_dt=PHYSICS_DT, duration=45.0)
            for m in (0.0, 1.5, 5.0)]


def _states(ctrl: Controller, rng: np.random.Generator, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """States near each arm's reference at t (within joint ranges), with a velocity error."""
    ref = ctrl.reference_at(t)
    return ref.q + rng.normal(0.0, 1e-3, ref.q.shape), ref.qd + rng.normal(0.0, 0.01, ref.q.shape)


def test_the_docs_example_is_a_controller_of_the_public_api_only(mylaws):
    body = EXAMPLE.split("def torque", 1)[1]
    assert "self._" not in body and ".model" not in body and ".m3" not in body and ".g0" not in body
    assert issubclass(mylaws.MyComputedTorque, Controller)


def test_the_docs_example_gives_the_inverse_dynamics_baselines_torque(mylaws):
    mine, theirs = mylaws.MyComputedTorque(), InverseDynamics()
    assert (mine.kp, mine.kd) == (theirs.kp, theirs.kd)  # the same gains: the same law
    mine.reset(_tasks())
    theirs.reset(_tasks())
    rng = np.random.default_rng(3)
    inside = 0
    for _ in range(20):
        t = rng.uniform(0.0, 45.0, 3)
        q, qd = _states(mine, rng, t)
        ours, base = mine(t, q, qd), theirs(t, q, qd)
        # the example clips to the effort limits (as the env does after any controller)
        want = np.clip(base, -P.effort, P.effort)
        assert np.abs(ours - want).max() < 1e-9 * max(1.0, np.abs(want).max()), (ours, want)
        inside += int((np.abs(base) < P.effort).sum())
    assert inside > 200  # of 240 torques: the law itself compared, not only the limits


def test_reference_at_is_the_path_and_its_joint_reference():
    ctrl = InverseDynamics()
    tasks = _tasks()
    ctrl.reset(tasks)
    traj = tasks[0].trajectory
    t = np.array([0.0004, 12.3456, 44.9996])
    ref = ctrl.reference_at(t)
    grid = np.round(t / PHYSICS_DT) * PHYSICS_DT  # the nearest 1 ms sample
    for got, want in zip((ref.x, ref.xd, ref.xdd), traj.sample(grid), strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # the joint reference (2nd-order CLIK) maps onto the path: k(q_d) = x_d, J_A q̇_d = ẋ_d to the CLIK's error
    x = np.array([kinematics.forward(q, P) for q in ref.q])
    np.testing.assert_allclose(x, ref.x, atol=1e-4)
    xd = np.array([kinematics.jacobian(q, P) @ w for q, w in zip(ref.q, ref.qd, strict=True)])
    # (the CLIK's feed-forward is the 1 ms forward difference: ė ≈ ẍ_d·dt/2, docs/baselines.md)
    peak = np.abs(traj.sample(np.arange(0.0, 45.0, PHYSICS_DT))[2]).max(axis=0)  # max |ẍ_d| per component
    assert (np.abs(xd - ref.xd) <= PHYSICS_DT * peak + 1e-4).all(), (xd, ref.xd)
    # one time for every arm, and the ends held
    same = ctrl.reference_at(12.3456)
    assert np.array_equal(same.q, np.repeat(ref.q[1:2], 3, axis=0))
    assert np.array_equal(ctrl.reference_at(-5.0).x, ctrl.reference_at(0.0).x)
    assert np.array_equal(ctrl.reference_at(1e4).x, ctrl.reference_at(45.0).x)


def test_the_model_methods_are_the_nominal_models_of_each_arm():
    ctrl = InverseDynamics()
    ctrl.reset(_tasks())
    rng = np.random.default_rng(5)
    q, qd = _states(ctrl, rng, rng.uniform(0, 40, 3))
    qdd = rng.normal(0, 1.0, (3, 4))
    tau = ctrl.inverse_dynamics(q, qd, qdd)
    parts = (np.einsum("nij,nj->ni", ctrl.mass_matrix(q), qdd) + ctrl.coriolis_torque(q, qd)
             + ctrl.friction_torque(qd) + ctrl.gravity_torque(q))
    np.testing.assert_allclose(parts, tau, rtol=1e-12, atol=1e-9)
    # the quill carries quill + wrist + the payload each task knows: 3, 4.5, 8 kg
    np.testing.assert_allclose(ctrl.gravity_torque(q)[:, 2], -np.array([3.0, 4.5, 8.0]) * P.gravity, rtol=1e-12)
    b = ctrl.mass_matrix(q)
    assert np.allclose(b, b.transpose(0, 2, 1)) and (np.linalg.eigvalsh(b) > 0).all()
    assert [m.payload_mass for m in ctrl.nominal_models] == [0.0, 1.5, 5.0]
    assert np.array_equal(ctrl.effort, np.array(P.effort_limits))
    ctrl.effort[0] = 0.0  # a copy: the controller's limits stay
    assert ctrl.effort[0] == P.effort_limits[0]


@pytest.mark.parametrize("call, match", [
    (lambda c: c.mass_matrix(np.zeros((2, 4))), r"q must have shape \(3, 4\)"),
    (lambda c: c.coriolis_torque(np.zeros((3, 4)), np.zeros(4)), r"qd must have shape \(3, 4\)"),
    (lambda c: c.inverse_dynamics(np.zeros((3, 4)), np.zeros((3, 4)), np.zeros((3, 3))), "qdd must have shape"),
    (lambda c: c.reference_at(np.zeros(2)), r"t must be a finite time or \(3,\)"),
    (lambda c: c.reference_at(float("nan")), "t must be a finite time"),
])
def test_bad_shapes_are_refused_naming_the_argument(call, match):
    ctrl = InverseDynamics()
    ctrl.reset(_tasks())
    with pytest.raises(ValueError, match=match):
        call(ctrl)


def test_the_docs_example_runs_in_scara_eval_and_tracks_as_inverse_dynamics(mylaws, tmp_path, short_path):
    # the docs' own path file (8 s): the same law is the same law on any path
    assert cli.main(["--controllers", "mylaws:MyComputedTorque,inverse_dynamics", "--ik", "none", "--no-figures",
                     "--quiet", "--workers", "1", "--path", short_path, "--out", str(tmp_path / "ev")]) == 0
    rows = {r["name"]: r for r in json.loads((tmp_path / "ev" / "metrics.json").read_text())["scenarios"]["report"]}
    mine, base = rows["mylaws:MyComputedTorque"], rows["inverse_dynamics"]
    for key in ("pos_rms_mm", "pos_max_mm", "steady_state_mm", "tau_peak_theta1", "tau_peak_d3"):
        assert mine[key] == pytest.approx(base[key], rel=1e-6), key
    assert mine["pos_max_mm"] < 0.7  # the 0.6 mm offset of the 3 kg unknown to the model (0.64 mm on this path)
    assert scara_baselines.make("mylaws:MyComputedTorque").name == "my_computed_torque"
