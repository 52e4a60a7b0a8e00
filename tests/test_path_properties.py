"""Property tests: any path file or Trajectory argument gives a clear ValueError or a valid Trajectory.

Valid means: the sampled reference is finite and continuous (a mean-value criterion on a uniform grid fine enough
for every ramp), every stop point is reached at rest at its knot time, every via point is missed by at most its
documented bound, and, for a path checked for reachability, the joint reference is finite and maps back onto the
operational one (k(q) = x, J q̇ = ẋ, J q̈ + J̇ q̇ = ẍ). Clear means: the error names the file, or the argument, point
or segment at fault.
"""

import datetime
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from scara_gym import kinematics
from scara_gym.trajectory import MARKS, REPORT_BLEND_TIME, Trajectory, load_path

SETTINGS = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
N_GRID = 8000  # samples of the continuity grid over a whole path, at least 4 per blend time


def _is_continuous(x, xd, xdd, grid):
    """No jump on a grid of step h: |Δx| ≤ h·(max|ẋ| + 2h·max|ẍ|) and |Δẋ| ≤ 2h·max|ẍ| (the maxima over the
    samples; the factors 2 allow for a peak between two samples, the grid resolving every ramp)."""
    vmax, amax = np.abs(xd).max(), np.abs(xdd).max()
    return bool(np.abs(np.diff(x, axis=0)).max() <= grid * (vmax + 2 * grid * amax) * (1 + 1e-9)
                and np.abs(np.diff(xd, axis=0)).max() <= 2 * grid * amax * (1 + 1e-9))


def _assert_valid(traj: Trajectory, reachable: bool) -> None:
    """The properties of a valid Trajectory (module docstring)."""
    span = traj.duration + 0.2
    n = max(N_GRID, int(math.ceil(4 * span / traj.blend_time)))
    t, grid = np.linspace(-0.1, traj.duration + 0.1, n, retstep=True)
    x, xd, xdd = traj.sample(t)
    assert np.isfinite(x).all() and np.isfinite(xd).all() and np.isfinite(xdd).all()
    assert _is_continuous(x, xd, xdd, grid)
    scale = 1.0 + np.abs(traj.points).max()
    xk, xdk, _ = traj.sample(traj.knot_times)
    for k, mark in enumerate(traj.marks):
        if mark == "via":
            assert np.linalg.norm(xk[k, :3] - traj.points[k, :3]) <= traj.via_miss_bound(k) * (1 + 1e-9) + 1e-12
        else:
            assert np.abs(xk[k] - traj.points[k]).max() <= 1e-12 * scale
            assert np.abs(xdk[k]).max() <= 1e-9 * scale
    if reachable:  # the joint reference exists and maps back onto the operational one: k(q), J q̇, J q̈ + J̇ q̇
        t = np.concatenate([np.linspace(0.0, traj.duration, 500), traj.knot_times])
        q, qd, qdd = traj.sample_joint(t)
        x, xd, xdd = traj.sample(t)
        assert np.isfinite(q).all() and np.isfinite(qd).all() and np.isfinite(qdd).all()
        J, Jd = kinematics.jacobian(q, traj.params), kinematics.jacobian_dot(q, qd, traj.params)
        np.testing.assert_allclose(kinematics.forward(q, traj.params), x, atol=1e-9)
        np.testing.assert_allclose(np.einsum("nij,nj->ni", J, qd), xd, atol=1e-6 * (1 + np.abs(xd).max()))
        np.testing.assert_allclose(np.einsum("nij,nj->ni", J, qdd) + np.einsum("nij,nj->ni", Jd, qd), xdd,
                                   atol=1e-6 * (1 + np.abs(xdd).max()))


# ---- path files ----
JUNK = st.one_of(st.booleans(), st.text("abc0.5 ", max_size=4), st.integers(-10**30, 10**30),
                 st.floats(allow_nan=True, allow_infinity=True), st.just(datetime.date(1979, 5, 27)),
                 st.lists(st.floats(-2, 2), max_size=2), st.just({"a": 1}))
KEY = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,6}", fullmatch=True)


