"""Operational-space trajectories through points (report Chapter 4): straight and circular segments, trapezoidal
timing along the arc length, and via points passed near, not through, with parabolic blends.

**Geometry.** Consecutive points are joined by straight segments, except around a point marked ``"circle"``: the two
segments that meet there are arcs of the circle through its predecessor, itself and its successor, traversed in that
order (the plane, centre and radius follow from the three points). The report's point 3 makes the arc from point 2
through 3 to 4: centre (0.55, −0.39, 0) m, radius 0.3265 m, in the plane z = 0, turning clockwise seen from above
(156.9° in all).

**Timing.** Knot k (0-based) is at t_k = Σ_{j<k} T_j with the segment times T_j (the report: 2 s each, so 21
points take 40 s). Segment j moves from point j to point j+1 along its arc length s ∈ [0, L_j] with a trapezoidal
velocity profile over its window [t_j − h_j, t_{j+1} + h_{j+1}], where h = Δt'/2 at a via point and 0 elsewhere.
*Cruise-velocity rule:* every segment accelerates and decelerates for exactly the blend time Δt' (the report's
0.7 s), so over a window of length W its cruise speed is v_c = L/(W − Δt') and its acceleration v_c/Δt'.
*Timing rule:* the window must hold both ramps, W ≥ 2Δt', i.e. T ≥ 2Δt' between two non-via points, 1.5Δt' with
one via end, Δt' between two via points (:func:`timing_bound`); a path breaking it is refused.
The position is the superposition of the segments' displacements (Siciliano et al., Sect. 4.4.3):

    x(t) = x_0 + Σ_j [Γ_j(s_j(t)) − Γ_j(0)]

so where two windows overlap — the Δt' around a via point — the decelerating end of one segment and the
accelerating start of the next add up to a parabolic blend: velocity stays continuous, the motion does not stop and
does not pass through the via point. Non-via ("stop") points are reached exactly, at rest, at their knot time.

**Via-point miss bound.** At a via point v the path passes within ‖x(t_v) − x_v‖ ≤ (a_in + a_out)·Δt'²/8 of it,
a_in/a_out being the accelerations of the two segments (a chord is never longer than its arc); see
:meth:`Trajectory.via_miss_bound`.

**Acceleration bound.** ‖ẍ‖ ≤ Σ over the segments active at t of (a_j + v_c,j²/R_j) (R_j = ∞ on a straight
segment): :meth:`Trajectory.acceleration_bound`.

**Orientation.** φ has its own timing law on the same knots and windows: it moves from φ_j to φ_{j+1} with the
same normalised profile s_j/L_j, so it is blended at the via points the same way. The report's pattern
φ = [0, π/2, 0, π/2] is laid over the points cyclically: φ at point k is (0, π/2, 0, π/2)[k mod 4], which closes
the path (point 21 has φ = 0 like point 1).

**File format** (TOML, ``load_path``/``save_path``)::

    segment_time = 2.0   # s, one number or one per segment
    blend_time = 0.7     # s
    [[points]]
    x = 0.1
    y = -0.5
    z = 0.0
    phi = 0.0            # rad, optional (default 0)
    mark = "stop"        # "stop" (default), "via" or "circle"
"""

from __future__ import annotations

import hashlib
import math
import numbers
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from scara_gym import dynamics, files, kinematics
from scara_gym.params import ScaraParams
from scara_gym.validation import real, reals

MARKS = ("stop", "via", "circle")

#: The report's Table 4.1: (x, y, z) [m] and the mark of each of the 21 points.
REPORT_POINTS: tuple[tuple[float, float, float, str], ...] = (
    (0.1, -0.5, 0.0, "stop"), (0.3, -0.6, 0.0, "via"), (0.4, -0.1, 0.0, "circle"), (0.7, -0.1, 0.0, "stop"),
    (0.7, -0.4, 0.0, "via"), (0.6, -0.5, 0.4, "stop"), (0.75, 0.0, 0.5, "via"), (0.7, 0.4, 0.3, "stop"),
    (0.4, 0.5, 0.35, "via"), (0.3, 0.2, 0.5, "stop"), (0.15, -0.1, 0.7, "via"), (0.0, -0.4, 0.6, "stop"),
    (0.1, -0.45, 0.55, "via"), (0.05, -0.3, 0.45, "stop"), (0.0, -0.15, 0.4, "via"), (0.1, 0.0, 0.5, "stop"),
    (0.4, 0.1, 0.4, "via"), (0.5, 0.0, 0.25, "stop"), (0.25, -0.1, 0.15, "stop"), (0.0, -0.25, 0.1, "via"),
    (0.1, -0.5, 0.0, "stop"),
)  # fmt: skip
REPORT_ORIENTATION_PATTERN = (0.0, math.pi / 2, 0.0, math.pi / 2)
REPORT_SEGMENT_TIME = 2.0  #: s
REPORT_BLEND_TIME = 0.7  #: s, the report's Δt'
REPORT_ELBOW = -1  #: the IK branch (sign of θ2) on which the report's path stays inside the joint ranges

