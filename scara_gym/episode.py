"""What one episode of one arm is — its path, time window, payload, friction and initial state — drawn from the
arm's ``numpy.random.Generator``. The single env and every arm of the vector env draw through :func:`draw`, in the
same order, so the same seed gives the same episode in both.

Order of the draws: the path (``trajectory="random"``), the payload (``payload_range``), the friction factor
(``friction_range``), the window start (``window``), the initial joint noise (``init_noise``), then the
disturbances' (:func:`scara_gym.disturbances.draw`: parameter factors, pick and place points, torque-noise seed).
Each is drawn only when its kwarg is on.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from scara_gym import disturbances
from scara_gym import drive as drives
from scara_gym.drive import DrawnDrive, Drive, DriveRange
from scara_gym.mjcf import PHYSICS_DT
from scara_gym.params import ScaraParams
from scara_gym.task import Task
from scara_gym.tracking import REFERENCE_SLICES, reference_table
from scara_gym.trajectory import Trajectory, random_path
from scara_gym.validation import positive

RESET_OPTIONS = ("trajectory", "payload_mass")
#: An episode's reference table is tabulated whole at reset: this caps its length (a 45 s path at 1 ms: 45 001).
MAX_EPISODE_STEPS = 2_000_000


@dataclass(frozen=True)
class Settings:
    """The env kwargs that decide episodes (validated by the env)."""

    params: ScaraParams
    trajectory: Trajectory | None  #: None: a new random path per episode
    payload_mass: float
    payload_range: tuple[float, float] | None
    friction_range: tuple[float, float] | None
    hold_time: float
    window: float | None
    control_dt: float
    init_noise: float
    payload_known: bool
    disturbances: disturbances.Disturbances = disturbances.Disturbances()
    #: the robot's drives (None: ideal); a :class:`~scara_gym.drive.DriveRange` draws one per episode
    drive: Drive | DriveRange | None = None


@dataclass(frozen=True)
class Episode:
    trajectory: Trajectory
    start_time: float  #: [s]
    n_steps: int  #: control steps until truncation
    payload_mass: float  #: simulated [kg]
    friction_scale: float
    reference: np.ndarray  #: (n_steps + 1, 25) read-only rows at start_time + k·control_dt
    q0: np.ndarray
    qd0: np.ndarray
    task: Task  #: what a policy is told (dt = control_dt)
    #: the simulated robot when its parameters are randomised (``param_randomization``), else None (nominal)
    robot: ScaraParams | None = None
    #: physics steps [pick, place) of path time while the payload is on the tool (``pick_place``), else None
    carry: tuple[int, int] | None = None
    noise_seed: int | None = None  #: seed of the torque-noise stream (``torque_noise``), else None
    drive: DrawnDrive | None = None  #: this episode's drive (its draws), None for ideal drives

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.reference.flags.writeable = False  # as built (a pickle restores arrays writable; see Tracking)

    @property
    def first_step(self) -> int:
        """The physics step at the episode's start: start_time / 1 ms."""
        return int(round(self.start_time / PHYSICS_DT))

    def carrying(self, step: int) -> bool:
        """Is the payload on the tool during physics step ``step`` (path time step · 1 ms)? Always, without
        pick-and-place."""
        return self.carry is None or bool(disturbances.active(self.carry[0], self.carry[1], step))

    @property
    def controller_task(self) -> Task:
        """What an inner controller is told (dt = the physics step)."""
        t = self.task
        return Task(trajectory=t.trajectory, params=t.params, dt=PHYSICS_DT, physics_dt=PHYSICS_DT,
                    duration=t.duration, start_time=t.start_time)


#: The reference tables a cache keeps beside the newest one, at most [bytes]: a long window's table is hundreds of
#: MB, and every reset of a windowed env draws a new start.
MAX_CACHE_BYTES = 256 * 2**20


class ReferenceCache:
    """Reference tables by (path, start, steps, period), the last few kept (arms on one path share one table): at
    most ``size`` of them and, the newest aside, :data:`MAX_CACHE_BYTES`."""

    def __init__(self, size: int = 8) -> None:
        self._tables: OrderedDict[tuple, tuple[Trajectory, np.ndarray]] = OrderedDict()
        self.size = size

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        for _, table in self._tables.values():
            table.flags.writeable = False  # as built (a pickle restores arrays writable; see Tracking)

    @property
    def nbytes(self) -> int:
        """The bytes of the tables kept."""
        return sum(t.nbytes for _, t in self._tables.values())

    def get(self, traj: Trajectory, params: ScaraParams, t0: float, n: int, dt: float) -> np.ndarray:
        key = (traj.key, t0, n, dt)  # the path's content hash: never an address that a new path could reuse
        hit = self._tables.get(key)
        if hit is not None:
            self._tables.move_to_end(key)
            return hit[1]
        table = reference_table(traj, params, t0 + dt * np.arange(n + 1))
        self._tables[key] = (traj, table)
        while len(self._tables) > self.size or (len(self._tables) > 1 and self.nbytes > MAX_CACHE_BYTES):
            self._tables.popitem(last=False)
        return table


