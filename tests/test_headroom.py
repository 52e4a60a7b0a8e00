"""The residual's torque headroom (``residual_headroom``, scara_gym.actuation.within_headroom): the cut against its
defining properties, the env's applied torques against MuJoCo's own control array, and commissioning's reserve on
a worn run that saturates without it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from scara_gym.actuation import within_headroom
from scara_gym.env import ScaraTrackEnv
from scara_gym.params import ScaraParams

torque = st.floats(-500.0, 500.0, allow_nan=False)


@given(u=torque, r=torque, bound=st.floats(0.1, 400.0))
def test_the_cut_command_is_the_nearest_one_within_the_bound(u: float, r: float, bound: float) -> None:
    command = within_headroom(u, r, bound)
    if abs(u + r) <= bound:  # it fits: the residual added whole, to the bit
        assert command == u + r
    elif abs(u) <= bound:  # the base leaves headroom: the command ends on the bound exactly, the side r pushed to
        assert command == math.copysign(bound, u + r)
    elif u * r >= 0:  # the base alone is past it and r pushes further: dropped
        assert command == u
    else:  # ... r pulls back: kept, down to the bound on the other side
        assert command == max(u + r, -bound) if u > 0 else command == min(u + r, bound)


@given(u=torque, r=torque)
def test_without_a_bound_the_residual_is_whole(u: float, r: float) -> None:
    assert within_headroom(u, r, math.inf) == u + r


def test_a_nan_torque_passes_through_to_the_nonfinite_check() -> None:
    assert math.isnan(within_headroom(math.nan, 1.0, 10.0))  # the env ends the episode on it


class _Constant:
    """An inner controller commanding ``share`` of each effort limit."""

    def __init__(self, share: float) -> None:
        self.u = share * ScaraParams().effort

    def reset(self, task) -> None:
        pass

    def __call__(self, t, q, qd):
        return self.u


def _first_step(share: float, action: float, headroom: float | None) -> tuple[np.ndarray, dict]:
    """MuJoCo's control array after one 10 ms step of a residual ``action`` (every joint) at ρ = 0.2 on a base of
    ``share`` of the effort limits, and the step's info."""
    env = ScaraTrackEnv(inner_controller=_Constant(share), residual_scale=0.2, control_dt=0.01,
                        residual_headroom=headroom)
    env.reset(seed=0)
    *_, info = env.step(np.full(4, action, np.float32))
    return env.data.ctrl.copy(), info


@pytest.mark.parametrize(("share", "action", "want"), [
    (0.8, 1.0, 0.9),  # 0.8 + 0.2 would reach the limit: cut to the 0.9 reserve
    (0.8, -1.0, 0.6),  # pulling back fits: whole
    (0.95, 1.0, 0.95),  # the base alone past 0.9: its own torque, the residual's push dropped
    (0.95, -0.5, 0.85),  # ... and a pull back is kept
    (-0.8, -1.0, -0.9),
])
def test_the_applied_torque_keeps_the_reserve(share: float, action: float, want: float) -> None:
    effort = ScaraParams().effort
    ctrl, info = _first_step(share, action, 0.9)
    assert ctrl == pytest.approx(want * effort, rel=1e-12, abs=1e-12)
    assert np.all(np.abs(ctrl) <= 0.9 * effort) or share > 0.9  # the reserve exactly, no ulp over
    assert info["saturated"] == 0


def test_without_a_reserve_the_sum_saturates() -> None:
    ctrl, info = _first_step(0.9, 1.0, None)
    np.testing.assert_array_equal(ctrl, ScaraParams().effort)
    assert info["saturated"] == 10  # every 1 ms physics step of the 10 ms period


def test_a_cut_onto_the_limit_itself_counts_as_saturated() -> None:
    """At h = 1 the cut is the clip itself: the command on τ_max exactly, and the step counted as the clip's
    is."""
    ctrl, info = _first_step(0.9, 1.0, 1.0)
    np.testing.assert_array_equal(ctrl, ScaraParams().effort)
    assert info["saturated"] == 10