REACHABILITY_RATE = 1000.0  #: Hz (the reference rate) at which every segment is sampled to check it is reachable
MAX_SEGMENT_TIME = 60.0  #: s, longest segment (the report's: 2 s)
MAX_DURATION = 600.0  #: s, longest path: its 1 kHz reference table (25 floats a row) is then 120 MB
TIMING_RTOL = 1e-9  #: relative round-off allowed on the timing rule W_j >= 2·blend_time
SINGULAR_SIN = 1e-6  #: |sin θ2| below which J_A (det = a1·a2·sin θ2) is singular: the edge of the reach
MIN_BLEND_TIME = 1e-3  #: s, shortest blend time Δt' (the 1 ms physics step)
MAX_COORDINATE = 1e6  #: m and rad, bound on |x|, |y|, |z|, |φ| of a point
MAX_PATH_FILE_BYTES = 1 << 20  #: largest TOML path file read (1 MiB: some 10 000 points)


@dataclass(frozen=True)
class _Segment:
    start: np.ndarray  # (3,)
    end: np.ndarray  # (3,)
    length: float
    t0: float  # window start [s]
    window: float  # window length W [s]
    cruise: float  # v_c [m/s]
    accel: float  # v_c / Δt' [m/s²]
    dphi: float
    centre: np.ndarray | None = None  # arcs only
    radius: float = math.inf
    e1: np.ndarray | None = None  # unit vector centre → start
    e2: np.ndarray | None = None  # in-plane unit vector, 90° ahead of e1 along the motion