def check_settings(s: Settings) -> Settings:
    """``ValueError`` at construction for settings whose every episode would be empty or too long to tabulate."""
    if s.window is not None and int(round(s.window / s.control_dt)) < 1:
        raise ValueError(f"window must hold at least one control period ({s.control_dt:g} s), got {s.window:g} s")
    if s.hold_time / s.control_dt > MAX_EPISODE_STEPS:
        raise ValueError(f"hold_time must be at most {MAX_EPISODE_STEPS} control periods "
                         f"({MAX_EPISODE_STEPS * s.control_dt:g} s), got {s.hold_time:g} s")
    if s.trajectory is not None:
        total = s.trajectory.duration + s.hold_time
        steps = int(round((total if s.window is None else min(s.window, total)) / s.control_dt))
        if not 1 <= steps <= MAX_EPISODE_STEPS:
            raise ValueError(f"control_dt = {s.control_dt:g} s gives {steps} control steps per episode of "
                             f"{total:g} s (path + hold_time); it must give 1 to {MAX_EPISODE_STEPS}")
    return s


def check_options(options: Mapping[str, Any] | None, settings: Settings | None = None) -> dict[str, Any]:
    """Reset options validated before anything is drawn or changed (an option's path against the ``settings``'
    pick and place points)."""
    if options is not None and not isinstance(options, Mapping):
        raise ValueError(f"options must be a dict of reset options ({', '.join(RESET_OPTIONS)}) or None, got "
                         f"{type(options).__name__}")
    options = dict(options or {})
    unknown = sorted(set(options) - set(RESET_OPTIONS))
    if unknown:
        raise ValueError(f"unknown reset options {unknown}; known: {', '.join(RESET_OPTIONS)}")
    traj = options.get("trajectory")
    if traj is not None and not isinstance(traj, Trajectory):
        raise ValueError(f"options['trajectory'] must be a Trajectory, got {type(traj).__name__}")
    points = settings.disturbances.pick_place if settings is not None else None
    if traj is not None and isinstance(points, tuple):
        disturbances.check_points(points, traj)
    if options.get("payload_mass") is not None:
        options["payload_mass"] = positive(options["payload_mass"], "options['payload_mass']", allow_zero=True)
    return options


def draw(settings: Settings, rng: np.random.Generator, options: Mapping[str, Any], cache: ReferenceCache) -> Episode:
    """One episode from ``rng`` (options as checked by :func:`check_options`)."""
    s = settings
    traj = options.get("trajectory")
    if traj is None:
        traj = random_path(rng, params=s.params) if s.trajectory is None else s.trajectory
    payload = options.get("payload_mass")
    if payload is None:
        payload = draw_payload(rng, s.payload_range) if s.payload_range else s.payload_mass
    friction = float(rng.uniform(*s.friction_range)) if s.friction_range else 1.0
    total = traj.duration + s.hold_time
    t0, n_steps = _window(total, s, rng)
    reference = cache.get(traj, s.params, t0, n_steps, s.control_dt)
    q0 = reference[0, REFERENCE_SLICES["q_ref"]].copy()
    if s.init_noise > 0:
        q0 = q0 + rng.normal(0.0, s.init_noise, 4)
    q0 = np.clip(q0, s.params.lower, s.params.upper)
    nominal = s.params.with_payload(payload) if s.payload_known else s.params.with_payload(0.0)
    task = Task(trajectory=traj, params=nominal, dt=s.control_dt, physics_dt=PHYSICS_DT, duration=total,
                start_time=t0)
    extra = disturbances.draw(s.disturbances, rng, traj, s.params)
    drawn = None if s.drive is None else drives.draw(s.drive, rng)  # (the last draw: the others' streams as before)
    return Episode(traj, t0, n_steps, float(payload), friction, reference, q0,
                   reference[0, REFERENCE_SLICES["qd_ref"]].copy(), task, extra.robot, extra.carry, extra.noise_seed,
                   drawn)


def draw_payload(rng: np.random.Generator, payload_range: tuple[float, float],
                 zero_fraction: float | None = None) -> float:
    """An episode's payload [kg]: uniform in ``payload_range``; with ``zero_fraction``, none (0 kg) in that share of
    the episodes (a uniform draw first, and the payload's only when it is not 0). The one payload randomiser: the
    env's ``payload_range`` and the training's episodes draw through it."""
    if zero_fraction is not None and rng.random() < zero_fraction:
        return 0.0
    return float(rng.uniform(*payload_range))


def _window(total: float, s: Settings, rng: np.random.Generator) -> tuple[float, int]:
    """(start time, control steps) of the episode over a path of ``total`` seconds (path + hold)."""
    if s.window is None:
        t0, n_steps = 0.0, int(round(total / s.control_dt))
    else:
        steps_span = int(max(0.0, total - s.window) / s.control_dt)
        start_k = int(rng.integers(0, steps_span + 1)) if steps_span > 0 else 0
        t0 = start_k * s.control_dt
        n_steps = int(round(min(s.window, total - t0) / s.control_dt))
    if n_steps < 1:
        raise ValueError(f"the episode would have no control step: path + hold_time = {total:g} s, "
                         f"window = {s.window}, control_dt = {s.control_dt:g} s")
    if n_steps > MAX_EPISODE_STEPS:
        raise ValueError(f"the episode would have {n_steps} control steps (> {MAX_EPISODE_STEPS}): shorten "
                         f"hold_time ({s.hold_time:g} s) or the path, or raise control_dt")
    return t0, n_steps