def _toml(value) -> str:
    """``value`` as TOML text (the few types the strategies make)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, int | str):
        return json.dumps(value)  # an int as is; a str as a basic string (JSON escapes are TOML's)
    if isinstance(value, datetime.date):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"


RARELY = st.sampled_from([False] * 9 + [True])  # one in ten
SELDOM = st.sampled_from([False] * 19 + [True])  # one in twenty
# planar radius [m] of a point: in or near the annulus of reach (0, a1 + a2 = 1 m), one in twenty exactly on its edge
RADIUS = SELDOM.flatmap(lambda edge: st.just(1.0) if edge else st.floats(0.25, 1.05))


@st.composite
def point_table(draw, index: int, interior: bool) -> dict:
    """The ``index``-th [[points]] table: mostly a plausible point in or near the reach, one in twenty with a key
    missing, a junk value or an unknown key; an end point (not ``interior``) keeps the default mark 'stop' 19 times
    in 20."""
    r, ang = draw(RADIUS), draw(st.floats(-1.6, 1.6)) + 0.1 * index  # equal draws, distinct points
    row = {"x": r * math.cos(ang), "y": r * math.sin(ang), "z": draw(st.floats(-0.1, 0.8))}
    if draw(st.booleans()):
        row["phi"] = draw(st.floats(-3.0, 3.0))
    if interior or draw(SELDOM):
        row["mark"] = draw(st.sampled_from(["stop", "via", "via", "circle"] if interior else MARKS))
    if draw(SELDOM):
        damage = draw(st.sampled_from(["junk", "drop", "extra"]))
        if damage == "junk":
            row[draw(st.sampled_from(["x", "y", "z", "phi", "mark"]))] = draw(JUNK)
        elif damage == "drop":
            row.pop(draw(st.sampled_from(["x", "y", "z"])))
        else:
            row[draw(KEY)] = draw(JUNK)
    return row


@st.composite
def path_text(draw) -> str:
    """A TOML path file: times (mostly numbers, sometimes junk or absent), 0 to 6 points, rarely an unknown key."""
    n = draw(st.sampled_from([2, 3, 4, 5, 6] * 4 + [0, 1]))
    rows = [draw(point_table(i, interior=0 < i < n - 1)) for i in range(n)]
    lines = []
    blend = draw(st.floats(0.05, 0.8))
    choice = draw(st.sampled_from(["good"] * 7 + ["junk", "absent"]))
    if choice != "absent":
        lines.append(f"blend_time = {_toml(blend if choice == 'good' else draw(JUNK))}")
    if choice == "absent":
        blend = REPORT_BLEND_TIME  # the file's default
    # segment times mostly above the timing rule's largest bound (2Δt'), sometimes around the bounds (1-2Δt')
    factor = st.one_of(st.floats(2.0, 5.0), st.floats(0.9, 2.1))
    seg = factor.map(lambda f: round(f * blend, 6))
    choice = draw(st.sampled_from(["good"] * 7 + ["junk", "absent"]))
    if choice != "absent":
        good = st.one_of(seg, st.lists(seg, min_size=max(0, n - 1), max_size=max(0, n - 1)))
        lines.append(f"segment_time = {_toml(draw(good if choice == 'good' else JUNK))}")
    if draw(RARELY):
        lines.append(f"{draw(KEY)} = {_toml(draw(JUNK))}")
    for row in rows:
        lines.append("[[points]]")
        lines += [f"{k} = {_toml(v)}" for k, v in row.items()]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def path_file(tmp_path_factory):
    return tmp_path_factory.mktemp("paths") / "path.toml"


@SETTINGS
@given(text=path_text())
def test_a_path_file_gives_a_clear_error_or_a_valid_trajectory(path_file, text):
    path_file.write_text(text, encoding="utf-8")
    try:
        traj = load_path(path_file)
    except ValueError as exc:
        assert str(path_file) in str(exc)  # the error names the file
        event(_kind(exc))
        return
    event("valid")
    _assert_valid(traj, reachable=True)


@settings(max_examples=60, deadline=None)
@given(raw=st.binary(max_size=200))
def test_arbitrary_bytes_give_a_clear_error_naming_the_file(path_file, raw):
    path_file.write_bytes(raw)  # 200 random bytes never hold a [[points]] array with x, y and z in each table
    with pytest.raises(ValueError) as info:
        load_path(path_file)
    assert str(path_file) in str(info.value)


# ---- Trajectory arguments ----
NUMBER = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([True, None, "0.5", 1e6 + 1, -1e6, 1e-300, 0, 10**400]))


@st.composite
def points_arg(draw):
    """Points as a list or an array: mostly (N, 3 or 4) plausible numbers (in or near the reach, or anywhere within
    ±1e6 for an unchecked path), sometimes a junk entry, a ragged row, an empty list or a bad width."""
    n = draw(st.sampled_from([2, 3, 4, 5] * 8 + [0, 1]))
    width = draw(st.sampled_from([4] * 4 + [3] * 4 + [2, 5]))
    wide = draw(SELDOM)
    rows = []
    for i in range(n):
        if wide:
            row = [draw(st.floats(-1e6, 1e6)) for _ in range(4)]
        else:
            r, ang = draw(RADIUS), draw(st.floats(-1.6, 1.6)) + 0.1 * i
            row = [r * math.cos(ang), r * math.sin(ang), draw(st.floats(-0.1, 0.8)), draw(st.floats(-3, 3))]
        row = row[:width] + [0.0] * (width - 4)
        if draw(SELDOM):
            row[draw(st.integers(0, width - 1))] = draw(NUMBER)
        if draw(SELDOM):
            row = row[:-1]  # ragged
        rows.append(row)
    if draw(st.booleans()):
        try:
            return np.array(rows, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            return rows
    return rows


@st.composite
def trajectory_args(draw) -> tuple:
    """(points, marks, segment_time, kwargs): mostly well-formed with times around and above the timing rule."""
    points = draw(points_arg())
    n = len(points)
    marks = ["stop"] + [draw(st.sampled_from(["via", "via", "stop", "circle"])) for _ in range(max(0, n - 2))] \
        + ["stop"] * (n > 1)
    if draw(SELDOM):
        marks = draw(st.one_of(st.just("stop" * n), st.lists(st.sampled_from([*MARKS, "jump", None]), max_size=6)))
    blend = draw(NUMBER) if draw(RARELY) else draw(st.floats(1e-3, 1.5))
    scale = blend if isinstance(blend, float) and 1e-3 <= blend <= 1.5 else REPORT_BLEND_TIME
    seg = st.one_of(st.floats(2.0, 5.0), st.floats(0.9, 2.1)).map(lambda f: f * scale)
    if draw(RARELY):
        segment_time = draw(st.one_of(NUMBER, st.floats(59.0, 61.0)))
    else:
        segment_time = draw(st.one_of(seg, st.lists(seg, min_size=max(0, n - 1), max_size=max(0, n - 1))))
    kwargs = {"blend_time": blend, "elbow": draw(st.sampled_from([-1] * 6 + [1] * 2 + [0, True, -1.0])),
              "check_reachable": draw(st.sampled_from([True, True, True, False, "no"]))}
    return points, marks, segment_time, kwargs


@SETTINGS
@given(args=trajectory_args())
def test_trajectory_arguments_give_a_clear_error_or_a_valid_trajectory(args):
    points, marks, segment_time, kwargs = args
    try:
        traj = Trajectory(points, marks, segment_time, **kwargs)
    except ValueError as exc:
        assert any(name in str(exc) for name in ("point", "segment", "mark", "blend_time", "elbow", "check_reachable"))
        event(_kind(exc))
        return
    event("valid")
    _assert_valid(traj, reachable=kwargs["check_reachable"] is True)


def _kind(exc: ValueError) -> str:
    """A coarse label of an error for the statistics (``--hypothesis-show-statistics``)."""
    text = str(exc).split("': ", 1)[-1]
    for word in ("duplicates", "cannot be timed", "not reachable", "reachable workspace", "edge", "unknown key",
                 "must be a number", "must hold numbers", "lacks", "mark", "collinear", "finite", "shape",
                 "segment_time", "blend_time"):
        if word in text:
            return f"error: {word}"
    return "error: other"