class Trajectory:
    """A timed path x_d(t) = (x, y, z, φ) through points; see the module docstring for the construction.

    ``sample(t)`` returns (x, ẋ, ẍ), each (4,) for a scalar t or (N, 4) for an array of times; before 0 and after
    ``duration`` it holds the end point at rest.
    """

    def __init__(self, points: np.ndarray, marks: Sequence[str], segment_time: float | Sequence[float] = 2.0,
                 blend_time: float = REPORT_BLEND_TIME, params: ScaraParams | None = None,
                 elbow: int = REPORT_ELBOW, check_reachable: bool = True) -> None:
        pts = _check_points(points)
        marks = _check_marks(marks, len(pts))
        _check_geometry(pts, marks)
        times = _check_segment_times(segment_time, len(pts) - 1)
        blend = _check_blend_time(blend_time)
        if params is not None and not isinstance(params, ScaraParams):
            raise ValueError(f"params must be a ScaraParams or None, got {type(params).__name__}")
        if isinstance(elbow, bool | np.bool_) or elbow not in (1, -1):
            raise ValueError(f"elbow must be +1 or -1, got {elbow!r}")
        if not isinstance(check_reachable, bool | np.bool_):
            raise ValueError(f"check_reachable must be a bool, got {check_reachable!r}")
        self.points = pts
        self.points.setflags(write=False)
        self.marks = marks
        self.segment_times = np.array(times)
        self.blend_time = blend
        self.knot_times = np.concatenate([[0.0], np.cumsum(times)])
        self.duration = float(self.knot_times[-1])
        self.elbow = int(elbow)
        self.params = params if params is not None else ScaraParams()
        self._window_t0, self._window_len = _windows(marks, self.knot_times, blend)
        _check_timing(marks, times, self._window_len, self.knot_times, blend)
        self._segments = self._build_segments()
        self._pack()
        digest = hashlib.sha1(self.points.tobytes() + "|".join(marks).encode() + self.segment_times.tobytes()
                              + repr((blend, self.elbow)).encode())
        self.key = digest.hexdigest()  #: content hash: equal paths have equal keys (used by caches)
        if check_reachable:
            self.check_reachable(self.params, self.elbow)

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.points.setflags(write=False)  # as built: the content hash ``key`` holds for it (a pickle unfreezes)

    # ---- construction ----
    def _build_segments(self) -> list[_Segment]:
        pts, marks, dt = self.points, self.marks, self.blend_time
        arcs: dict[int, tuple[np.ndarray, float, np.ndarray]] = {}
        for k in range(1, len(pts) - 1):
            if marks[k] == "circle":
                centre, radius, normal = _circle(pts[k - 1, :3], pts[k, :3], pts[k + 1, :3], k)
                arcs[k - 1] = arcs[k] = (centre, radius, normal)
        segments = []
        for j in range(len(pts) - 1):
            a, b = pts[j, :3], pts[j + 1, :3]
            t0, window = float(self._window_t0[j]), float(self._window_len[j])
            geom: dict = {}
            if j in arcs:
                centre, radius, normal = arcs[j]
                e1 = (a - centre) / radius
                e2 = np.cross(normal, e1)
                eb = (b - centre) / radius
                angle = math.atan2(float(np.dot(np.cross(e1, eb), normal)), float(np.dot(e1, eb))) % (2 * math.pi)
                length = radius * angle
                geom = {"centre": centre, "radius": radius, "e1": e1, "e2": e2}
            else:
                length = float(np.linalg.norm(b - a))
            cruise = length / (window - dt)
            segments.append(_Segment(start=a, end=b, length=length, t0=t0, window=window, cruise=cruise,
                                     accel=cruise / dt,
                                     dphi=float(pts[j + 1, 3] - pts[j, 3]), **geom))
        return segments

    # ---- sampling ----
    def _pack(self) -> None:
        """Per-segment arrays for the vectorised sampler (an arc stores e1, e2; a line stores its direction in e2)."""
        segs = self._segments
        self._t0 = np.array([g.t0 for g in segs])
        self._t1 = np.array([g.t0 + g.window for g in segs])
        self._win = np.array([g.window for g in segs])
        self._acc = np.array([g.accel for g in segs])
        self._vc = np.array([g.cruise for g in segs])
        self._len = np.array([g.length for g in segs])
        self._rad = np.array([g.radius if g.centre is not None else 1.0 for g in segs])
        self._is_arc = np.array([g.centre is not None for g in segs])
        self._e1 = np.array([g.e1 if g.centre is not None else np.zeros(3) for g in segs])
        self._e2 = np.array([g.e2 if g.centre is not None else (g.end - g.start) / g.length for g in segs])
        self._kphi = np.array([g.dphi / g.length for g in segs])

    def sample(self, t: float | np.ndarray):
        """(x_d, ẋ_d, ẍ_d) at time(s) t [s]: each (4,) = (x, y, z, φ) for a scalar, (N, 4) for an array.

        Cost: O(N) numpy work, independent of the number of segments (at most two are active at any t).
        """
        scalar = np.ndim(t) == 0
        times = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if times.ndim != 1 or not np.isfinite(times).all():
            raise ValueError("t must be a finite number or a 1-D array of finite times")
        n_seg = len(self._segments)
        done = np.searchsorted(self._t1, times, side="right")  # segments finished: a prefix, ends are increasing
        x = self.points[done].copy()  # after segment j ends the superposition is exactly point j+1
        xd, xdd = np.zeros((len(times), 4)), np.zeros((len(times), 4))
        for offset in (0, 1):  # the (at most two) segments that may be moving at t
            j = done + offset
            cand = j < n_seg
            jj = np.where(cand, j, 0)
            tau = times - self._t0[jj]
            active = cand & (tau > 0.0)
            if not active.any():
                continue
            jj, tau = jj[active], tau[active]
            W, a, v, L = self._win[jj], self._acc[jj], self._vc[jj], self._len[jj]
            tc = self.blend_time
            acc, dec = tau < tc, tau > W - tc
            s = np.where(acc, 0.5 * a * tau**2, np.where(dec, L - 0.5 * a * (W - tau) ** 2, v * (tau - 0.5 * tc)))
            sd = np.where(acc, a * tau, np.where(dec, a * (W - tau), v))
            sdd = np.where(acc, a, np.where(dec, -a, 0.0))
            R, arc = self._rad[jj][:, None], self._is_arc[jj][:, None]
            e1, e2 = self._e1[jj], self._e2[jj]
            ang = s[:, None] / R
            c, sn = np.cos(ang), np.sin(ang)
            disp = np.where(arc, R * ((c - 1.0) * e1 + sn * e2), s[:, None] * e2)
            d1 = np.where(arc, -sn * e1 + c * e2, e2)
            d2 = np.where(arc, (-c * e1 - sn * e2) / R, 0.0)
            kphi = self._kphi[jj]
            x[active] += np.column_stack([disp, kphi * s])
            xd[active] += np.column_stack([d1 * sd[:, None], kphi * sd])
            xdd[active] += np.column_stack([d2 * (sd**2)[:, None] + d1 * sdd[:, None], kphi * sdd])
        if scalar:
            return x[0], xd[0], xdd[0]
        return x, xd, xdd

    def sample_joint(self, t: float | np.ndarray, params: ScaraParams | None = None, elbow: int | None = None):
        """(q_d, q̇_d, q̈_d): the closed-form joint-space counterpart of :meth:`sample` (IK on ``elbow``)."""
        p = params if params is not None else self.params
        x, xd, xdd = (np.atleast_2d(a) for a in self.sample(t))
        q = kinematics.inverse(x, p, elbow=self.elbow if elbow is None else elbow)
        qd, qdd = kinematics.inverse_differential(q, xd, xdd, p)
        if np.ndim(t) == 0:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    # ---- properties of the path ----
    @property
    def via_indices(self) -> list[int]:
        return [i for i, m in enumerate(self.marks) if m == "via"]

    @property
    def stop_indices(self) -> list[int]:
        return [i for i, m in enumerate(self.marks) if m != "via"]

    def arc(self, segment: int) -> tuple[np.ndarray, float] | None:
        """(centre, radius) of segment ``segment`` (0-based) if it is an arc, else ``None``."""
        seg = self._segments[segment]
        return None if seg.centre is None else (seg.centre.copy(), seg.radius)

    def segment_window(self, segment: int) -> tuple[float, float]:
        """(start, end) [s] of the motion along segment ``segment``."""
        seg = self._segments[segment]
        return seg.t0, seg.t0 + seg.window

    def via_miss_bound(self, point: int) -> float:
        """Upper bound [m] on ‖x(t_v) − x_v‖ at via point ``point`` (0-based): (a_in + a_out)·Δt'²/8."""
        if self.marks[point] != "via":
            raise ValueError(f"point {point + 1} is not a via point")
        a_in, a_out = self._segments[point - 1].accel, self._segments[point].accel
        return (a_in + a_out) * self.blend_time**2 / 8.0

    def acceleration_bound(self, t: float | np.ndarray) -> np.ndarray:
        """Upper bound [m/s²] on ‖ẍ_d[:3]‖ at t: Σ over active segments of a_j + v_c,j² / R_j."""
        times = np.atleast_1d(np.asarray(t, dtype=np.float64))
        bound = np.zeros(len(times))
        for seg in self._segments:
            active = (times >= seg.t0) & (times <= seg.t0 + seg.window)
            bound[active] += seg.accel + seg.cruise**2 / seg.radius
        return bound if np.ndim(t) else bound[0]

    @property
    def max_acceleration(self) -> float:
        """The documented maximum of ‖ẍ_d[:3]‖ over the path [m/s²]."""
        edges = np.unique(np.concatenate([[s.t0, s.t0 + s.window] for s in self._segments]))
        mids = np.concatenate([edges, (edges[:-1] + edges[1:]) / 2])
        return float(np.max(self.acceleration_bound(mids)))

    def check_reachable(self, params: ScaraParams | None = None, elbow: int | None = None) -> None:
        """Raise ``ValueError`` naming the point or the segment the arm cannot reach within its joint ranges, or
        that touches the edge of the reach (θ2 = 0 or ±π, where J_A is singular and q̇_d = J_A⁻¹ẋ_d is undefined)."""
        p = params if params is not None else self.params
        e = self.elbow if elbow is None else elbow
        for i, pt in enumerate(self.points):
            try:
                q = kinematics.inverse(pt, p, elbow=e)
            except ValueError as exc:
                raise ValueError(f"point {i + 1} {pt.tolist()} is not reachable: {exc}") from None
            if _singular(q[None, :]).size:
                raise ValueError(f"point {i + 1} {pt.tolist()} is not reachable: it is at the edge of the reach "
                                 f"(planar radius {math.hypot(pt[0], pt[1]):.12g} m; the reach is |a1 - a2| = "
                                 f"{abs(p.a1 - p.a2):g} m < r < a1 + a2 = {p.a1 + p.a2:g} m), {_SINGULAR_WHY}")
        for j, seg in enumerate(self._segments):
            n = max(8, int(math.ceil(seg.window * REACHABILITY_RATE)))
            t = np.linspace(seg.t0, seg.t0 + seg.window, n + 1)
            x, _, _ = self.sample(t)
            try:
                q = kinematics.inverse(x, p, elbow=e)
            except ValueError as exc:
                raise ValueError(f"segment {j + 1}->{j + 2} (points {j + 1} to {j + 2}) leaves the reachable "
                                 f"workspace: {exc}") from None
            if (np.abs(np.diff(q[:, 0])) > math.pi).any():
                raise ValueError(f"segment {j + 1}->{j + 2} crosses theta1 = ±pi, outside the joint range")
            if (k := _singular(q)).size:
                raise ValueError(f"segment {j + 1}->{j + 2} touches the edge of the reach at t = {t[k[0]]:.6g} s, "
                                 f"{_SINGULAR_WHY}")
            if (k := _between_samples_outside(q, p)).size:
                raise ValueError(f"segment {j + 1}->{j + 2} leaves the joint ranges between the check's samples near "
                                 f"t = {t[k[0]]:.6g} s (it passes within one sample's motion of a joint limit)")

    def __repr__(self) -> str:
        return (f"Trajectory({len(self.points)} points, {len(self.via_indices)} via, "
                f"{self.marks.count('circle')} circle, duration={self.duration:g} s, blend_time={self.blend_time:g} s)")


