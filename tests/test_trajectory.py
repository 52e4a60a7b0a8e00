"""The trajectory planner: exact stops, bounded via misses, continuity, derivatives, arcs, reachability."""

import math
import re

import numpy as np
import pytest

from scara_gym import kinematics
from scara_gym.params import ScaraParams
from scara_gym.trajectory import (
    REPORT_POINTS,
    Trajectory,
    load_path,
    random_path,
    report_trajectory,
    save_path,
)

GRID = 1e-4  # s: fine grid for continuity checks


@pytest.fixture(scope="module")
def report():
    return report_trajectory()


@pytest.fixture(scope="module")
def fine(report):
    t = np.arange(-0.5, report.duration + 0.5, GRID)
    return (t, *report.sample(t))


def _switch_times(traj):
    """Times where the trapezoids switch phase (acceleration may jump there)."""
    out = []
    for j in range(len(traj.points) - 1):
        t0, t1 = traj.segment_window(j)
        out += [t0, t0 + traj.blend_time, t1 - traj.blend_time, t1]
    return np.array(out)


def test_report_path_is_table_4_1(report):
    assert len(report.points) == 21
    np.testing.assert_array_equal(report.points[:, :3], [p[:3] for p in REPORT_POINTS])
    assert report.marks.count("via") == 9 and report.marks.count("circle") == 1
    assert report.marks[2] == "circle"
    np.testing.assert_array_equal(report.points[0], report.points[-1])  # start = end, φ included
    assert report.duration == 40.0
    np.testing.assert_array_equal(report.knot_times, 2.0 * np.arange(21))
    np.testing.assert_array_equal(report.points[:4, 3], [0, math.pi / 2, 0, math.pi / 2])


def test_stop_points_are_hit_exactly_at_rest(report):
    for k in report.stop_indices:
        x, xd, _ = report.sample(report.knot_times[k])
        assert np.abs(x - report.points[k]).max() <= 1e-12
        assert np.abs(xd).max() <= 1e-12


def test_via_points_are_missed_by_a_bounded_positive_distance(report, fine):
    t, x, _, _ = fine
    for k in report.via_indices:
        miss = np.linalg.norm(x[:, :3] - report.points[k, :3], axis=1).min()
        assert 0.0 < miss <= report.via_miss_bound(k)
        # at the knot time itself the bound holds too, and the motion does not stop there
        xk, xdk, _ = report.sample(report.knot_times[k])
        assert np.linalg.norm(xk[:3] - report.points[k, :3]) <= report.via_miss_bound(k)
        assert np.linalg.norm(xdk[:3]) > 0.01


def _is_continuous(x, xd, xdd, grid=GRID):
    """Mean-value test on a grid: a continuous signal with bounded derivative moves at most max|derivative|·grid
    between grid points (a jump in x or ẋ breaks it)."""
    vmax, amax = np.abs(xd).max(), np.abs(xdd).max()
    return bool(np.abs(np.diff(x, axis=0)).max() <= vmax * grid * (1 + 1e-6)
                and np.abs(np.diff(xd, axis=0)).max() <= amax * grid * (1 + 1e-6))


def test_position_and_velocity_are_continuous(report, fine):
    t, x, xd, xdd = fine
    assert _is_continuous(x, xd, xdd)
    # and the same holds straight across every knot and blend end
    eps = 1e-9
    for ts in _switch_times(report):
        (a, va, _), (b, vb, _) = report.sample(ts - eps), report.sample(ts + eps)
        assert np.abs(a - b).max() < 1e-7 and np.abs(va - vb).max() < 1e-7


def test_acceleration_is_bounded_by_the_documented_maximum(report, fine):
    t, _, _, xdd = fine
    acc = np.linalg.norm(xdd[:, :3], axis=1)
    assert (acc <= report.acceleration_bound(t) + 1e-12).all()
    assert acc.max() <= report.max_acceleration + 1e-12
    assert report.max_acceleration < 2.0  # m/s²: a gentle path, as the report's figures show