def test_a_residual_within_the_reserve_is_the_same_bits_as_none() -> None:
    runs = []
    for headroom in (None, 0.9):
        env = ScaraTrackEnv(inner_controller=_Constant(0.3), residual_scale=0.2, residual_headroom=headroom)
        env.reset(seed=3)
        rng = np.random.default_rng(0)
        runs.append([env.step(rng.uniform(-1, 1, 4).astype(np.float32))[0] for _ in range(20)])
    np.testing.assert_array_equal(np.array(runs[0]), np.array(runs[1]))


def test_a_vector_arm_equals_the_single_env_under_a_reserve() -> None:
    import scara_baselines
    from scara_gym.vector_env import ScaraTrackVectorEnv

    def run(vectorised: bool, headroom: float | None) -> np.ndarray:
        kwargs = {"inner_controller": scara_baselines.make("inverse_dynamics"), "residual_scale": 1.0,
                  "residual_headroom": headroom}
        env = ScaraTrackVectorEnv(2, **kwargs) if vectorised else ScaraTrackEnv(**kwargs)
        env.reset(seed=5)
        rng, taus = np.random.default_rng(1), []
        for _ in range(10):
            a = rng.uniform(-1, 1, 4).astype(np.float32)
            info = env.step(np.stack([a, a]) if vectorised else a)[-1]
            taus.append(info["tau"][0] if vectorised else info["tau"])
        return np.array(taus)

    kept = run(False, 0.9)
    np.testing.assert_array_equal(run(True, 0.9), kept)
    assert np.all(np.abs(kept) <= 0.9 * ScaraParams().effort)
    assert np.abs(run(False, None) / ScaraParams().effort).max() > 0.95  # the same actions go past it without


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.01, math.nan, math.inf])
def test_a_headroom_outside_zero_to_one_is_a_value_error(bad: float) -> None:
    with pytest.raises(ValueError, match=r"residual_headroom must lie in \(0, 1\]"):
        ScaraTrackEnv(inner_controller=_Constant(0.0), residual_headroom=bad)


def test_a_headroom_without_an_inner_controller_is_a_value_error() -> None:
    with pytest.raises(ValueError, match="residual_headroom needs an inner_controller"):
        ScaraTrackEnv(residual_headroom=0.9)


def test_commissioning_keeps_the_reserve_at_every_gain() -> None:
    from scara_evals.commissioning import HEADROOM, scaled

    for gain in (0.5, 1.0):
        kwargs = scaled({"residual_scale": (0.05, 0.05, 0.2, 0.05)}, gain)
        assert kwargs["residual_headroom"] == HEADROOM
        assert kwargs["residual_scale"] == pytest.approx((0.05 * gain, 0.05 * gain, 0.2 * gain, 0.05 * gain))


def test_the_reserve_takes_a_worn_runs_saturation_away() -> None:
    """The shipped seed 1 on the worn report path saturated d3 at 8.96 s (its residual's d3 kick on a delay-bound
    loop, docs/measurements/vibration_guard.md); commissioned, with the reserve, the same run saturates nowhere and
    ends the path, its logged torques within 0.9 of the limits."""
    from scara_evals.commissioning import scaled
    from scara_evals.learned import policy_loader
    from scara_evals.metrics import metrics
    from scara_evals.rollout import rollout
    from scara_evals.scenarios import SCENARIOS
    from scara_policies.loading import load_policy

    env = dict(SCENARIOS["worn"].env)
    out = {}
    for headroom in (None, "commissioned"):
        policy, kwargs = load_policy("scara_policies/residual-drive-seeds/seed-1", False, None, policy_loader(env))
        kwargs = scaled(kwargs, 1.0) if headroom else kwargs
        log = rollout(policy, seed=0, mode="inner", **{**env, **kwargs})
        out[headroom] = (metrics(log), np.abs(log.tau).max(axis=0) / log.effort_limits)
    (bare, bare_peak), (kept, kept_peak) = out[None], out["commissioned"]
    assert bare["saturation_fraction"] > 0 and bare_peak[2] > 0.9
    assert kept["saturation_fraction"] == 0 and not kept["ended_early"]
    assert kept_peak.max() <= 0.9