def _between_samples_outside(q: np.ndarray, params: ScaraParams) -> np.ndarray:
    """Rows of the sampled joint path q (n, 4) that lie closer to a joint limit than the path moves around them
    (the larger neighbouring step plus the second difference): between such samples the continuous path may leave
    the range that every sample respects."""
    step = np.abs(np.diff(q, axis=0))
    local = np.maximum(np.vstack([step, step[-1:]]), np.vstack([step[:1], step]))
    bend = np.abs(np.diff(q, 2, axis=0))
    margin = local + np.vstack([bend[:1], bend, bend[-1:]]) if len(q) > 2 else local
    inside = (q >= np.asarray(params.joint_lower) + margin) & (q <= np.asarray(params.joint_upper) - margin)
    return np.flatnonzero(~inside.all(axis=1))


_SINGULAR_WHY = (f"where J_A is singular (|sin theta2| < {SINGULAR_SIN:g}: the arm stretched out or folded) and the "
                 "joint reference q_dot = J_A^-1 x_dot is undefined; keep the path strictly inside the reach")


def _singular(q: np.ndarray) -> np.ndarray:
    """Indices of the rows of q (N, 4) where J_A is singular to working precision: det J_A = a1·a2·sin θ2 ≈ 0."""
    return np.flatnonzero(np.abs(np.sin(q[:, 1])) < SINGULAR_SIN)