def test_derivatives_are_finite_differences(report):
    h = 1e-6
    t = np.linspace(0.01, report.duration - 0.01, 4001)
    sw = _switch_times(report)
    smooth = np.min(np.abs(t[:, None] - sw[None, :]), axis=1) > 10 * h
    x, xd, xdd = report.sample(t)
    xp, xdp, _ = report.sample(t + h)
    xm, xdm, _ = report.sample(t - h)
    np.testing.assert_allclose((xp - xm) / (2 * h), xd, atol=1e-7)
    np.testing.assert_allclose(((xdp - xdm) / (2 * h))[smooth], xdd[smooth], atol=1e-6)


def test_circular_portion_lies_on_its_circle(report):
    for seg in (1, 2):  # 2 -> 3 and 3 -> 4
        centre, radius = report.arc(seg)
        t0, t1 = report.segment_window(seg)
        # outside the blend windows the path is the arc alone
        lo = t0 + (report.blend_time if report.marks[seg] == "via" else 0.0)
        hi = t1 - (report.blend_time if report.marks[seg + 1] == "via" else 0.0)
        x, xd, _ = report.sample(np.linspace(lo, hi, 2001))
        np.testing.assert_allclose(np.linalg.norm(x[:, :3] - centre, axis=1), radius, atol=1e-9)
        np.testing.assert_allclose(x[:, 2], 0.0, atol=1e-12)  # in the plane z = 0
        # the velocity is tangent to the circle
        np.testing.assert_allclose(np.einsum("ij,ij->i", x[:, :3] - centre, xd[:, :3]), 0.0, atol=1e-9)
    centre, radius = report.arc(1)
    # the circle goes through points 2, 3 and 4 (circumcentre of the three points, solved here independently)
    p2, p3, p4 = (report.points[i, :2] for i in (1, 2, 3))
    A = 2 * np.array([p3 - p2, p4 - p3])
    b = np.array([p3 @ p3 - p2 @ p2, p4 @ p4 - p3 @ p3])
    np.testing.assert_allclose(centre[:2], np.linalg.solve(A, b), atol=1e-12)
    assert report.arc(0) is None and report.arc(3) is None


def test_holds_end_points_at_rest_outside_the_path(report):
    for t, k in ((-3.0, 0), (0.0, 0), (report.duration, -1), (report.duration + 7.0, -1)):
        x, xd, xdd = report.sample(t)
        np.testing.assert_array_equal(x, report.points[k])
        assert not xd.any() and not xdd.any()


def test_batched_and_scalar_sampling_agree(report):
    t = np.linspace(-1, 41, 97)
    xb, vb, ab = report.sample(t)
    for i, ti in enumerate(t):
        x, v, a = report.sample(float(ti))
        np.testing.assert_array_equal(x, xb[i])
        np.testing.assert_array_equal(v, vb[i])
        np.testing.assert_array_equal(a, ab[i])


# Timing rule, derived from the windows: segment j's window is T_j + Δt'/2 per via end and must hold two ramps of
# Δt' each, so T ≥ 2Δt' between non-via points, 1.5Δt' with one via end, Δt' between two via points.
# (marks, segment times with None for the segment under test, bound factor, the bound as the message prints it)
TIMING_CASES = [
    (["stop", "stop"], [None], 2.0, "1.4"),
    (["stop", "via", "stop"], [None, 3.0], 1.5, "1.05"),
    (["stop", "via", "stop"], [3.0, None], 1.5, "1.05"),
    (["stop", "via", "via", "stop"], [3.0, None, 3.0], 1.0, "0.7"),
    (["stop", "circle", "stop"], [None, 3.0], 2.0, "1.4"),  # a circle point is not a via point
    (["stop", "via", "circle", "stop"], [3.0, None, 3.0], 1.5, "1.05"),
]
TIMING_POINTS = [[0.5, 0.0, 0.2, 0.0], [0.6, 0.3, 0.3, 0.5], [0.4, 0.45, 0.25, 0.0], [0.3, 0.6, 0.3, 0.3]]


