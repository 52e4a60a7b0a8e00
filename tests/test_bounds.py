"""Every row of the env's table of bounds (scara_gym.bounds) tried at its bound and beyond (issue 28)."""

from __future__ import annotations

import math

import pytest

from scara_gym.bounds import BOUNDS, table
from scara_gym.env import ScaraTrackEnv

FAST = {"control_dt": 0.01, "hold_time": 0.0}


def _kwargs(name: str, value: float) -> tuple[dict, str]:
    """The env kwargs that set the bound ``name`` to ``value``, and the kwarg the error must name."""
    if name.startswith("force_pulse"):
        t, d = (value, 0.1) if name.endswith("t_start") else (1.0, value)
        return {"force_pulse": (t, d, (1.0, 0.0, 0.0))}, name
    if name.endswith("_range"):
        return {name: (BOUNDS[name].low if not BOUNDS[name].low_open else 1e-9, value)}, name
    if name == "residual_headroom":  # a residual to cut: an inner controller's
        import scara_baselines

        return {name: value, "inner_controller": scara_baselines.make("pd_gravity")}, name
    return {name: value}, name


@pytest.mark.parametrize("name", list(BOUNDS))
def test_at_its_bound_the_env_builds(name):
    high = BOUNDS[name].high
    kwargs, _ = _kwargs(name, high)
    if name == "force_pulse t_start":  # a pulse must start within the path (45 s): its table bound is an episode's
        kwargs = {"force_pulse": (40.0, 0.1, (1.0, 0.0, 0.0))}
    if name == "force_pulse duration":
        kwargs = {"force_pulse": (1.0, 30.0, (1.0, 0.0, 0.0))}
    ScaraTrackEnv(**{**FAST, **kwargs})


@pytest.mark.parametrize("name", list(BOUNDS))
@pytest.mark.parametrize("beyond", ["just", 1e308, 10**400, 2**70, -1e-3, math.nan, math.inf])
def test_beyond_its_bound_a_value_error_names_it(name, beyond):
    b = BOUNDS[name]
    value = b.high * (1 + 1e-9) + 1e-12 if beyond == "just" else beyond
    # (every value tried lies outside the row's range: the parametrisation's premise, not a skip)
    assert not (isinstance(value, float) and math.isfinite(value) and (b.low < value <= b.high
                                                                       or (value == b.low and not b.low_open)))
    kwargs, named = _kwargs(name, value)
    with pytest.raises(ValueError, match=named.split()[0]):
        ScaraTrackEnv(**{**FAST, **kwargs})


def test_the_table_lists_every_row():
    text = table()
    assert all(f"`{name}`" in text for name in BOUNDS)