def _check_points(points: object) -> np.ndarray:
    """``points`` as a finite (N, 4) float array (φ = 0 appended to (N, 3)), N ≥ 2; ``ValueError`` otherwise."""
    pts = reals(points, "points")
    if pts.ndim != 2 or pts.shape[1] not in (3, 4):
        raise ValueError(f"points must have shape (N, 3) or (N, 4) (x, y, z[, phi]), got {pts.shape}")
    if len(pts) < 2:
        raise ValueError(f"points must hold at least 2 points, got {len(pts)}")
    for i, p in enumerate(pts):
        if not np.isfinite(p).all():
            raise ValueError(f"point {i + 1} is not finite: {p.tolist()}")
        if np.abs(p).max() > MAX_COORDINATE:
            raise ValueError(f"point {i + 1} {p.tolist()}: |x|, |y|, |z| and |phi| must be at most MAX_COORDINATE = "
                             f"{MAX_COORDINATE:g} (m, rad)")
    return np.column_stack([pts, np.zeros(len(pts))]) if pts.shape[1] == 3 else pts


def _check_marks(marks: Any, n: int) -> tuple[str, ...]:
    """``marks`` as a tuple of ``n`` strings from ``MARKS``, starting and ending with ``"stop"``."""
    try:
        if isinstance(marks, str | bytes):
            raise TypeError("a string")
        marks = tuple(marks)
    except TypeError:
        raise ValueError(f"marks must be a sequence of one mark per point, got {marks!r}") from None
    if len(marks) != n:
        raise ValueError(f"marks must have one entry per point ({n}), got {len(marks)}")
    for i, m in enumerate(marks):
        if not isinstance(m, str) or m not in MARKS:
            raise ValueError(f"point {i + 1}: mark must be one of {MARKS}, got {m!r}")
    if marks[0] != "stop" or marks[-1] != "stop":
        raise ValueError("the first and last points must be 'stop' points (the path starts and ends at rest)")
    return tuple(str(m) for m in marks)


def _check_geometry(pts: np.ndarray, marks: tuple[str, ...]) -> None:
    """No two adjacent ``circle`` points, no two consecutive points at the same position."""
    for i in range(1, len(pts) - 1):
        if marks[i] == "circle" and "circle" in (marks[i - 1], marks[i + 1]):
            raise ValueError(f"points {i} and {i + 1} are both 'circle': a segment can belong to one arc only")
    for i in range(len(pts) - 1):
        if np.linalg.norm(pts[i + 1, :3] - pts[i, :3]) < 1e-9:
            raise ValueError(f"points {i + 1} and {i + 2} are duplicates (the same x, y, z within 1 nm): "
                             "consecutive points must differ, a turn of phi in place cannot be timed along the path")


def _check_segment_times(segment_time: object, n_seg: int) -> np.ndarray:
    """The (n_seg,) segment times [s]: finite, in (0, MAX_SEGMENT_TIME], summing to at most MAX_DURATION."""
    times = reals(segment_time, "segment_time")
    if times.ndim == 0:
        times = np.full(n_seg, float(times))
    if times.shape != (n_seg,):
        raise ValueError(f"segment_time must be a number or one per segment ({n_seg}), got shape {times.shape}")
    if not (np.isfinite(times).all() and (times > 0).all()):
        raise ValueError(f"segment_time must be finite and positive, got {times.tolist()}")
    if times.max() > MAX_SEGMENT_TIME:
        j = int(np.argmax(times))
        raise ValueError(f"segment_time must be at most MAX_SEGMENT_TIME = {MAX_SEGMENT_TIME:g} s, got "
                         f"{times[j]:.6g} s for segment {j + 1}->{j + 2}")
    if times.sum() > MAX_DURATION:
        raise ValueError(f"the path's duration (sum of segment_time) must be at most MAX_DURATION = "
                         f"{MAX_DURATION:g} s, got {times.sum():.6g} s: its reference tables are sampled at 1 kHz")
    return times


