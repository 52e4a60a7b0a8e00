"""The controller interface shared by every baseline: control laws over arrays of arms.

A controller is reset with the task of each arm (the reference path, the *nominal* model it may use, the period at
which it is called) and is then a function of its state and of (t, q, q̇) for N arms at once:

- as the env's inner controller: ``tau = controller(t, q, qd)`` at every physics step, t (N,), q and q̇ (N, 4)
  → τ (N, 4) (``gym.make("Scara-Track-v0", inner_controller=controller)`` passes N = 1; the vector env N);
  ``controller(t, q, qd)`` with one state (q of shape (4,)) returns τ (4,);
- as a Gymnasium policy: ``action = controller.policy(obs, info)`` with ``controller.reset(task)`` after each
  ``env.reset`` (``scara_evals`` does this); the action is τ / τ_max, clipped to [−1, 1].

Every baseline is told the nominal model (``task.params``: rigid, viscous friction, the payload if the task says
so), or, given one (:mod:`scara_baselines.identified`), a model identified from the robot's data and a drive's
datasheet; nothing of the simulated drives (nothing in :mod:`scara_baselines` reads ``scara_gym.drive``). On real
drives it is called with the motor encoders' reading, which it takes for the joints' true state.

``reset(tasks)`` starts every arm (a list of tasks, one per arm; one Task is one arm); ``reset(tasks, arms=ids)``
restarts only the arms ``ids`` (the vector env's autoreset). Arms share the robot's geometry; the nominal payload
may differ per arm. Controllers with an internal state (integrators, parameter estimates) advance it by
``task.dt`` per call, and may expose it to the rollout's log through ``log_state()`` (name → (N, k) arrays).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np

from scara_baselines.clik import cached_reference
from scara_gym import dynamics
from scara_gym.compiled import jit
from scara_gym.mjcf import PHYSICS_DT
from scara_gym.params import ScaraParams
from scara_gym.task import Task

_FLOAT64 = np.dtype(np.float64)  # (numpy's dtype of float64 arrays is this one object: an identity test)

#: The columns of a reference row a law reads (:class:`ArmRows`): q_d, q̇_d, q̈_d of the joint-space laws (x_d, ẋ_d,
#: ẍ_d of the operational-space one), 4 each.
POSITION, VELOCITY, ACCELERATION = 0, 4, 8
#: The first column of an optional feed-forward torque (4) in a reference row, after q_d, q̇_d, q̈_d: the laws that
#: take one add it to their torque when the row is that wide (the ``*_identified`` baselines' friction terms).
FEED_FORWARD = 12


def diag4(value, name: str) -> np.ndarray:
    """A gain given as one number or four, as a (4,) array of non-negative floats."""
    arr = np.broadcast_to(np.asarray(value, dtype=float), (4,)) if np.ndim(value) == 0 else np.asarray(value, float)
    if arr.shape != (4,) or not np.isfinite(arr).all() or (arr < 0).any():
        raise ValueError(f"{name} must be one non-negative number or four, got {value!r}")
    return arr.copy()


@jit
def integrate(integral: np.ndarray, i: int, e: tuple, dt: float, bound: np.ndarray) -> tuple:
    """Advance arm i's integral ``integral[i]`` (4,) by ``e`` (4 floats) over ``dt`` [s] (forward Euler, this call's
    e included) and return ∫e as 4 floats. Each ∫e_j is then clamped to [−bound[i, j], bound[i, j]] (the
    anti-windup of the integral laws; an infinite bound: no clamp)."""
    for j in range(4):
        v = integral[i, j] + e[j] * dt
        b = bound[i, j]
        integral[i, j] = -b if v < -b else b if v > b else v
    return integral[i, 0], integral[i, 1], integral[i, 2], integral[i, 3]


@jit
def add_feed_forward(ref: np.ndarray, i: int, out: np.ndarray) -> None:
    """out[i] += the feed-forward torque of arm i's reference row, if the row has one (:data:`FEED_FORWARD`)."""
    if ref.shape[1] > FEED_FORWARD:
        for j in range(4):
            out[i, j] = out[i, j] + ref[i, FEED_FORWARD + j]


@jit
def row4(a: np.ndarray, i: int, at: int) -> tuple:
    """a[i, at:at + 4] as 4 floats."""
    return a[i, at], a[i, at + 1], a[i, at + 2], a[i, at + 3]