def _timed(marks, times, t_seg, blend=0.7):
    pts = TIMING_POINTS[:len(marks)]
    return Trajectory(pts, marks, [t_seg if t is None else t for t in times], blend_time=blend)


@pytest.mark.parametrize("marks, times, factor, printed", TIMING_CASES)
def test_segment_just_below_the_timing_rule_is_refused_naming_it(marks, times, factor, printed):
    j = times.index(None)
    named = rf"segment {j + 1}->{j + 2} \(points {j + 1} '{marks[j]}' and {j + 2} '{marks[j + 1]}'\)"
    with pytest.raises(ValueError, match=rf"{named} cannot be timed.* < {printed} s = {factor:g}·blend_time"):
        _timed(marks, times, factor * 0.7 * (1 - 1e-6))


@pytest.mark.parametrize("marks, times, factor, printed", TIMING_CASES)
@pytest.mark.parametrize("scale", [1.0, "printed", 1 + 1e-6])
def test_segment_at_or_above_the_timing_rule_is_continuous_and_stops(marks, times, factor, printed, scale):
    t_seg = float(printed) if scale == "printed" else factor * 0.7 * scale
    traj = _timed(marks, times, t_seg)
    t = np.arange(-0.1, traj.duration + 0.1, GRID)
    assert _is_continuous(*traj.sample(t))
    for k in traj.stop_indices:
        x, xd, _ = traj.sample(traj.knot_times[k])
        assert np.abs(x - traj.points[k]).max() <= 1e-12 and np.abs(xd).max() <= 1e-12


def test_stop_to_stop_segment_at_the_bound_does_not_overshoot():
    a, b = np.array(TIMING_POINTS[0][:3]), np.array(TIMING_POINTS[1][:3])
    traj = _timed(["stop", "stop"], [None], 1.4)
    x, _, _ = traj.sample(np.arange(0.0, 1.4 + GRID, GRID))
    u = (x[:, :3] - a) @ (b - a) / np.dot(b - a, b - a)  # position along the segment, 0 at a, 1 at b
    assert u.min() >= -1e-12 and u.max() <= 1 + 1e-12
    np.testing.assert_allclose(x[:, :3], a + u[:, None] * (b - a), atol=1e-12)  # on the line


def test_timing_rule_allows_round_off_of_a_printed_bound():
    # 1.5 · 0.2 = 0.30000000000000004 in floating point: a hand-written 0.3 s is at the bound, not below it
    traj = _timed(["stop", "via", "stop"], [None, 3.0], 0.3, blend=0.2)
    assert _is_continuous(*traj.sample(np.arange(0.0, traj.duration, GRID)))


def test_the_issue_path_is_refused():
    with pytest.raises(ValueError, match=r"segment 1->2 .*cannot be timed.*< 1.4 s"):
        Trajectory([[0.5, 0, 0.2, 0], [0.6, 0.3, 0.3, 0]], ["stop", "stop"], segment_time=1.0)


def test_continuity_criterion_catches_an_untimed_segment(monkeypatch):
    """The criterion of the tests above fails on the path the rule refuses (built with the rule switched off)."""
    import scara_gym.trajectory as trajectory

    monkeypatch.setattr(trajectory, "_check_timing", lambda *args: None)
    traj = Trajectory([[0.5, 0, 0.2, 0], [0.6, 0.3, 0.3, 0]], ["stop", "stop"], segment_time=1.0)
    assert not _is_continuous(*traj.sample(np.arange(-0.1, 1.1, GRID)))
    traj = _timed(["stop", "stop"], [None], 1.4 * 0.99)  # 1 % short
    assert not _is_continuous(*traj.sample(np.arange(-0.1, 1.5, GRID)))