def _check_blend_time(blend_time: object) -> float:
    """The blend (acceleration) time Δt' [s]: finite, at least ``MIN_BLEND_TIME``."""
    blend = real(blend_time, "blend_time")
    if not (math.isfinite(blend) and blend > 0):
        raise ValueError(f"blend_time must be a finite positive number, got {blend_time!r}")
    if blend < MIN_BLEND_TIME:
        raise ValueError(f"blend_time must be at least MIN_BLEND_TIME = {MIN_BLEND_TIME:g} s (one physics step: a "
                         f"shorter ramp is a velocity jump between two samples of the reference), got {blend:g} s")
    return blend


def _windows(marks: tuple[str, ...], knot_times: np.ndarray, blend: float) -> tuple[np.ndarray, np.ndarray]:
    """(start, length) [s] of each segment's window [t_j − h_j, t_{j+1} + h_{j+1}], h = Δt'/2 at a via point."""
    h = np.where(np.array(marks) == "via", blend / 2, 0.0)
    t0 = knot_times[:-1] - h[:-1]
    return t0, knot_times[1:] + h[1:] - t0


def timing_bound(mark_from: str, mark_to: str, blend_time: float) -> float:
    """Shortest time [s] of a segment between points marked ``mark_from`` and ``mark_to``.

    Its window T + (Δt'/2 per via end) must hold the acceleration and the deceleration ramps, Δt' each:
    T ≥ 2Δt' between two non-via points, 1.5Δt' with one via end, Δt' between two via points.
    """
    return (2.0 - 0.5 * ((mark_from == "via") + (mark_to == "via"))) * blend_time


def _check_timing(marks: tuple[str, ...], times: np.ndarray, windows: np.ndarray, knot_times: np.ndarray,
                  blend: float) -> None:
    """Refuse the first segment whose window cannot hold its two ramps: W_j ≥ 2Δt' (to round-off)."""
    tol = TIMING_RTOL * 2.0 * blend + 4.0 * np.spacing(knot_times[1:])
    bad = np.flatnonzero(windows < 2.0 * blend - tol)
    if bad.size:
        j = int(bad[0])
        need = timing_bound(marks[j], marks[j + 1], blend)
        raise ValueError(
            f"segment {j + 1}->{j + 2} (points {j + 1} {marks[j]!r} and {j + 2} {marks[j + 1]!r}) cannot be timed: "
            f"segment_time {times[j]:.10g} s < {need:.10g} s = {need / blend:g}·blend_time (blend_time = "
            f"{blend:.10g} s). Rule: the trapezoid accelerates and decelerates for blend_time each, so its window "
            "T + blend_time/2 per via end must last 2·blend_time: T >= 2·blend_time between non-via points, "
            "1.5·blend_time with one via end, blend_time between two via points")


def _circle(a: np.ndarray, b: np.ndarray, c: np.ndarray, k: int) -> tuple[np.ndarray, float, np.ndarray]:
    """Centre, radius and unit normal (a→b→c counter-clockwise about it) of the circle through three points."""
    ab, bc = b - a, c - b
    normal = np.cross(ab, bc)
    norm = float(np.linalg.norm(normal))
    if norm < 1e-9 * float(np.linalg.norm(ab) * np.linalg.norm(bc)) or norm < 1e-12:
        raise ValueError(f"point {k + 1} is marked 'circle' but points {k}, {k + 1}, {k + 2} are collinear")
    n = normal / norm
    ac = c - a
    # circumcentre: a + (|ac|² (ab × ac) × ab + |ab|² ac × (ab × ac)) / (2 |ab × ac|²)
    abxac = np.cross(ab, ac)
    centre = a + (np.dot(ac, ac) * np.cross(abxac, ab) + np.dot(ab, ab) * np.cross(ac, abxac)) / (
        2.0 * np.dot(abxac, abxac))
    return centre, float(np.linalg.norm(a - centre)), n


def report_trajectory(params: ScaraParams | None = None) -> Trajectory:
    """The report's 21-point path (Table 4.1) with its timing (2 s per segment, Δt' = 0.7 s, 40 s in all)."""
    pattern = REPORT_ORIENTATION_PATTERN
    pts = [(x, y, z, pattern[k % len(pattern)]) for k, (x, y, z, _) in enumerate(REPORT_POINTS)]
    return Trajectory(np.array(pts), [m for *_, m in REPORT_POINTS], REPORT_SEGMENT_TIME, REPORT_BLEND_TIME,
                      params=params, elbow=REPORT_ELBOW)


PATH_FILE_KEYS = ("segment_time", "blend_time", "points")  #: top-level keys of a TOML path file
POINT_KEYS = ("x", "y", "z", "phi", "mark")  #: keys of one [[points]] table