@jit
def minus(ref: np.ndarray, i: int, at: int, x: tuple) -> tuple:
    """ref[i, at:at + 4] − x (4 floats): a tracking error."""
    return ref[i, at] - x[0], ref[i, at + 1] - x[1], ref[i, at + 2] - x[2], ref[i, at + 3] - x[3]


class ArmRows:
    """One table per arm (rows on the grid t = k·dt from 0), gathered row by row for the arms' times."""

    def __init__(self, n: int, dt: float) -> None:
        # every arm's table is set before a row is read
        self.tables: list[np.ndarray] = [None] * n  # type: ignore[list-item]
        self.last = np.zeros(n, dtype=np.int64)
        self._shared: bool | None = None
        self.dt = dt

    def set(self, arm: int, table: np.ndarray) -> None:
        self.tables[arm] = table
        self.last[arm] = len(table) - 1
        self._shared = None  # every arm on one table? (found again at the next call)

    def _first(self, t: float) -> int:
        """Arm 0's row index at (or nearest to) the time ``t`` [s], in plain Python (round() is round-half-even, as
        np.rint)."""
        return min(max(int(round(t / self.dt)), 0), int(self.last[0]))

    def row(self, t: float) -> list[float]:
        """Arm 0's row at the time ``t`` [s], as Python floats."""
        return self.tables[0][self._first(t)].tolist()

    def __call__(self, t) -> np.ndarray:
        """Rows at (or nearest to) the times ``t`` (N,) [s], clamped to each table: (N, width)."""
        first = self.tables[0]
        if len(self.tables) == 1:
            k0 = self._first(float(t[0]))
            return first[k0:k0 + 1]
        # np.minimum/np.maximum: np.clip's Python dispatch costs more than the arithmetic at a few arms
        k = np.minimum(np.maximum(np.rint(np.asarray(t, dtype=np.float64) / self.dt).astype(np.int64), 0), self.last)
        if self._shared is None:
            self._shared = all(tab is first for tab in self.tables)
        if self._shared:
            return first[k]
        return np.stack([tab[i] for tab, i in zip(self.tables, k.tolist(), strict=True)])


_JOINT_TABLES: dict[int, tuple[object, np.ndarray]] = {}


def joint_reference(kind: str, task: Task) -> np.ndarray:
    """[q_d, q̇_d, q̈_d] (n, 12) on the 1 ms grid over the task's duration (one table per path, shared)."""
    result = cached_reference(kind, task.trajectory, task.params, task.duration)
    hit = _JOINT_TABLES.get(id(result))
    if hit is None or hit[0] is not result:
        if len(_JOINT_TABLES) > 16:
            _JOINT_TABLES.clear()
        hit = _JOINT_TABLES[id(result)] = (result, np.hstack([result.q, result.qd, result.qdd]))
    return hit[1]


_PATH_TABLES: dict[tuple, tuple[object, np.ndarray]] = {}


def path_table(task: Task) -> np.ndarray:
    """[x_d, ẋ_d, ẍ_d] (n, 12) of the task's path on the 1 ms grid over its duration (one table per path)."""
    n = int(round(task.duration / PHYSICS_DT)) + 1
    key = (task.trajectory.key, n)
    hit = _PATH_TABLES.get(key)
    if hit is None:
        if len(_PATH_TABLES) > 16:
            _PATH_TABLES.clear()
        hit = _PATH_TABLES[key] = (task.trajectory, np.hstack(task.trajectory.sample(PHYSICS_DT * np.arange(n))))
    return hit[1]


class Reference(NamedTuple):
    """The reference of N arms at one time each, every field (N, 4): joint space in q = (θ1, θ2, d3, θ4) order
    [rad, rad, m, rad] and its derivatives [·/s, ·/s²]; operational space x = (x, y, z, φ) [m, m, m, rad] and its
    derivatives."""

    q: np.ndarray  #: q_d, the joint reference (the controller's ``reference``: 2nd-order CLIK or closed-form IK)
    qd: np.ndarray  #: q̇_d
    qdd: np.ndarray  #: q̈_d
    x: np.ndarray  #: x_d, the path
    xd: np.ndarray  #: ẋ_d
    xdd: np.ndarray  #: ẍ_d


def _tasks(task) -> list[Task]:
    tasks = [task] if isinstance(task, Task) else list(task) if isinstance(task, Sequence) else None
    if not tasks or not all(isinstance(t, Task) for t in tasks):
        raise ValueError(f"task must be a scara_gym.Task or a non-empty list of them, got {task!r}")
    return tasks