def test_path_without_via_points_stops_at_every_point():
    pts = np.array([[0.5, 0.0, 0.2, 0.0], [0.6, 0.2, 0.3, 0.5], [0.4, 0.3, 0.1, 0.0], [0.5, -0.2, 0.2, 1.0]])
    traj = Trajectory(pts, ["stop"] * 4, segment_time=[1.5, 2.0, 2.5], blend_time=0.5)
    assert traj.duration == 6.0
    for k, tk in enumerate(traj.knot_times):
        x, xd, _ = traj.sample(tk)
        assert np.abs(x - pts[k]).max() <= 1e-12 and np.abs(xd).max() == 0.0
    # between two stops the motion is a straight line
    t = np.linspace(0, 1.5, 50)
    x, _, _ = traj.sample(t)
    d = pts[1, :3] - pts[0, :3]
    resid = np.cross(x[:, :3] - pts[0, :3], d)
    np.testing.assert_allclose(resid, 0.0, atol=1e-12)


def test_trapezoid_cruise_rule():
    pts = np.array([[0.5, 0.0, 0.2], [0.8, 0.0, 0.2]])
    traj = Trajectory(pts, ["stop", "stop"], segment_time=2.0, blend_time=0.7)
    _, xd, xdd = traj.sample(np.array([0.35, 1.0, 1.65]))
    v_c = 0.3 / (2.0 - 0.7)  # L / (T - Δt')
    np.testing.assert_allclose(xd[1, 0], v_c)
    np.testing.assert_allclose(xdd[:, 0], [v_c / 0.7, 0.0, -v_c / 0.7])


def test_whole_report_path_is_reachable(report):
    t = np.arange(0, report.duration, 0.01)
    x, _, _ = report.sample(t)
    q = kinematics.inverse(x, ScaraParams(), elbow=report.elbow)  # raises if any sample is unreachable
    np.testing.assert_allclose(kinematics.forward(q, ScaraParams()), x, atol=1e-12)


def test_joint_reference_is_consistent_with_the_operational_one(report):
    p = ScaraParams()
    t = np.linspace(0.3, 39.7, 500)
    q, qd, qdd = report.sample_joint(t)
    x, xd, xdd = report.sample(t)
    J, Jd = kinematics.jacobian(q, p), kinematics.jacobian_dot(q, qd, p)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", J, qd), xd, atol=1e-10)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", J, qdd) + np.einsum("nij,nj->ni", Jd, qd), xdd, atol=1e-9)


def test_random_paths_are_reachable_and_of_the_same_kind():
    """20 draws (the benchmark's number of held-out paths): 100 showed nothing more and cost 11 s."""
    rng = np.random.default_rng(2024)
    p = ScaraParams()
    for _ in range(20):
        traj = random_path(rng)
        assert len(traj.points) == 21 and traj.duration == 40.0
        assert "circle" in traj.marks and "via" in traj.marks
        assert _obeys_timing_rule(traj)
        t = np.arange(0, traj.duration, 0.02)
        x, _, _ = traj.sample(t)
        kinematics.inverse(x, p, elbow=traj.elbow)


def _obeys_timing_rule(traj):
    """Every segment time at least (2 − 0.5 · number of via ends) · Δt' (the rule derived above)."""
    vias = [(a == "via") + (b == "via") for a, b in zip(traj.marks[:-1], traj.marks[1:], strict=True)]
    return bool((traj.segment_times >= (2.0 - 0.5 * np.array(vias)) * traj.blend_time).all())


@pytest.mark.parametrize("via_fraction", [0.45, 0.0])  # 0: every draw is all stops until made timeable
def test_random_paths_with_short_segments_give_every_segment_a_via_end(via_fraction):
    rng = np.random.default_rng(11)
    for _ in range(3):
        # 1.05 s <= 1.35 s < 1.4 s: a stop-stop segment is untimeable, one with a via end is not
        traj = random_path(rng, n_points=6, segment_time=1.35, via_fraction=via_fraction, max_tries=1000)
        assert all("via" in pair for pair in zip(traj.marks[:-1], traj.marks[1:], strict=True))
        assert _obeys_timing_rule(traj) and "circle" in traj.marks
        assert _is_continuous(*traj.sample(np.arange(-0.1, traj.duration + 0.1, GRID)))