def load_path(path: str | Path, params: ScaraParams | None = None, elbow: int = REPORT_ELBOW) -> Trajectory:
    """A :class:`Trajectory` from a TOML path file (format in the module docstring).

    Every error is a ``ValueError`` naming the file: unreadable, larger than ``MAX_PATH_FILE_BYTES``, not UTF-8,
    not TOML, an unknown key, a value of the wrong type (booleans and strings are not numbers), or a path the
    :class:`Trajectory` refuses.
    """
    if not isinstance(path, str | os.PathLike):
        raise ValueError(f"path must be a str or a path-like object, got {type(path).__name__}")
    where = f"path file {str(path)!r}"
    data = _read_toml(Path(path), where)
    _check_keys(data, PATH_FILE_KEYS, where)
    rows = data.get("points")
    if not isinstance(rows, list) or not rows:
        raise ValueError(f"{where} needs a [[points]] array of tables")
    pts, marks = zip(*(_point_row(row, f"{where}: point {i + 1}") for i, row in enumerate(rows)), strict=True)
    segment_time = data.get("segment_time", REPORT_SEGMENT_TIME)
    if not _is_toml_number(segment_time) and not (isinstance(segment_time, list)
                                                  and all(_is_toml_number(v) for v in segment_time)):
        raise ValueError(f"{where}: segment_time must be a number or a list of numbers, got {segment_time!r}")
    blend_time = data.get("blend_time", REPORT_BLEND_TIME)
    if not _is_toml_number(blend_time):
        raise ValueError(f"{where}: blend_time must be a number, got {blend_time!r}")
    try:
        return Trajectory(np.array(pts), marks, segment_time, blend_time, params=params, elbow=elbow)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def _read_toml(path: Path, where: str) -> dict:
    """The parsed TOML document of ``path`` (UTF-8, at most ``MAX_PATH_FILE_BYTES``, nesting capped)."""
    return files.load_toml(path, where, MAX_PATH_FILE_BYTES)


def _check_keys(table: dict, known: tuple[str, ...], where: str) -> None:
    """Refuse keys outside ``known`` (a typo would otherwise be ignored silently)."""
    unknown = [k for k in table if k not in known]
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; the known keys are {list(known)}")


def _is_toml_number(value: object) -> bool:
    """A TOML float (NaN and inf are refused later as not finite) or an integer that fits a float; a TOML boolean
    is not a number."""
    if isinstance(value, bool):
        return False
    return isinstance(value, float) or (isinstance(value, int) and abs(value) <= sys.float_info.max)


def _point_row(row: object, where: str) -> tuple[list[float], str]:
    """(x, y, z, φ) and the mark of one [[points]] table."""
    if not isinstance(row, dict):
        raise ValueError(f"{where} must be a table with keys {list(POINT_KEYS)}, got {row!r}")
    _check_keys(row, POINT_KEYS, where)
    missing = [k for k in ("x", "y", "z") if k not in row]
    if missing:
        raise ValueError(f"{where} lacks {missing}")
    values = [row["x"], row["y"], row["z"], row.get("phi", 0.0)]
    for key, v in zip(("x", "y", "z", "phi"), values, strict=True):
        if not _is_toml_number(v):
            raise ValueError(f"{where}: {key} must be a number, got {v!r}")
    mark = row.get("mark", "stop")
    if not isinstance(mark, str):
        raise ValueError(f"{where}: mark must be a string, one of {MARKS}, got {mark!r}")
    return [float(v) for v in values], mark


def save_path(trajectory: Trajectory, path: str | Path) -> None:
    """Write ``trajectory``'s points, marks and times as a TOML path file (atomically)."""
    times = trajectory.segment_times
    seg = repr(float(times[0])) if np.all(times == times[0]) else "[" + ", ".join(repr(float(t)) for t in times) + "]"
    lines = [f"segment_time = {seg}", f"blend_time = {trajectory.blend_time!r}", ""]
    for (x, y, z, phi), mark in zip(trajectory.points.tolist(), trajectory.marks, strict=True):
        lines += ["[[points]]", f"x = {x!r}", f"y = {y!r}", f"z = {z!r}", f"phi = {phi!r}", f'mark = "{mark}"', ""]
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("\n".join(lines))
    tmp.replace(path)


# Region the random paths are drawn from: planar radius, polar angle and height of the tool.
RANDOM_RADIUS = (0.3, 0.85)  #: m
RANDOM_ANGLE = (-math.radians(75.0), math.radians(75.0))  #: rad, about the base x axis
RANDOM_HEIGHT = (0.05, 0.65)  #: m
RANDOM_PHI = (-math.pi / 2, math.pi / 2)  #: rad
RANDOM_MAX_ACCELERATION = 2.5  #: m/s², bound on ‖ẍ_d‖ of a random path (the report's path: 1.41)
RANDOM_MIN_RADIUS = 0.1  #: m, smallest arc radius of a random path
RANDOM_DESIGN_PAYLOAD = 5.0  #: kg: a random path must need at most half the effort limits with this payload