@dataclass
class Controller:
    """Base class: subclasses set ``name`` and implement :meth:`torque` over (N, 4) arrays, and
    :meth:`_allocate` / :meth:`_reset_arms` if they hold a state or per-arm gains."""

    name = "controller"
    batched = True  #: the env calls this controller with (N,) times and (N, 4) states
    #: joint reference of joint-space controllers: the report's "clik2" (2nd-order CLIK) or "closed_form"
    reference: str = "clik2"

    def reset(self, task: Task | Sequence[Task], arms: Sequence[int] | None = None) -> None:
        tasks = _tasks(task)
        ids = self._check_reset(tasks, arms)
        if arms is None:
            self.tasks = list(tasks)
            self.dt = tasks[0].dt
            self._rows = ArmRows(len(tasks), PHYSICS_DT)
        else:
            for i, t in zip(ids.tolist(), tasks, strict=True):
                self.tasks[i] = t
        for i in ids.tolist():
            self._rows.set(i, self._reference_table(self.tasks[i]))
        self._nominals = [self._nominal(t) for t in self.tasks]
        #: the nominal models' lumped constants, (N, dynamics.N_CONSTANTS)
        self.model = dynamics.constants_rows(self._nominals)
        self._effort = self.tasks[0].params.effort
        self._public_rows: tuple[ArmRows, ArmRows] | None = None  # (joint, path) tables of reference_at, when asked
        if arms is None:
            self._allocate(len(tasks))
        self._reset_arms(ids)

    def _check_reset(self, tasks: list[Task], arms) -> np.ndarray:
        """The arms a reset restarts, after every check (nothing is changed by a reset that fails)."""
        if arms is None:
            ids, dt, first = np.arange(len(tasks)), tasks[0].dt, tasks[0].params
        else:
            if not hasattr(self, "tasks"):
                raise ValueError("reset(tasks) every arm before reset(tasks, arms=...)")
            ids = np.asarray(arms, dtype=np.int64).reshape(-1)
            if len(ids) != len(tasks) or not ((0 <= ids) & (ids < self.n)).all():
                raise ValueError(f"arms must give one arm in [0, {self.n}) per task, got {arms!r}")
            dt, first = self.dt, self.tasks[0].params
        if any(t.dt != dt for t in tasks):
            raise ValueError(f"every arm's task must have the period dt = {dt}, got {sorted({t.dt for t in tasks})}")
        robot = first.with_payload(0.0)
        if any(t.params.with_payload(0.0) != robot for t in tasks):
            raise ValueError("the arms' nominal models may differ in their payload only (one robot geometry)")
        return ids

    @property
    def n(self) -> int:
        """Number of arms."""
        return len(self.tasks)

    @property
    def task(self) -> Task:
        """The task of arm 0 (the single env's)."""
        return self.tasks[0]

    @property
    def params(self) -> ScaraParams:
        """The nominal model of arm 0."""
        return self.tasks[0].params

    # ---- the public API of a controller's law: the reference and the nominal model (docs/baselines.md) ----
    def reference_at(self, t) -> Reference:
        """The reference of every arm at the times ``t`` (N,) [s] (a number: the same time for every arm): q_d, q̇_d,
        q̈_d of the joint reference (the ``reference`` field's kind) and x_d, ẋ_d, ẍ_d of the path, each (N, 4).
        Sampled on the 1 ms grid, the sample nearest t, held at the ends (t < 0, t past the task's duration):
        the rows the baselines' laws read."""
        n = self.n
        times = np.full(n, float(t)) if np.ndim(t) == 0 else np.asarray(t, dtype=np.float64)
        if times.shape != (n,) or not np.isfinite(times).all():
            raise ValueError(f"t must be a finite time or ({n},) finite times [s] for the {n} arm(s), got "
                             f"shape {times.shape}")
        if self._public_rows is None:
            joint, path = ArmRows(n, PHYSICS_DT), ArmRows(n, PHYSICS_DT)
            for i, task in enumerate(self.tasks):
                joint.set(i, joint_reference(self.reference, task))
                path.set(i, path_table(task))
            self._public_rows = (joint, path)
        j, p = (rows(times) for rows in self._public_rows)
        return Reference(j[:, 0:4], j[:, 4:8], j[:, 8:12], p[:, 0:4], p[:, 4:8], p[:, 8:12])

    @property
    def nominal_models(self) -> list[ScaraParams]:
        """The model this controller uses, per arm: the task's nominal ``params`` (an identified model in the
        ``*_identified`` baselines). :meth:`mass_matrix` and the other model methods compute with it."""
        return list(self._nominals)

    @property
    def effort(self) -> np.ndarray:
        """The effort limits τ_max (4,) [N m, N m, N, N m]: the env clips every torque to ±τ_max."""
        return self._effort.copy()

    def _states(self, **arrays: np.ndarray) -> list[np.ndarray]:
        """The (N, 4) float arrays given, checked: ValueError naming the first of another shape."""
        out = []
        for name, a in arrays.items():
            a = np.asarray(a, dtype=np.float64)
            if a.shape != (self.n, 4):
                raise ValueError(f"{name} must have shape ({self.n}, 4) for the {self.n} arm(s), got {a.shape}")
            out.append(a)
        return out

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """B̂(q) (N, 4, 4) of each arm's nominal model at q (N, 4) [kg m², kg m, kg]: ``scara_gym.dynamics.inertia``."""
        (q,) = self._states(q=q)
        return np.stack([dynamics.inertia(qi, p) for qi, p in zip(q, self._nominals, strict=True)])

    def coriolis_torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Ĉ(q, q̇)q̇ (N, 4) [N m, N m, N, N m] of each arm's nominal model (``scara_gym.dynamics.coriolis``)."""
        q, qd = self._states(q=q, qd=qd)
        return np.stack([dynamics.coriolis(qi, wi, p) @ wi for qi, wi, p in zip(q, qd, self._nominals, strict=True)])

    def friction_torque(self, qd: np.ndarray) -> np.ndarray:
        """F̂_v q̇ (N, 4) [N m, N m, N, N m], the nominal viscous friction (``scara_gym.dynamics.friction``)."""
        (qd,) = self._states(qd=qd)
        return np.stack([dynamics.friction(wi, p) for wi, p in zip(qd, self._nominals, strict=True)])

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """ĝ(q) (N, 4) [N m, N m, N, N m] of each arm's nominal model, payload included if the task gives it one
        (``scara_gym.dynamics.gravity``)."""
        (q,) = self._states(q=q)
        return np.stack([dynamics.gravity(qi, p) for qi, p in zip(q, self._nominals, strict=True)])

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """τ = B̂(q)q̈ + Ĉ(q, q̇)q̇ + F̂_v q̇ + ĝ(q) (N, 4) of each arm's nominal model, for q, q̇, q̈ (N, 4): the
        compiled formula the baselines use (``scara_gym.dynamics.inverse_dynamics_rows``), one call for N arms."""
        q, qd, qdd = self._states(q=q, qd=qd, qdd=qdd)
        return dynamics.inverse_dynamics_rows(q, qd, qdd, self.model)

    def _reference_table(self, task: Task) -> np.ndarray:
        return joint_reference(self.reference, task)

    def _nominal(self, task: Task) -> ScaraParams:
        """The model this controller uses for an arm's task: the task's nominal one (an identified model in the
        ``*_identified`` baselines)."""
        return task.params

    def _allocate(self, n: int) -> None:
        """Create the per-arm state for n arms (stateless controllers have none)."""

    def _reset_arms(self, arms: np.ndarray) -> None:
        """Reset the integrators, estimates and per-arm gains of ``arms``."""

    def torque(self, t: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """τ (N, 4) for times t (N,) [s] and states q, q̇ (N, 4): :meth:`law` with each arm's reference row."""
        n = self.n
        if not (q.shape == qd.shape == (n, 4) and t.shape == (n,)):  # the compiled law reads n rows of each
            raise ValueError(f"t, q and qd must have shapes ({n},), ({n}, 4), ({n}, 4) for the {n} arm(s) this "
                             f"controller was reset for, got {t.shape}, {q.shape}, {qd.shape}")
        out = np.empty((n, 4))
        self.law(q, qd, self._rows(t), out)
        return out

    def law(self, q: np.ndarray, qd: np.ndarray, ref: np.ndarray, out: np.ndarray) -> None:
        """The control law, written once: τ of the arms into ``out`` (N, 4) from q, q̇ (N, 4) and their reference
        rows ``ref`` (N, k). The baselines call a compiled kernel (:mod:`scara_gym.compiled`); a controller of
        one's own may instead override :meth:`torque` and read :meth:`reference_at` and the model methods."""
        raise NotImplementedError

    def __call__(self, t, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Joint torques/forces τ at time(s) t [s] for the state(s) (q, q̇): (N, 4), or (4,) for one state."""
        if type(t) is type(q) is type(qd) is np.ndarray and t.dtype is _FLOAT64 and q.dtype is _FLOAT64 \
                and qd.dtype is _FLOAT64 and q.ndim == 2:  # the envs' (N,) and (N, 4) float64 arrays
            return self.torque(t, q, qd)
        q, qd = np.asarray(q, dtype=np.float64), np.asarray(qd, dtype=np.float64)
        if q.ndim == 1:
            return self.torque(np.array([t], dtype=np.float64).reshape(1), q[None], qd[None])[0]
        t = np.full(len(q), t, dtype=np.float64) if np.ndim(t) == 0 else np.asarray(t, dtype=np.float64)
        return self.torque(t, q, qd)

    def policy(self, obs: np.ndarray, info: dict) -> np.ndarray:
        """The Gymnasium action for this step: τ / τ_max from the measured state in ``info`` (one arm or N)."""
        tau = self(info["t"], info["q"], info["qd"])
        return np.clip(tau / self._effort, -1.0, 1.0).astype(np.float32)

    def log_state(self) -> dict[str, np.ndarray]:
        """Internal state to log, once per control step: name → (N, k) array, row i of arm i (e.g. the adaptive
        π̂). The arrays may be the live state: a caller that keeps them copies them. Default: nothing."""
        return {}

    def gains(self) -> dict:
        """The controller's gains and options (its dataclass fields)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


class Group:
    """Several batched controllers side by side over the arms of one vector env: controller j drives the arms
    ``arms[j]``. Times the calls of each (``elapsed[j]``, seconds), so a rollout can report every controller's own
    compute time."""

    batched = True

    def __init__(self, controllers: Sequence[Controller], arms: Sequence[Sequence[int]]) -> None:
        if len(controllers) != len(arms) or not controllers:
            raise ValueError("a Group needs one list of arms per controller")
        self.controllers = list(controllers)
        self.arms = [np.asarray(a, dtype=np.int64) for a in arms]
        every = np.sort(np.concatenate(self.arms))
        if not np.array_equal(every, np.arange(len(every))):
            raise ValueError(f"the arms of a Group must be 0..N-1, each once, got {[a.tolist() for a in self.arms]}")
        self.n = len(every)
        self.elapsed = np.zeros(len(self.controllers))
        # a run of consecutive arms as a slice: views instead of copies at every 1 ms step (a controller reads its
        # arms' states, it does not write to them)
        self._index = [slice(int(a[0]), int(a[-1]) + 1) if len(a) and np.array_equal(a, np.arange(a[0], a[-1] + 1))
                       else a for a in self.arms]

    def reset(self, task, arms: Sequence[int] | None = None) -> None:
        tasks = _tasks(task)
        if arms is None:
            if len(tasks) != self.n:
                raise ValueError(f"a Group of {self.n} arms needs {self.n} tasks, got {len(tasks)}")
            for c, ids in zip(self.controllers, self.arms, strict=True):
                c.reset([tasks[i] for i in ids.tolist()])
            return
        where = dict(zip(np.asarray(arms).tolist(), tasks, strict=True))
        for c, ids in zip(self.controllers, self.arms, strict=True):
            local = [j for j, i in enumerate(ids.tolist()) if i in where]
            if local:
                c.reset([where[int(ids[j])] for j in local], arms=local)

    def __call__(self, t, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        if not (type(t) is np.ndarray and t.shape == (self.n,)):  # the envs pass (N,) times already
            t = np.broadcast_to(np.asarray(t, dtype=np.float64), (self.n,))
        if len(self.controllers) == 1:  # one controller drives every arm: its torques are the Group's
            clock = time.perf_counter
            start = clock()
            tau = self.controllers[0](t, q, qd)
            self.elapsed[0] += clock() - start
            return tau
        out = np.empty((self.n, 4))
        for j, (c, ids) in enumerate(zip(self.controllers, self._index, strict=True)):
            start = time.perf_counter()
            out[ids] = c(t[ids], q[ids], qd[ids])
            self.elapsed[j] += time.perf_counter() - start
        return out

    def policy(self, obs: np.ndarray, info: dict) -> np.ndarray:
        """Each controller's actions for its arms, from the batched ``info`` of the vector env."""
        out = np.empty((self.n, 4), dtype=np.float32)
        for j, (c, ids) in enumerate(zip(self.controllers, self._index, strict=True)):
            start = time.perf_counter()
            out[ids] = c.policy(obs[ids], {k: info[k][ids] for k in ("t", "q", "qd")})
            self.elapsed[j] += time.perf_counter() - start
        return out