@pytest.mark.parametrize("n", [5, 6, 7])
def test_timeable_marks_only_turn_stops_into_vias_until_every_segment_has_one(n):
    from itertools import product

    from scara_gym.trajectory import _timeable_marks

    for k in range(1, n - 1):
        for inner in product(("stop", "via"), repeat=n - 2):
            marks = ["stop", *inner, "stop"]
            marks[k] = "circle"
            out = _timeable_marks(marks, k)
            if k in (1, n - 2):  # a circle (non-via) point next to an end point: no marks can time it
                assert out is None
                continue
            assert all("via" in pair for pair in zip(out[:-1], out[1:], strict=True))
            assert all(a == b or (a, b) == ("stop", "via") for a, b in zip(marks, out, strict=True))
            assert out[0] == out[-1] == "stop" and out[k] == "circle"


@pytest.mark.parametrize("kwargs, match", [
    ({"segment_time": 1.0}, r"segment_time .*at least 1.5·blend_time = 1.05 s"),
    ({"segment_time": 1.2, "n_points": 4}, r"n_points must be >= 5"),
    ({"segment_time": 1e6}, r"MAX_SEGMENT_TIME"),
    ({"segment_time": True}, r"segment_time must hold numbers"),
    ({"n_points": 400}, r"MAX_DURATION"),
    ({"n_points": True}, r"n_points must hold numbers"),
    ({"n_points": float("nan")}, r"n_points must be an integer"),
    ({"n_points": 5.5}, r"n_points must be an integer"),
    ({"blend_time": "0.7"}, r"blend_time must hold numbers"),
    ({"via_fraction": 1.5}, r"via_fraction must be in \[0, 1\]"),
    ({"via_fraction": float("nan")}, r"via_fraction must be in"),
    ({"max_tries": 0}, r"max_tries must be a positive integer"),
    ({"max_tries": 2.5}, r"max_tries must be a positive integer"),
    ({"params": {}}, r"params must be a ScaraParams"),
])
def test_bad_random_path_arguments_are_refused_before_any_draw(kwargs, match):
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    with pytest.raises(ValueError, match=match):
        random_path(rng, **kwargs)
    assert rng.bit_generator.state == state  # nothing drawn


def test_random_paths_are_deterministic():
    a = random_path(np.random.default_rng(7))
    b = random_path(np.random.default_rng(7))
    c = random_path(np.random.default_rng(8))
    np.testing.assert_array_equal(a.points, b.points)
    assert a.marks == b.marks
    assert not np.array_equal(a.points, c.points)


def test_toml_round_trip(tmp_path, report):
    f = tmp_path / "path.toml"
    save_path(report, f)
    back = load_path(f)
    np.testing.assert_array_equal(back.points, report.points)
    assert back.marks == report.marks and back.duration == report.duration
    t = np.linspace(0, 40, 333)
    np.testing.assert_array_equal(back.sample(t)[0], report.sample(t)[0])


