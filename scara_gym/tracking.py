"""The tracking task of ``Scara-Track-v0``, apart from the physics: what is observed, rewarded and ended.

One definition for every env: the functions take arrays of N arms (the single env passes N = 1, the vector env N)
and are the only place that knows the observation's layout. :data:`OBSERVATION_PARTS` is the one table of it; the
env, the residual features, the docs and the tests read it (or :data:`OBSERVATION_SLICES`) instead of writing an
offset.

- observation: measured q, q̇, the pose k(q) from them, the reference row, the tracking error x_d − k(q);
- reward: w_p·exp(−‖e_p‖/σ_p) + w_φ·exp(−|e_φ|/σ_φ) − w_τ·‖a‖²/4, each term bounded, the terms in ``info``;
- termination: divergence, ‖e_p‖ or |e_φ| past its bound, a joint speed past its limit (codes: :data:`TERMINATIONS`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from scara_gym.kinematics import _pose
from scara_gym.params import ScaraParams
from scara_gym.trajectory import Trajectory
from scara_gym.validation import positive

#: Named parts of the observation, in order: (name, size, meaning). All float32.
OBSERVATION_PARTS: tuple[tuple[str, int, str], ...] = (
    ("q", 4, "measured joint positions (θ1, θ2, d3, θ4) [rad, rad, m, rad]"),
    ("qd", 4, "measured joint velocities"),
    ("x", 4, "tool pose k(q) = (x, y, z, φ) from the measured q [m, m, m, rad]"),
    ("x_ref", 4, "reference x_d(t)"),
    ("xd_ref", 4, "reference velocity ẋ_d(t)"),
    ("xdd_ref", 4, "reference acceleration ẍ_d(t)"),
    ("q_ref", 4, "joint-space reference q_d(t) (closed-form IK)"),
    ("qd_ref", 4, "joint-space reference velocity q̇_d(t)"),
    ("qdd_ref", 4, "joint-space reference acceleration q̈_d(t)"),
    ("phase", 1, "progress along the path, t / path duration, clipped to [0, 1]"),
    ("error", 4, "tracking error x_d − x (from the measured q), φ component wrapped to [−π, π)"),
)


def _slices(parts) -> dict[str, slice]:
    """name → slice of consecutive parts (name, size, …)."""
    out, i = {}, 0
    for name, size, *_ in parts:
        out[name] = slice(i, i + size)
        i += size
    return out


#: name → slice of the observation vector, from :data:`OBSERVATION_PARTS`.
OBSERVATION_SLICES: Mapping[str, slice] = _slices(OBSERVATION_PARTS)
OBSERVATION_SIZE = sum(size for _, size, _ in OBSERVATION_PARTS)
#: The reference row (x_d … phase): a contiguous run of the observation, tabulated per episode.
REFERENCE_NAMES = ("x_ref", "xd_ref", "xdd_ref", "q_ref", "qd_ref", "qdd_ref", "phase")
REFERENCE_SLICE = slice(OBSERVATION_SLICES["x_ref"].start, OBSERVATION_SLICES["phase"].stop)
#: Layout of a reference row / ``info["reference"]``: (name, start, stop).
REFERENCE_PARTS: tuple[tuple[str, int, int], ...] = tuple(
    (n, OBSERVATION_SLICES[n].start - REFERENCE_SLICE.start, OBSERVATION_SLICES[n].stop - REFERENCE_SLICE.start)
    for n in REFERENCE_NAMES)
REFERENCE_SIZE = REFERENCE_SLICE.stop - REFERENCE_SLICE.start
REFERENCE_SLICES: Mapping[str, slice] = {n: slice(a, b) for n, a, b in REFERENCE_PARTS}

#: Why an episode terminated, by code (0: it did not).
TERMINATIONS = ("", "diverged", "position_error", "orientation_error", "velocity", "nonfinite_torque")
NONFINITE_TORQUE = TERMINATIONS.index("nonfinite_torque")  #: the code of an inner controller's non-finite torque

#: What ``info`` holds after every reset and step (the vector env: the same keys, one row per arm).
INFO_KEYS: tuple[tuple[str, str], ...] = (
    ("t", "time of the returned state [s]"),
    ("q", "measured joint positions (4,) — what a controller may use; = q_true without measurement noise"),
    ("qd", "measured joint velocities (4,)"),
    ("q_true", "true joint positions (4,)"),
    ("qd_true", "true joint velocities (4,)"),
    ("x", "true tool pose (x, y, z, φ) (4,)"),
    ("x_ref", "reference x_d (4,)"),
    ("reference", "x_d, ẋ_d, ẍ_d, q_d, q̇_d, q̈_d, phase (25,), laid out as REFERENCE_PARTS"),
    ("error", "true tracking error x_d − x, φ wrapped to [−π, π) (4,)"),
    ("position_error", "‖x_d − x‖ over (x, y, z) [m]"),
    ("orientation_error", "|φ_d − φ| wrapped [rad]"),
    ("tau", "torques/forces applied during the last physics step (4,) [N m, N m, N, N m]"),
    ("reward_position", "weighted position tracking term"),
    ("reward_orientation", "weighted orientation tracking term"),
    ("reward_effort", "weighted effort term; the three terms sum to the reward exactly"),
    ("clipped", "action components clipped to [−1, 1] in this step"),
    ("clip_count", "action components clipped since reset"),
    ("saturated", "physics steps in this step at which a joint torque hit its effort limit"),
    ("payload_mass", "simulated payload of this episode [kg] (with `pick_place`: its mass while carried)"),
    ("friction_scale", "factor on F_v in this episode"),
    ("carrying", "True while the payload is on the tool (the simulated payload is payload_mass · carrying): always, "
                 "but with `pick_place` from the pick to the place"),
    ("diverged", "True when the simulation became non-finite (the episode is terminated)"),
    ("termination", "why the episode terminated: " + ", ".join(repr(t) for t in TERMINATIONS)),
)

DEFAULT_REWARD_WEIGHTS: Mapping[str, float] = {"position": 1.0, "orientation": 0.3, "effort": 0.05}
_MAX_WEIGHT = 1e6


def wrap(angle):
    """angle wrapped to [−π, π) — floats or arrays (the one wrapping of the project)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def observation_bounds(params: ScaraParams) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the observation (float32, (41,)): generous boxes around everything the task can reach."""
    p = params
    reach = p.a1 + p.a2
    phi_max = abs(p.joint_lower[0]) + abs(p.joint_lower[1]) + abs(p.joint_lower[3]) + 1.0
    qlo, qhi = np.array(p.joint_lower) - 0.5, np.array(p.joint_upper) + 0.5
    vel = np.array(p.velocity_limits) * 1.5
    xlo = np.array([-reach - 0.1, -reach - 0.1, p.d0 - p.joint_upper[2] - 0.6, -phi_max])
    xhi = np.array([reach + 0.1, reach + 0.1, p.d0 - p.joint_lower[2] + 0.6, phi_max])
    big_v, big_a = np.full(4, 50.0), np.full(4, 1e4)
    elo = np.array([-3 * reach, -3 * reach, -3.0, -math.pi])
    bounds = {"q": (qlo, qhi), "qd": (-vel, vel), "x": (xlo, xhi), "x_ref": (xlo, xhi),
              "xd_ref": (-big_v, big_v), "xdd_ref": (-big_a, big_a), "q_ref": (qlo, qhi),
              "qd_ref": (-big_v, big_v), "qdd_ref": (-big_a, big_a), "error": (elo, -elo),
              "phase": (np.zeros(1), np.ones(1))}
    lo = np.concatenate([bounds[n][0] for n, _, _ in OBSERVATION_PARTS]).astype(np.float32)
    hi = np.concatenate([bounds[n][1] for n, _, _ in OBSERVATION_PARTS]).astype(np.float32)
    return lo, hi


def reference_table(traj: Trajectory, params: ScaraParams, t: np.ndarray) -> np.ndarray:
    """Reference rows [x_d, ẋ_d, ẍ_d, q_d, q̇_d, q̈_d, phase] (len(t), 25) at the times ``t`` [s] (read-only);
    ``ValueError`` if a row leaves the observation bounds (a path too fast for the env)."""
    x, xd, xdd = traj.sample(t)
    q, qd, qdd = traj.sample_joint(t, params)
    phase = np.clip(t / traj.duration, 0.0, 1.0)[:, None]
    table = np.ascontiguousarray(np.hstack([x, xd, xdd, q, qd, qdd, phase]), dtype=np.float64)
    lo, hi = (b[REFERENCE_SLICE] for b in observation_bounds(params))
    bad = (table < lo) | (table > hi)
    if bad.any():
        k, j = np.argwhere(bad)[0]
        raise ValueError(f"trajectory: the reference at t = {t[k]:.3f} s leaves the observation bounds "
                         f"(entry {j}: {table[k, j]:.4g}); the path is too fast for this env")
    table.flags.writeable = False
    return table


@dataclass(frozen=True)
class Tracking:
    """The task's constants: geometry for k(q), reward weights and scales, termination bounds. Build with
    :meth:`make` (validated)."""

    params: ScaraParams
    w_position: float
    w_orientation: float
    w_effort: float
    position_scale: float  #: σ_p [m]
    orientation_scale: float  #: σ_φ [rad]
    max_position_error: float  #: [m]
    max_orientation_error: float  #: [rad]

    @classmethod
    def make(cls, params: ScaraParams, reward_weights: Mapping[str, float] | None = None,
             position_scale: float = 0.005, orientation_scale: float = 0.05, max_position_error: float = 0.1,
             max_orientation_error: float = 1.0) -> Tracking:
        weights = dict(DEFAULT_REWARD_WEIGHTS)
        if reward_weights is not None and not isinstance(reward_weights, Mapping):
            raise ValueError(f"reward_weights must be a mapping of term to weight, got {reward_weights!r}")
        for key, value in (reward_weights or {}).items():
            if key not in weights:
                raise ValueError(f"reward_weights: unknown term {key!r}; the terms are {sorted(weights)}")
            weights[key] = positive(value, f"reward_weights[{key!r}]", allow_zero=True)
            if weights[key] > _MAX_WEIGHT:
                raise ValueError(f"reward_weights[{key!r}] must be <= {_MAX_WEIGHT:g}, got {value!r}")
        return cls(params, weights["position"], weights["orientation"], weights["effort"],
                   positive(position_scale, "position_scale"), positive(orientation_scale, "orientation_scale"),
                   positive(max_position_error, "max_position_error"),
                   positive(max_orientation_error, "max_orientation_error"))

    @property
    def reward_weights(self) -> dict[str, float]:
        return {"position": self.w_position, "orientation": self.w_orientation, "effort": self.w_effort}


class Floats:
    """The task's functions on Python floats (one arm: the single env)."""

    sqrt, exp, sin, cos = math.sqrt, math.exp, math.sin, math.cos

    @staticmethod
    def clip_unit(a) -> tuple[list[float], int]:
        """(the 4 components clipped to [−1, 1], how many were outside)."""
        if -1.0 <= a[0] <= 1.0 and -1.0 <= a[1] <= 1.0 and -1.0 <= a[2] <= 1.0 and -1.0 <= a[3] <= 1.0:
            return list(a), 0  # the common case, without counting
        outside = sum(v > 1.0 or v < -1.0 for v in a)
        return ([-1.0 if v < -1.0 else 1.0 if v > 1.0 else v for v in a] if outside else list(a)), outside

    @staticmethod
    def at_unit(a) -> bool:
        """Is a component at ±1?"""
        return 1.0 in a or -1.0 in a

    @staticmethod
    def saturate(u, residual, effort) -> tuple[list[float], bool, bool]:
        """(clip(u + residual, ±effort), a limit hit, not finite: τ = 0) for 4 floats."""
        tau = [u[i] + residual[i] for i in range(4)]
        if not math.isfinite(tau[0] + tau[1] + tau[2] + tau[3]) and not all(math.isfinite(v) for v in tau):
            return [0.0, 0.0, 0.0, 0.0], False, True
        hit = any(tau[i] > effort[i] or tau[i] < -effort[i] for i in range(4))
        if hit:
            tau = [min(effort[i], max(-effort[i], tau[i])) for i in range(4)]
        return tau, hit, False

    @staticmethod
    def select(conditions: list[bool], choices, default):
        """The choice of the first true condition, else ``default``."""
        return choices[conditions.index(True)] if True in conditions else default

    any = bool

    @staticmethod
    def where(c: bool, a, b):
        return a if c else b

    @staticmethod
    def sum_squares(v) -> float:
        """v0² + v1² + v2² + v3², left to right."""
        return v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]

    @staticmethod
    def any_beyond(v, limits) -> bool:
        """Is a component past its limit in magnitude?"""
        return abs(v[0]) > limits[0] or abs(v[1]) > limits[1] or abs(v[2]) > limits[2] or abs(v[3]) > limits[3]

    @staticmethod
    def row(columns: list, dtype=np.float64) -> np.ndarray:
        """The columns as one vector."""
        return np.fromiter(columns, dtype, len(columns))  # a fifth faster than np.array on a list of floats

    @staticmethod
    def names(code: int) -> str:
        return TERMINATIONS[code]