def _feasible(traj: Trajectory) -> bool:
    """A random path must be smooth enough: bounded ‖ẍ‖, no tiny arc, torques within half the effort limits."""
    if traj.max_acceleration > RANDOM_MAX_ACCELERATION:
        return False
    if any((a := traj.arc(j)) is not None and a[1] < RANDOM_MIN_RADIUS for j in range(len(traj.points) - 1)):
        return False
    heavy = traj.params.with_payload(RANDOM_DESIGN_PAYLOAD)
    q, qd, qdd = traj.sample_joint(np.arange(0.0, traj.duration, 0.05))
    half = 0.5 * heavy.effort
    return all((np.abs(dynamics.inverse_dynamics(a, b, c, heavy)) <= half).all()
               for a, b, c in zip(q, qd, qdd, strict=True))


def random_path(rng: np.random.Generator, n_points: int = 21, segment_time: float = REPORT_SEGMENT_TIME,
                blend_time: float = REPORT_BLEND_TIME, params: ScaraParams | None = None,
                via_fraction: float = 0.45, max_tries: int = 200) -> Trajectory:
    """A reachable random path like the report's: mixed via/stop points and at least one circular portion.

    Points are drawn uniformly in planar radius, polar angle and height (``RANDOM_*``); one interior point is
    a ``circle`` point; each other interior point is a via point with probability ``via_fraction``. A draw the arm
    cannot follow (an unreachable segment, a degenerate circle) is rejected and drawn again. With
    ``segment_time`` < 2·``blend_time`` a segment needs a via end (the timing rule): stop points next to a non-via
    point become via points, and a circle point next to an end point is drawn again.
    """
    n_points, segment_time, blend_time, needs_via = _check_random_args(rng, n_points, segment_time, blend_time,
                                                                       params, via_fraction, max_tries)
    for _ in range(max_tries):
        r = rng.uniform(*RANDOM_RADIUS, n_points)
        ang = rng.uniform(*RANDOM_ANGLE, n_points)
        pts = np.column_stack([r * np.cos(ang), r * np.sin(ang), rng.uniform(*RANDOM_HEIGHT, n_points),
                               rng.uniform(*RANDOM_PHI, n_points)])
        marks = ["via" if v else "stop" for v in rng.random(n_points) < via_fraction]
        marks[0] = marks[-1] = "stop"
        k = int(rng.integers(1, n_points - 1))
        marks[k] = "circle"
        if needs_via:
            timeable = _timeable_marks(marks, k)
            if timeable is None:
                continue
            marks = timeable
        try:
            traj = Trajectory(pts, marks, segment_time, blend_time, params=params)
        except ValueError:
            continue
        if _feasible(traj):
            return traj
    raise ValueError(f"no reachable random path found in {max_tries} draws")  # pragma: no cover


def _check_random_args(rng: object, n_points: object, segment_time: object, blend_time: object, params: object,
                       via_fraction: object, max_tries: object) -> tuple[int, float, float, bool]:
    """random_path's arguments checked before any draw: (n_points, segment_time, blend_time, needs_via)."""
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    n = real(n_points, "n_points")
    if not (math.isfinite(n) and n == int(n) and n >= 4):
        raise ValueError(f"n_points must be an integer >= 4, got {n_points!r}")
    seg = float(_check_segment_times(real(segment_time, "segment_time"), int(n) - 1)[0])
    blend = _check_blend_time(blend_time)
    if params is not None and not isinstance(params, ScaraParams):
        raise ValueError(f"params must be a ScaraParams or None, got {type(params).__name__}")
    frac = real(via_fraction, "via_fraction")
    if not 0.0 <= frac <= 1.0:
        raise ValueError(f"via_fraction must be in [0, 1], got {via_fraction!r}")
    if isinstance(max_tries, bool) or not isinstance(max_tries, numbers.Integral) or max_tries < 1:
        raise ValueError(f"max_tries must be a positive integer, got {max_tries!r}")
    low = 1.0 - TIMING_RTOL
    if seg < timing_bound("stop", "via", blend) * low:
        raise ValueError(f"segment_time ({seg:g} s) must be at least 1.5·blend_time = {1.5 * blend:g} s for a random "
                         "path: its first segment leaves a stop point (the timing rule)")
    needs_via = seg < timing_bound("stop", "stop", blend) * low
    if needs_via and n < 5:
        raise ValueError(f"n_points must be >= 5 when segment_time ({seg:g} s) < 2·blend_time: the circle point then "
                         "needs two interior via neighbours")
    return int(n), seg, blend, needs_via


def _timeable_marks(marks: list[str], k: int) -> list[str] | None:
    """``marks`` with stop points made via points until every segment has a via end (for T < 2Δt'), or ``None``
    when the circle point ``k`` (a non-via point) is next to an end point, which no such change can time."""
    n = len(marks)
    if k in (1, n - 2):
        return None
    out = list(marks)
    out[k - 1] = out[k + 1] = "via"
    for i in range(1, n - 1):
        if out[i] == "stop" and out[i - 1] != "via":
            out[i] = "via"
    out[n - 2] = "via"  # the last segment ends at a stop point
    return out