def test_toml_file_by_hand(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text('segment_time = 1.5\nblend_time = 0.4\n[[points]]\nx = 0.5\ny = 0.0\nz = 0.1\n'
                 '[[points]]\nx = 0.6\ny = 0.2\nz = 0.2\nmark = "via"\n[[points]]\nx = 0.4\ny = 0.3\nz = 0.3\n')
    traj = load_path(f)
    assert traj.marks == ("stop", "via", "stop") and traj.duration == 3.0 and traj.blend_time == 0.4


@pytest.mark.parametrize("points, marks, kwargs, match", [
    ([[0.5, 0, 0.2], [1.5, 0, 0.2]], ["stop", "stop"], {}, "point 2 .*not reachable.*radius"),
    ([[0.5, 0, 0.2], [0.6, 0, 5.0]], ["stop", "stop"], {}, "point 2 .*not reachable.*d3"),
    ([[0.5, 0, 0.2], [0.6, float("nan"), 0.2]], ["stop", "stop"], {}, "point 2 is not finite"),
    ([[0.5, 0, 0.2], [0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop"] * 3, {}, "points 1 and 2 are duplicates"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"segment_time": 0.0}, "segment_time"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"segment_time": -1.0}, "segment_time"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"blend_time": 0.0}, "blend_time"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"blend_time": 3.0}, "blend_time"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["via", "stop"], {}, "first and last"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "jump"], {}, "mark must be one of"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2], [0.7, 0, 0.2]], ["stop", "circle", "stop"], {}, "collinear"),
    ([[0.5, 0.3, 0.2], [0.6, 0, 0.2]], ["stop"], {}, "one entry per point"),
    # the straight segment from (0.5, 0.3) to (-0.5, -0.3) passes the base axis, inside the arm's inner radius
    ([[0.5, 0.3, 0.2], [-0.5, -0.28, 0.2]], ["stop", "stop"], {}, "segment 1->2"),
    # the edge of the reach, r = a1 + a2 = 1 m (θ2 = 0: J_A singular), straight out and at 53.13°
    ([[0.5, 0, 0.2], [1.0, 0, 0.2]], ["stop", "stop"], {}, r"point 2 .*edge of the reach.*planar radius 1 m"),
    ([[0.5, 0, 0.2], [0.6, 0.8, 0.2]], ["stop", "stop"], {}, r"point 2 .*edge of the reach"),
    ([[0.5, 0, 0.2], [1.0 + 1e-13, 0, 0.2]], ["stop", "stop"], {}, r"point 2 .*edge of the reach"),
    # times: too long for the reference tables, booleans and strings are not numbers
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"segment_time": 1e6}, r"segment_time .*at most.* 60 s"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"segment_time": 60.001}, r"MAX_SEGMENT_TIME = 60 s"),
    ([[0.3 + 0.05 * k, 0, 0.2] for k in range(12)], ["stop"] * 12, {"segment_time": 55.0}, r"MAX_DURATION = 600 s"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"segment_time": True}, r"segment_time must hold numbers"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"segment_time": "2.0"}, r"segment_time must hold numbers"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"segment_time": [2.0, 2.0]}, r"segment_time .*one per"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"segment_time": float("inf")}, r"segment_time .*finite"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"blend_time": True}, r"blend_time must hold numbers"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"blend_time": None}, r"blend_time must hold numbers"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"blend_time": [0.7]}, r"blend_time must be one number"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"blend_time": float("nan")}, r"blend_time .*finite"),
    # points: not numbers, ragged, empty, overflowing
    ([[0.5, 0, 0.2], [0.6, True, 0.2]], ["stop", "stop"], {}, r"points must hold numbers"),
    ([[0.5, 0, 0.2], ["0.6", 0, 0.2]], ["stop", "stop"], {}, r"points must hold numbers"),
    ([[0.5, 0, 0.2], [0.6, 0]], ["stop", "stop"], {}, r"points must be a number or a regular array"),
    ([], [], {}, r"points must have shape \(N, 3\)"),
    ([[0.5, 0, 0.2]], ["stop"], {}, r"at least 2 points"),
    ([[1e308, 0, 0.2], [-1e308, 0, 0.2]], ["stop", "stop"], {"check_reachable": False}, r"point 1 .*MAX_COORDINATE"),
    ([[0.5, 0, 0.2, 0], [0.6, 0, 0.2, -1e6 - 1]], ["stop", "stop"], {"check_reachable": False}, "point 2 .*1e\\+06"),
    # timeable (T = 2Δt') but shorter than a physics step (Δt' = 1e-160 s made a = 1e319 m/s², NaN samples)
    ([[0.5, 0, 0.2], [0.5001, 0, 0.2]], ["stop", "stop"], {"segment_time": 2e-160, "blend_time": 1e-160},
     r"blend_time must be at least MIN_BLEND_TIME = 0.001 s"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"blend_time": 0.999e-3}, r"MIN_BLEND_TIME"),
    ([[0.5, 0, 0.2], [0.5, 0, 0.2, 1.0][:3]], ["stop", "stop"], {}, "are duplicates"),
    # marks and the other arguments
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], "stopstop", {}, r"marks must be a sequence"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], None, {}, r"marks must be a sequence"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", None], {}, r"point 2: mark must be one of"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"elbow": 0}, r"elbow must be \+1 or -1"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"elbow": True}, r"elbow must be \+1 or -1"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"params": "default"}, r"params must be a ScaraParams"),
    ([[0.5, 0, 0.2], [0.6, 0, 0.2]], ["stop", "stop"], {"check_reachable": "no"}, r"check_reachable must be a bool"),
])
def test_bad_user_paths_are_rejected(points, marks, kwargs, match):
    with pytest.raises(ValueError, match=match):
        Trajectory(points, marks, **kwargs)


