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
from functools import cached_property
from typing import Any

import numpy as np

from scara_gym.bounds import bounded
from scara_gym.compiled import jit, ufunc
from scara_gym.kinematics import pose_of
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
REFERENCE_SLICES: Mapping[str, slice] = {n: slice(a, b) for n, a, b in REFERENCE_PARTS}

#: Why an episode terminated, by code (0: it did not).
TERMINATIONS = ("", "diverged", "position_error", "orientation_error", "velocity", "nonfinite_torque")
#: The codes of :data:`TERMINATIONS` (0: the episode goes on).
DIVERGED, POSITION_BOUND, ORIENTATION_BOUND, SPEEDING, NONFINITE_TORQUE = range(1, len(TERMINATIONS))
assert TERMINATIONS[NONFINITE_TORQUE] == "nonfinite_torque" and TERMINATIONS[DIVERGED] == "diverged"

#: What ``info`` holds after every reset and step (the vector env: the same keys, one row per arm).
INFO_KEYS: tuple[tuple[str, str], ...] = (
    ("t", "time of the returned state [s]"),
    ("q", "measured joint positions (4,) — what a controller may use; = q_true without measurement noise and "
          "drive (with one: the motor encoders' reading, delayed)"),
    ("qd", "measured joint velocities (4,)"),
    ("q_true", "true joint positions (4,)"),
    ("qd_true", "true joint velocities (4,)"),
    ("x", "true tool pose (x, y, z, φ) (4,)"),
    ("x_ref", "reference x_d (4,)"),
    ("reference", "x_d, ẋ_d, ẍ_d, q_d, q̇_d, q̈_d, phase (25,), laid out as REFERENCE_PARTS"),
    ("error", "true tracking error x_d − x, φ wrapped to [−π, π) (4,)"),
    ("position_error", "‖x_d − x‖ over (x, y, z) [m]"),
    ("orientation_error", "|φ_d − φ| wrapped [rad]"),
    ("tau", "torques/forces handed to the actuators in the last physics step (4,) [N m, N m, N, N m]: after "
            "clipping, `torque_delay` and `torque_noise`; a drive's lag, gain error and cogging come after"),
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
#: What ``info`` holds besides under a drive other than the ideal one (``drive=``, ``drive_range=``).
DRIVE_INFO_KEYS: Mapping[str, str] = {
    "drive_friction": "this episode's friction factor on F_c, F_s and F_v (the drive's temperature drift)",
    "drive_gain_error": "this episode's drive-gain errors ε (4,): applied = (1 + ε) · commanded",
}

DEFAULT_REWARD_WEIGHTS: Mapping[str, float] = {"position": 1.0, "orientation": 0.3, "effort": 0.05}
_MAX_WEIGHT = 1e6


@ufunc
def wrap(angle: float) -> float:
    """angle wrapped to [−π, π) — floats or arrays, and inside kernels (the one wrapping of the project)."""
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
                   bounded(position_scale, "position_scale"), bounded(orientation_scale, "orientation_scale"),
                   bounded(max_position_error, "max_position_error"),
                   bounded(max_orientation_error, "max_orientation_error"))

    def __getstate__(self) -> dict:
        # the cached arrays are rebuilt read-only after a pickle (which restores arrays writable: a writable
        # constants array would make the kernels compile a second signature, seconds at the first step)
        return {k: v for k, v in self.__dict__.items() if k not in ("constants", "bounds")}

    @property
    def reward_weights(self) -> dict[str, float]:
        return {"position": self.w_position, "orientation": self.w_orientation, "effort": self.w_effort}

    @cached_property
    def constants(self) -> np.ndarray:
        """The task's numbers as the kernel reads them, laid out as :data:`_CONSTANTS` (read-only)."""
        p = self.params
        low, high = self.bounds
        c = np.array([p.a1, p.a2, p.d0, self.w_position, self.w_orientation, self.w_effort,
                      1.0 / self.position_scale, 1.0 / self.orientation_scale, self.max_position_error,
                      self.max_orientation_error, *p.velocity_limits, *low.tolist(), *high.tolist()])
        c.flags.writeable = False
        return c

    @cached_property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of the observation (float32, (41,)): :func:`observation_bounds` of the robot."""
        return observation_bounds(self.params)


#: The columns of :attr:`Tracking.constants`: geometry, reward, termination bounds, then the observation's float32
#: bounds (41 low, 41 high).
A1, A2, D0, W_POSITION, W_ORIENTATION, W_EFFORT, INV_POSITION_SCALE, INV_ORIENTATION_SCALE, MAX_POSITION, \
    MAX_ORIENTATION, VELOCITY_LIMITS = range(11)
OBS_LOW = VELOCITY_LIMITS + 4
OBS_HIGH = OBS_LOW + OBSERVATION_SIZE
#: The columns of :attr:`Observed.scalars`: ‖e_p‖ [m], |e_φ| [rad], the three reward terms.
POSITION_ERROR, ORIENTATION_ERROR, REWARD_POSITION, REWARD_ORIENTATION, REWARD_EFFORT = range(5)
_SCALARS = 5
assert [n for n, _, _ in OBSERVATION_PARTS] == ["q", "qd", "x", *REFERENCE_NAMES, "error"]  # the buffer's order
#: The float64 buffer of a step: the observation's parts (measured), then what only ``info`` holds (true state, τ).
RECORD_SLICES: Mapping[str, slice] = _slices([(n, size) for n, size, _ in OBSERVATION_PARTS]
                                             + [("q_true", 4), ("qd_true", 4), ("x_true", 4), ("error_true", 4),
                                                ("tau", 4)])
RECORD_SIZE = RECORD_SLICES["tau"].stop
SCALARS_AT = RECORD_SIZE  #: the step buffer's scalars (:data:`POSITION_ERROR` …) follow the record
RECORD_WIDTH = RECORD_SIZE + _SCALARS  #: a step buffer's row: the record and the scalars
_Q, _QD, _X, _REF, _ERR = (RECORD_SLICES[n].start for n in ("q", "qd", "x", "x_ref", "error"))
_Q_TRUE, _QD_TRUE, _X_TRUE, _ERR_TRUE, _TAU = (RECORD_SLICES[n].start for n in
                                               ("q_true", "qd_true", "x_true", "error_true", "tau"))


@jit
def _pose_error(q: np.ndarray, ref: np.ndarray, c: np.ndarray, row: np.ndarray, x_at: int, e_at: int) -> None:
    """k(q) into row[x_at:x_at + 4] and x_d − k(q) (φ wrapped) into row[e_at:e_at + 4]."""
    x = pose_of(q[0], q[1], q[2], q[3], c[A1], c[A2], c[D0])
    for j in range(4):
        row[x_at + j] = x[j]
    row[e_at], row[e_at + 1], row[e_at + 2] = ref[0] - x[0], ref[1] - x[1], ref[2] - x[2]
    row[e_at + 3] = wrap(ref[3] - x[3])


@jit
def _true_state(state: np.ndarray, row: np.ndarray, at: int) -> bool:
    """The 4 entries of ``state`` into ``row[at:]``, a non-finite one as 0 (never reported); were all finite?"""
    finite = True
    for j in range(4):
        v = state[j]
        if math.isfinite(v):
            row[at + j] = v
        else:
            row[at + j], finite = 0.0, False
    return finite


@jit
def _observe_arm(i, q_true, qd_true, ref, action, failed, tau, warned, stepped, noise, stds, draw, memory, seen, c,
                 buf, code):
    row = buf[i]
    finite = _true_state(q_true[i], row, _Q_TRUE) & _true_state(qd_true[i], row, _QD_TRUE)
    fail = failed[i]
    if (warned[i] or not finite) and stepped[i] and fail == 0:
        fail = DIVERGED  # MuJoCo reset a diverging state itself, or it is not finite
    for j in range(4):
        row[_TAU + j] = tau[i, j]
    for j in range(ref.shape[1]):
        row[_REF + j] = ref[i, j]
    _pose_error(row[_Q_TRUE:_Q_TRUE + 4], ref[i], c, row, _X_TRUE, _ERR_TRUE)
    e = row[_ERR_TRUE:_ERR_TRUE + 4]
    pos = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    ori = abs(e[3])
    s = row[SCALARS_AT:]
    s[POSITION_ERROR], s[ORIENTATION_ERROR] = pos, ori
    s[REWARD_POSITION] = c[W_POSITION] * math.exp(-pos * c[INV_POSITION_SCALE])
    s[REWARD_ORIENTATION] = c[W_ORIENTATION] * math.exp(-ori * c[INV_ORIENTATION_SCALE])
    if action.shape[0] == 0:  # at reset: no effort term
        s[REWARD_EFFORT] = 0.0 * pos
    else:
        a = action[i]
        s[REWARD_EFFORT] = -c[W_EFFORT] * 0.25 * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3])
    speeding = False
    for j in range(4):
        speeding = speeding or abs(row[_QD_TRUE + j]) > c[VELOCITY_LIMITS + j]
    code[i] = fail if fail != 0 else POSITION_BOUND if pos > c[MAX_POSITION] else \
        ORIENTATION_BOUND if ori > c[MAX_ORIENTATION] else SPEEDING if speeding else 0
    if noise.shape[0] == 0 and seen.shape[0] == 0:  # measured = true
        for j in range(4):
            row[_Q + j], row[_QD + j] = row[_Q_TRUE + j], row[_QD_TRUE + j]
            row[_X + j], row[_ERR + j] = row[_X_TRUE + j], row[_ERR_TRUE + j]
        return
    for j in range(4):
        q, qd = (seen[i, j], seen[i, 4 + j]) if seen.shape[0] else (row[_Q_TRUE + j], row[_QD_TRUE + j])
        if noise.shape[0] == 0:
            row[_Q + j], row[_QD + j] = q, qd
            continue
        if draw[i]:
            memory[i, j] = q + stds[0] * noise[i, j]
            memory[i, 4 + j] = qd + stds[1] * noise[i, 4 + j]
        row[_Q + j], row[_QD + j] = memory[i, j], memory[i, 4 + j]
    _pose_error(row[_Q:_Q + 4], ref[i], c, row, _X, _ERR)


@jit
def observe_rows(q_true, qd_true, ref, action, failed, tau, warned, stepped, noise, stds, draw, memory, seen, c,
                 buf, code, obs):
    """:func:`observe`'s kernel, its arrays given (``noise`` and ``action`` of no rows: none), its output into
    ``buf``, ``code`` and ``obs``."""
    for i in range(q_true.shape[0]):
        _observe_arm(i, q_true, qd_true, ref, action, failed, tau, warned, stepped, noise, stds, draw, memory, seen,
                     c, buf, code)
        ended = code[i] != 0  # the last observation of a diverged arm stays inside the box
        for j in range(obs.shape[1]):
            v = np.float32(buf[i, j])
            obs[i, j] = min(max(v, np.float32(c[OBS_LOW + j])), np.float32(c[OBS_HIGH + j])) if ended else v


NO_ROWS = np.zeros((0, 8))  #: "no action" / "no measurement noise" (a row count of 0)
NO_STDS = np.zeros(2)  #: (σ_q, σ_q̇) of no measurement noise


@dataclass
class Observed:
    """What one step (or a reset) gives N arms: the float64 buffer (N, :data:`RECORD_SIZE`) laid out as
    :data:`RECORD_SLICES`, the scalars (N, 5) (:data:`POSITION_ERROR` …), the termination codes (N,) and the
    float32 observations (N, 41), clipped to the observation bounds where the episode terminated."""

    buffer: np.ndarray
    scalars: np.ndarray
    code: np.ndarray
    obs: np.ndarray


def observe(task: Tracking, q_true: np.ndarray, qd_true: np.ndarray, reference: np.ndarray,
            action: np.ndarray | None, failed: np.ndarray, tau: np.ndarray, warned: np.ndarray,
            stepped: np.ndarray, noise: np.ndarray | None = None, stds: np.ndarray = NO_STDS,
            draw: np.ndarray | None = None, memory: np.ndarray | None = None,
            seen: np.ndarray | None = None) -> Observed:
    """Reward terms and termination of N arms at their true states (N, 4), the pose and error of their measured
    (q, q̇) against their reference rows (N, 25), after ``action`` (N, 4) clipped to [−1, 1] (None at reset: no
    effort term), with the torques ``tau`` (N, 4) applied. ``failed`` (N,) holds the codes of failures the
    simulation found itself (0: none); an arm that ``stepped`` with MuJoCo ``warned`` or a non-finite state fails
    with code 1 (its non-finite entries are reported as 0).

    Measurement: what the sensors give is ``seen`` (N, 8: q, q̇ as the drive's encoders measure them), or the true
    state if None. Without ``noise`` it is the measured state. With it, the arms that ``draw`` (N,) measure it plus
    ``stds`` (σ_q, σ_q̇) times their standard normal draws ``noise`` (N, 8) and keep that in ``memory`` (N, 8); the
    others report what ``memory`` holds. The one definition of the task's observation,
    reward and termination."""
    n = len(q_true)
    buf = np.empty((n, RECORD_WIDTH))
    out = Observed(buf, buf[:, SCALARS_AT:], np.empty(n, dtype=np.int64), np.empty((n, OBSERVATION_SIZE),
                                                                                   dtype=np.float32))
    if noise is None:
        noise, draw, memory = NO_ROWS, stepped, NO_ROWS
    observe_rows(q_true, qd_true, reference, NO_ROWS if action is None else action, failed, tau, warned, stepped,
                 noise, stds, draw, memory, NO_ROWS if seen is None else seen, task.constants, buf, out.code,
                 out.obs)
    return out


#: info's arrays as slices of the buffer
INFO_SLICES: Mapping[str, slice] = {key: RECORD_SLICES[part] for key, part in (
    ("q", "q"), ("qd", "qd"), ("q_true", "q_true"), ("qd_true", "qd_true"), ("x", "x_true"), ("x_ref", "x_ref"),
    ("error", "error_true"), ("tau", "tau"))} | {"reference": REFERENCE_SLICE}


def info(out: Observed, t, counts: tuple, episode: tuple) -> dict[str, Any]:
    """``info`` of N arms as :data:`INFO_KEYS` describes it, each key an (N, …) array (fresh: nothing aliases the
    simulation or the observation): ``counts`` = (clipped, clip_count, saturated), ``episode`` = (payload_mass,
    friction_scale, carrying), each (N,)."""
    buf, s, code = out.buffer, out.scalars, out.code
    return {
        "t": t, **{key: buf[:, sl] for key, sl in INFO_SLICES.items()},
        "position_error": s[:, POSITION_ERROR], "orientation_error": s[:, ORIENTATION_ERROR],
        "reward_position": s[:, REWARD_POSITION], "reward_orientation": s[:, REWARD_ORIENTATION],
        "reward_effort": s[:, REWARD_EFFORT], "clipped": counts[0], "clip_count": counts[1], "saturated": counts[2],
        "payload_mass": episode[0], "friction_scale": episode[1], "carrying": episode[2],
        "diverged": (code == DIVERGED) | (code == NONFINITE_TORQUE), "termination": _TERMINATION_NAMES[code],
    }


_INFO_Q, _INFO_QD, _INFO_Q_TRUE, _INFO_QD_TRUE, _INFO_X, _INFO_X_REF, _INFO_ERROR, _INFO_TAU = (
    INFO_SLICES[k] for k in ("q", "qd", "q_true", "qd_true", "x", "x_ref", "error", "tau"))


def info_of_one(buf: np.ndarray, code: int, t: float, counts: tuple, episode: tuple) -> dict[str, Any]:
    """``info`` of a single arm from its step buffer's row ``buf`` (:data:`RECORD_WIDTH`,) and termination
    ``code``: (4,)/(25,) arrays and Python scalars (what Gymnasium's and SB3's checkers ask of a single env)."""
    pos, ori, r_pos, r_ori, r_eff = buf[SCALARS_AT:].tolist()
    return {
        "t": t, "q": buf[_INFO_Q], "qd": buf[_INFO_QD], "q_true": buf[_INFO_Q_TRUE], "qd_true": buf[_INFO_QD_TRUE],
        "x": buf[_INFO_X], "x_ref": buf[_INFO_X_REF], "error": buf[_INFO_ERROR], "tau": buf[_INFO_TAU],
        "reference": buf[REFERENCE_SLICE], "position_error": pos, "orientation_error": ori,
        "reward_position": r_pos, "reward_orientation": r_ori,
        "reward_effort": r_eff, "clipped": counts[0], "clip_count": counts[1], "saturated": counts[2],
        "payload_mass": episode[0], "friction_scale": episode[1], "carrying": episode[2],
        "diverged": code == DIVERGED or code == NONFINITE_TORQUE, "termination": TERMINATIONS[code],
    }


_TERMINATION_NAMES = np.array(TERMINATIONS, dtype=object)
