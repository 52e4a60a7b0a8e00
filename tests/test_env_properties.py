"""Property-based bad input (hypothesis): any action, kwarg set or reset option gives a clear ValueError or a valid
result — and the env stays usable either way."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from scara_gym.env import ScaraTrackEnv  # noqa: E402
from scara_gym.trajectory import Trajectory  # noqa: E402

FAST = {"control_dt": 0.01, "hold_time": 0.0, "window": 0.5}
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

junk = st.one_of(st.none(), st.booleans(), st.text(max_size=4), st.binary(max_size=4), st.complex_numbers(),
                 st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**30, 10**30),
                 st.lists(st.floats(allow_nan=True), max_size=5), st.dictionaries(st.text(max_size=3), st.floats(),
                                                                                  max_size=2))
#: the reliability round's extremes: huge, tiny, beyond a float, past int64
extremes = st.sampled_from([1e308, -1e308, 10**400, 2**70, -(2**70), 1e-300, 5e-324])
numbers = st.one_of(st.floats(-1e3, 1e3), st.floats(allow_nan=True, allow_infinity=True), extremes, junk)


def _usable(env: ScaraTrackEnv) -> None:
    """The env resets and steps with a valid action, and its observation is inside its space."""
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    obs, r, term, trunc, info = env.step(np.zeros(4, np.float32))
    assert np.isfinite(obs).all() and np.isfinite(r) and isinstance(term, bool)


@SETTINGS
@given(action=st.one_of(junk, st.lists(numbers, min_size=0, max_size=6),
                        st.lists(st.floats(-5, 5), min_size=4, max_size=4),
                        st.tuples(*[st.floats(allow_nan=True, allow_infinity=True)] * 4)))
def test_any_action_is_applied_or_refused_with_a_value_error(action):
    env = ScaraTrackEnv(**FAST)
    env.reset(seed=0)
    try:
        obs, r, term, trunc, info = env.step(action)
    except ValueError as exc:
        assert "action" in str(exc)
        obs, r, *_ = env.step(np.zeros(4, np.float32))  # still usable: the bad action changed nothing
        assert env._k == 1
    assert env.observation_space.contains(obs) and np.isfinite(r)


KWARGS = {
    "payload_mass": numbers, "control_dt": st.one_of(st.sampled_from([0.001, 0.01, 0.02, 0.0015, 0.0]), numbers),
    "hold_time": numbers, "window": st.one_of(st.none(), numbers), "payload_known": junk,
    "payload_range": st.one_of(st.none(), st.tuples(numbers, numbers), junk),
    "friction_range": st.one_of(st.none(), st.tuples(numbers, numbers), junk),
    "init_noise": numbers, "position_noise": numbers, "velocity_noise": numbers,
    "reward_weights": st.one_of(st.none(), st.dictionaries(st.sampled_from(["position", "effort", "speed"]),
                                                           numbers, max_size=2), junk),
    "position_scale": numbers, "max_position_error": numbers, "residual_scale": st.one_of(numbers, junk),
    "width": numbers, "height": numbers, "camera": st.one_of(st.sampled_from(["overview", "top"]), junk),
    "render_mode": st.one_of(st.none(), junk),
}


@SETTINGS
@given(kwargs=st.fixed_dictionaries({}, optional=KWARGS))
def test_any_kwargs_build_a_usable_env_or_raise_a_value_error(kwargs):
    kwargs = {**FAST, **kwargs}
    try:
        env = ScaraTrackEnv(**kwargs)
    except ValueError as exc:  # before anything runs, naming the argument it refuses
        assert any(k in str(exc) for k in kwargs), exc
        return
    try:
        _usable(env)
    except ValueError as exc:  # a reset may refuse what only an episode reveals, naming it
        assert any(k in str(exc) for k in ("window", "control_dt", "payload", "hold_time")), exc


@SETTINGS
@given(options=st.one_of(st.none(), st.dictionaries(st.sampled_from(["payload_mass", "trajectory", "seed", "x"]),
                                                    st.one_of(numbers, junk), max_size=3)))
@example(options={"payload_mass": 10**400})  # beyond float64: it raised OverflowError (found by this test)
def test_any_reset_options_reset_or_raise_and_leave_the_env_usable(options):
    env = ScaraTrackEnv(**FAST)
    try:
        obs, info = env.reset(seed=1, options=options)
        assert env.observation_space.contains(obs)
        if options and options.get("payload_mass") is not None:
            assert info["payload_mass"] == float(options["payload_mass"])
    except ValueError:
        pass
    _usable(env)


def test_a_trajectory_option_is_used():
    path = Trajectory(np.array([[0.5, 0.2, 0.3, 0.0], [0.55, 0.25, 0.35, 0.2]]), ["stop", "stop"],
                      segment_time=0.5, blend_time=0.2)
    env = ScaraTrackEnv(**FAST)
    _, info = env.reset(seed=0, options={"trajectory": path})
    np.testing.assert_allclose(info["x_ref"], [0.5, 0.2, 0.3, 0.0], atol=1e-12)