def test_the_shortest_blend_time_and_the_extreme_coordinates_are_accepted():
    traj = Trajectory([[0.5, 0, 0.2], [0.6, 0, 0.2], [0.6, 0.1, 0.2]], ["stop", "via", "stop"], 1.5e-3, 1e-3)
    t = np.arange(0.0, traj.duration, 1e-6)
    assert _is_continuous(*traj.sample(t), grid=1e-6)
    far = Trajectory([[1e6, -1e6, 1e6, -1e6], [-1e6, 1e6, -1e6, 1e6]], ["stop", "stop"], check_reachable=False)
    x, xd, xdd = far.sample(np.linspace(0.0, 2.0, 2001))
    assert np.isfinite(x).all() and np.abs(x).max() == 1e6


def test_a_point_just_inside_the_reach_is_accepted_with_a_finite_joint_reference():
    traj = Trajectory([[0.5, 0, 0.2], [1.0 - 1e-9, 0, 0.2]], ["stop", "stop"])
    q, qd, qdd = traj.sample_joint(np.linspace(0.0, traj.duration, 2001))
    assert np.isfinite(q).all() and np.isfinite(qd).all() and np.isfinite(qdd).all()
    x, _, _ = traj.sample(traj.duration)
    np.testing.assert_allclose(kinematics.forward(q[-1], ScaraParams()), x, atol=1e-9)


def test_bad_path_files_are_rejected(tmp_path):
    with pytest.raises(ValueError, match="cannot be read"):
        load_path(tmp_path / "missing.toml")
    f = tmp_path / "bad.toml"
    f.write_text("[[points]]\nx = 0.5\ny = 0.1\n")
    with pytest.raises(ValueError, match="lacks"):
        load_path(f)


POINT_A, POINT_B = "[[points]]\nx = 0.5\ny = 0.0\nz = 0.2\n", "[[points]]\nx = 0.6\ny = 0.3\nz = 0.3\n"