class Arrays:
    """The task's functions on (N,) numpy columns (N arms: the vector env)."""

    sqrt, exp, sin, cos = np.sqrt, np.exp, np.sin, np.cos

    @staticmethod
    def clip_unit(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(the rows of (N, 4) clipped to [−1, 1], how many components of each were outside)."""
        outside = (np.abs(a) > 1.0).sum(axis=1)
        # np.clip's Python dispatch costs more than the arithmetic
        return (np.minimum(np.maximum(a, -1.0), 1.0) if outside.any() else a.copy()), outside

    @staticmethod
    def at_unit(a: np.ndarray) -> np.ndarray:
        """Per row of (N, 4): is a component at ±1?"""
        return (np.abs(a) == 1.0).any(axis=1)

    @staticmethod
    def saturate(u: np.ndarray, residual: np.ndarray, effort) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per row of (N, 4): (clip(u + residual, ±effort), a limit hit, not finite: τ = 0)."""
        tau = u + residual
        bad = ~np.isfinite(tau).all(axis=1)
        if bad.any():
            tau[bad] = 0.0
        hit = ((tau > effort) | (tau < -effort)).any(axis=1)
        return np.minimum(np.maximum(tau, -effort), effort), hit, bad

    @staticmethod
    def select(conditions, choices, default):
        out = default
        for c, v in zip(reversed(conditions), reversed(choices), strict=True):
            out = np.where(c, v, out)
        return out

    any = staticmethod(np.any)
    where = staticmethod(np.where)

    @staticmethod
    def sum_squares(v: np.ndarray) -> np.ndarray:
        """Σ_i v_i² of the components (rows of a (4, N) array) per arm, added in order as :class:`Floats` adds."""
        return (v * v).sum(axis=0)

    @staticmethod
    def any_beyond(v: np.ndarray, limits) -> np.ndarray:
        return (np.abs(v) > np.asarray(limits)[:, None]).any(axis=0)

    @staticmethod
    def row(columns, dtype=np.float64) -> np.ndarray:
        """The columns side by side: (N, len(columns))."""
        return np.ascontiguousarray(np.array(columns, dtype=dtype).T)

    @staticmethod
    def names(code: np.ndarray) -> np.ndarray:
        return _TERMINATION_NAMES[code]


def error(reference, x) -> tuple:
    """x_d − x with the φ component wrapped to [−π, π): 4 columns (``reference`` and ``x``: ≥ 4 columns each)."""
    return reference[0] - x[0], reference[1] - x[1], reference[2] - x[2], wrap(reference[3] - x[3])


@dataclass
class Outcome:
    """What one step (or a reset) gives the agent, as columns: floats for one arm or (N,) arrays for N."""

    x: tuple  #: true tool pose, 4 columns
    error: tuple  #: true tracking error, 4 columns
    x_measured: tuple  #: pose k(q) from the measured q, 4 columns (= x without noise)
    error_measured: tuple  #: tracking error of x_measured, 4 columns (= error without noise)
    position_error: Any
    orientation_error: Any
    reward_position: Any
    reward_orientation: Any
    reward_effort: Any
    termination: Any  #: int codes into TERMINATIONS


def outcome(task: Tracking, q_true, qd_true, q, reference, action, failed, xp=Floats) -> Outcome:
    """Reward terms and termination of arms at their true states, the pose and error of their measured q, against
    their reference rows, after ``action`` (clipped to [−1, 1]; None at reset: no effort term). Every argument is
    a sequence of columns — q_true, qd_true, q and action 4, reference ≥ 4 — of floats (``xp=Floats``) or the rows
    of a (k, N) array (``xp=Arrays``: the transposed (N, k) arrays of N arms); ``failed`` holds the codes of
    failures the simulation found itself (0: none). The one definition of the task's reward and termination."""
    params = task.params
    x = _pose(q_true[0], q_true[1], q_true[2], q_true[3], params, xp.sin, xp.cos)
    e = error(reference, x)
    pos = xp.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    ori = abs(e[3])
    r_pos = task.w_position * xp.exp(-pos * (1.0 / task.position_scale))
    r_ori = task.w_orientation * xp.exp(-ori * (1.0 / task.orientation_scale))
    r_eff = 0.0 * pos if action is None else -task.w_effort * 0.25 * xp.sum_squares(action)
    speeding = xp.any_beyond(qd_true, params.velocity_limits)
    code = xp.select([failed != 0, pos > task.max_position_error, ori > task.max_orientation_error, speeding],
                     [failed, 2, 3, 4], 0)
    if q is q_true:  # no measurement noise: the measured pose and error are the true ones
        xm, em = x, e
    else:
        xm = _pose(q[0], q[1], q[2], q[3], params, xp.sin, xp.cos)
        em = error(reference, xm)
    return Outcome(x, e, xm, em, pos, ori, r_pos, r_ori, r_eff, code)


_TERMINATION_NAMES = np.array(TERMINATIONS, dtype=object)
assert [n for n, _, _ in OBSERVATION_PARTS] == ["q", "qd", "x", *REFERENCE_NAMES, "error"]  # record()'s order
#: record()'s float64 buffer: the observation's parts (measured), then what only ``info`` holds (true state, tau).
_RECORD_SLICES = _slices([(n, size) for n, size, _ in OBSERVATION_PARTS]
                         + [("q_true", 4), ("qd_true", 4), ("x_true", 4), ("error_true", 4), ("tau", 4)])
#: info's arrays as indices into the buffer — (…, slice) tuples index one arm's (61,) and N arms' (N, 61) alike
_INFO_INDEX = {key: (Ellipsis, _RECORD_SLICES[part]) for key, part in (
    ("q", "q"), ("qd", "qd"), ("q_true", "q_true"), ("qd_true", "qd_true"), ("x", "x_true"), ("x_ref", "x_ref"),
    ("error", "error_true"), ("tau", "tau"))}
_INFO_INDEX["reference"] = (Ellipsis, REFERENCE_SLICE)
_OBSERVATION_INDEX = (Ellipsis, slice(0, OBSERVATION_SIZE))


def record(out: Outcome, t, q, qd, q_true, qd_true, reference, tau, clipped, clip_count, saturated, payload_mass,
           friction_scale, carrying, bounds: tuple[np.ndarray, np.ndarray], xp=Floats) -> tuple[np.ndarray, dict]:
    """(observation, ``info``) of arms: the float32 observation, parts in the order of :data:`OBSERVATION_PARTS`
    ((41,) or (N, 41)), clipped to ``bounds`` where the episode terminated (the last observation of a diverged arm
    stays inside the box); ``info`` as :data:`INFO_KEYS` describes it — (4,)/(25,) arrays and Python scalars for
    one arm (``Floats``), (N, …) arrays for N arms (``Arrays``). Every array is fresh (nothing aliases the
    simulation or the observation)."""
    # one float64 buffer: the observation's 41 entries, then what only info holds; info's arrays are its slices
    buf = xp.row([*q, *qd, *out.x_measured, *reference, *out.error_measured, *q_true, *qd_true, *out.x, *out.error,
                  *tau])
    obs = buf[_OBSERVATION_INDEX].astype(np.float32)
    code = out.termination
    ended = code != 0
    if xp.any(ended):
        if obs.ndim == 1:
            np.clip(obs, bounds[0], bounds[1], out=obs)
        else:
            obs[ended] = np.clip(obs[ended], bounds[0], bounds[1])
    ix = _INFO_INDEX
    return obs, {
        "t": t, "q": buf[ix["q"]], "qd": buf[ix["qd"]], "q_true": buf[ix["q_true"]], "qd_true": buf[ix["qd_true"]],
        "x": buf[ix["x"]], "x_ref": buf[ix["x_ref"]], "reference": buf[ix["reference"]], "error": buf[ix["error"]],
        "position_error": out.position_error, "orientation_error": out.orientation_error, "tau": buf[ix["tau"]],
        "reward_position": out.reward_position, "reward_orientation": out.reward_orientation,
        "reward_effort": out.reward_effort, "clipped": clipped, "clip_count": clip_count, "saturated": saturated,
        "payload_mass": payload_mass, "friction_scale": friction_scale, "carrying": carrying,
        "diverged": (code == 1) | (code == NONFINITE_TORQUE), "termination": xp.names(code),
    }