@pytest.mark.parametrize("text, match", [
    ("segment_time = true\n" + POINT_A + POINT_B, r"segment_time must be a number or a list of numbers, got True"),
    ("segment_time = [2.0, false]\n" + POINT_A + POINT_B, r"segment_time must be a number"),
    ('segment_time = "2.0"\n' + POINT_A + POINT_B, r"segment_time must be a number"),
    ("blend_time = true\n" + POINT_A + POINT_B, r"blend_time must be a number, got True"),
    ("blend_time = [0.7]\n" + POINT_A + POINT_B, r"blend_time must be a number"),
    ("segment_time = 1e6\n" + POINT_A + POINT_B, r"MAX_SEGMENT_TIME = 60 s"),
    ("segment_time = 1.0\n" + POINT_A + POINT_B, r"segment 1->2 .*cannot be timed.*< 1.4 s"),
    (POINT_A + POINT_B.replace("y = 0.3", "y = 0.3\nMark = 'via'"),
     r"point 2: unknown key\(s\) \['Mark'\]; the known keys are \['x', 'y', 'z', 'phi', 'mark'\]"),
    ("segment_tim = 1.5\n" + POINT_A + POINT_B, r"unknown key\(s\) \['segment_tim'\]; the known keys are"),
    (POINT_A + POINT_B.replace("x = 0.6", "x = true"), r"point 2: x must be a number, got True"),
    (POINT_A + POINT_B.replace("x = 0.6", 'x = "0.6"'), r"point 2: x must be a number, got '0.6'"),
    (POINT_A + POINT_B.replace("x = 0.6", "x = 1" + "0" * 400), r"point 2: x must be a number"),
    (POINT_A + POINT_B.replace("x = 0.6", "x = 0.6\nphi = 1979-05-27"), r"point 2: phi must be a number"),
    (POINT_A + POINT_B.replace("x = 0.6", "x = nan"), r"point 2 is not finite"),
    (POINT_A + POINT_B.replace("x = 0.6", "x = 1e400"), r"point 2 is not finite"),  # TOML reads it as inf
    (POINT_A + POINT_B.replace("y = 0.3", "y = 0.3\nmark = 3"), r"point 2: mark must be a string"),
    (POINT_A + POINT_B.replace("y = 0.3", 'y = 0.3\nmark = "Via"'), r"point 2: mark must be one of"),
    (POINT_A + POINT_B.replace("x = 0.6\ny = 0.3", "x = 1.0\ny = 0.0"), r"point 2 .*edge of the reach"),
    (POINT_A + POINT_A, r"points 1 and 2 are duplicates"),
    (POINT_A, r"at least 2 points"),
    ("points = []\n", r"needs a \[\[points\]\] array of tables"),
    ("points = [1, 2]\n", r"point 1 must be a table"),
    ("[points]\nx = 0.5\n", r"needs a \[\[points\]\] array of tables"),
    ("", r"needs a \[\[points\]\]"),
    ("a = " + "[" * 5000 + "]" * 5000 + "\n", r"nests deeper than 32 levels"),  # beyond the parser's recursion
    ("a = " + "[" * 40 + "]" * 40 + "\n", r"nests deeper than 32 levels"),  # within it, beyond the cap
    ("x = = 1\n", r"not valid TOML"),
])
def test_bad_path_file_contents_are_refused_naming_the_file(tmp_path, text, match):
    f = tmp_path / "bad.toml"
    f.write_text(text, encoding="utf-8")
    with pytest.raises(ValueError, match=rf"^path file {re.escape(repr(str(f)))}.*{match}"):
        load_path(f)


def test_binary_and_oversized_path_files_are_refused_naming_the_file(tmp_path):
    f = tmp_path / "binary.toml"
    f.write_bytes(b"segment_time = 2.0\n\xff\xfe\x00\x81 = 1\n")
    with pytest.raises(ValueError, match=rf"path file {re.escape(repr(str(f)))}: not UTF-8"):
        load_path(f)
    f = tmp_path / "big.toml"
    f.write_text(POINT_A + POINT_B + "#" * (1 << 20))  # valid TOML, past the 1 MiB bound
    with pytest.raises(ValueError, match=r"big.toml': larger than 1048576 bytes"):
        load_path(f)
    f.write_text(POINT_A + POINT_B + "#" * ((1 << 20) - len(POINT_A + POINT_B) - 1) + "\n")  # exactly 1 MiB: read
    assert load_path(f).marks == ("stop", "stop")


@pytest.mark.parametrize("path, match", [
    (None, r"path must be a str or a path-like object, got NoneType"),
    (42, r"path must be a str or a path-like object, got int"),
    ("bad\0name.toml", r"path file .*cannot be read"),
])
def test_bad_path_arguments_are_refused(path, match):
    with pytest.raises(ValueError, match=match):
        load_path(path)


def test_a_directory_is_not_a_path_file(tmp_path):
    with pytest.raises(ValueError, match=rf"path file {re.escape(repr(str(tmp_path)))}: cannot be read"):
        load_path(tmp_path)


def test_bad_sample_times_and_rng():
    traj = report_trajectory()
    with pytest.raises(ValueError, match="finite"):
        traj.sample(float("nan"))
    with pytest.raises(ValueError, match="Generator"):
        random_path(42)


def test_content_key_identifies_equal_paths():
    assert report_trajectory().key == report_trajectory().key
    assert random_path(np.random.default_rng(1)).key != report_trajectory().key
