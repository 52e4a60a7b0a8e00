"""What the robot meets and the controllers are not told: a payload picked up and put down, actuator latency and
noise, link and drive parameters off their nominal values, a push on the tool. One definition for the single env
and every arm of the vector env (numpy over N arms; the single env passes N = 1), so arm i seeded s + i is the
single env seeded s + i bit for bit.

Every disturbance is an env kwarg, off by default; off, it draws nothing and changes no number of an episode.

- ``pick_place=(i, j)``: the payload is on the tool only from point i's knot time to point j's (0-based point indices
  of the path, both stop points, i < j): the simulated payload mass is 0 before the pick, ``payload_mass`` while
  carrying, 0 after the place. ``"random"``: two interior stop points of each episode's path, drawn per episode.
  The mass changes at the 1 ms physics step whose start time is the knot time.
- ``torque_delay`` [s]: a transport delay of d = torque_delay / 1 ms physics steps on the *whole* applied torque
  (inner controller plus action, after their clipping): the torque applied during physics step k is the one
  commanded at step k − d; during the first d steps of an episode the first commanded torque (the drive is taken to
  have held it before the start, so that the delay adds no start transient).
- ``torque_noise``: Gaussian noise of std ``torque_noise`` · τ_max per joint, drawn anew at every physics step and
  added after the delay; the noisy torque is clipped to ±τ_max (what the drive can give; MuJoCo would clamp it too).
  ``info["tau"]`` is the torque applied (delayed, noisy), ``info["saturated"]`` counts the commanded torque's hits.
- ``param_randomization=r``: per episode, uniform factors in [1 − r, 1 + r] on each link's mass and inertia
  (link1, link2, quill, wrist: one factor on a body's three principal moments, which keeps them physical), each
  joint's rotor inertia (MuJoCo's ``dof_armature`` = k_r² I_m) and motor viscous friction (``dof_damping`` =
  k_r² F_m, on top of ``friction_range``); the controllers' nominal model (``env.task.params``) stays nominal.
- ``force_pulse=(t_start, duration, (fx, fy, fz))``: a force [N] in the world frame on the wrist body at its centre
  of mass (= the tool point, DH frame 4), through MuJoCo's ``xfrc_applied``, during the physics steps that start in
  [t_start, t_start + duration) of path time.

Draws, after the episode's others (:mod:`scara_gym.episode`), only for what is on: the 16 parameter factors, the
pick and place points (``"random"``), the seed of the episode's torque-noise stream. The noise stream is a
``numpy.random.Generator`` of its own (seeded from the env's ``np_random``), read in blocks of
:data:`NOISE_BLOCK` physics steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from scara_gym.bounds import bounded
from scara_gym.mjcf import PHYSICS_DT, physics_steps
from scara_gym.params import ScaraParams
from scara_gym.trajectory import Trajectory
from scara_gym.validation import positive, reals

MAX_TORQUE_DELAY = 0.05  #: s: 50 physics steps
MAX_TORQUE_NOISE = 0.5  #: std as a fraction of the effort limit
MAX_PARAM_RANDOMIZATION = 0.5  #: ± fraction: every mass and inertia stays at least half its nominal value
MAX_PULSE_FORCE = 1000.0  #: N, bound on ‖(fx, fy, fz)‖
NOISE_BLOCK = 256  #: physics steps of torque noise drawn at once per arm
#: Order of the parameter factors drawn per episode (16 uniforms).
FACTOR_NAMES: tuple[str, ...] = (
    "link1_mass", "link2_mass", "quill_mass", "wrist_mass",
    "link1_inertia", "link2_inertia", "quill_inertia", "wrist_inertia",
    "rotor_inertia_1", "rotor_inertia_2", "rotor_inertia_3", "rotor_inertia_4",
    "motor_viscous_1", "motor_viscous_2", "motor_viscous_3", "motor_viscous_4",
)  # fmt: skip
_BODIES = ("link1", "link2", "quill", "wrist")


@dataclass(frozen=True)
class ForcePulse:
    """A constant force [N] (world frame) on the tool during physics steps ``start`` ≤ n < ``stop`` (n: the step
    starting at path time n · 1 ms)."""

    start: int
    stop: int
    force: tuple[float, float, float]


@dataclass(frozen=True)
class Disturbances:
    """The validated disturbance kwargs of an env (:func:`check`); the default is every disturbance off."""

    delay_steps: int = 0  #: physics steps of transport delay on the applied torque
    torque_noise: float = 0.0  #: noise std / τ_max
    param_randomization: float = 0.0  #: ± fraction
    force_pulse: ForcePulse | None = None
    pick_place: tuple[int, int] | str | None = None  #: point indices, "random", or None (the payload always on)

    @property
    def torque_channel(self) -> bool:
        """Is there anything between the commanded and the applied torque (delay or noise)?"""
        return self.delay_steps > 0 or self.torque_noise > 0.0

    @property
    def per_physics_step(self) -> bool:
        """Must the env act at every physics step (not only once per control period)?"""
        return self.torque_channel or self.force_pulse is not None or self.pick_place is not None


# ---- validation ----

def check(torque_delay: object = 0.0, torque_noise: object = 0.0, param_randomization: object = 0.0,
          force_pulse: object = None, pick_place: object = None, trajectory: Trajectory | None = None
          ) -> Disturbances:
    """The disturbance kwargs validated (``ValueError`` naming the argument and its bound), for an env whose fixed
    path is ``trajectory`` (None: a random path per episode)."""
    delay = positive(torque_delay, "torque_delay", allow_zero=True)
    if delay > MAX_TORQUE_DELAY:
        raise ValueError(f"torque_delay must be at most {MAX_TORQUE_DELAY:g} s, got {delay:g} s")
    noise = positive(torque_noise, "torque_noise", allow_zero=True)
    if noise > MAX_TORQUE_NOISE:
        raise ValueError(f"torque_noise must be at most {MAX_TORQUE_NOISE:g} (a fraction of the effort limit), "
                         f"got {noise:g}")
    spread = positive(param_randomization, "param_randomization", allow_zero=True)
    if spread > MAX_PARAM_RANDOMIZATION:
        raise ValueError(f"param_randomization must be at most {MAX_PARAM_RANDOMIZATION:g} (±50 %), got {spread:g}")
    return Disturbances(physics_steps(delay, "torque_delay", allow_zero=True), noise, spread, _pulse(force_pulse),
                        _pick_place(pick_place, trajectory))


def _pulse(value: Any) -> ForcePulse | None:
    """``(t_start [s], duration [s], (fx, fy, fz) [N])`` checked."""
    if value is None:
        return None
    form = "force_pulse must be None or (t_start [s], duration [s], (fx, fy, fz) [N])"
    if isinstance(value, str | bytes) or not hasattr(value, "__len__") or len(value) != 3:
        raise ValueError(f"{form}, got {value!r}")
    t_start = bounded(value[0], "force_pulse t_start")
    duration = bounded(value[1], "force_pulse duration")
    force = reals(value[2], "force_pulse force")
    if force.shape != (3,) or not np.isfinite(force).all():
        raise ValueError(f"{form}: the force must be 3 finite numbers, got {value[2]!r}")
    norm = float(np.linalg.norm(force))
    if norm > MAX_PULSE_FORCE:
        raise ValueError(f"force_pulse force must have ‖F‖ <= {MAX_PULSE_FORCE:g} N, got {norm:g} N")
    start = physics_steps(t_start, "force_pulse t_start", allow_zero=True)
    return ForcePulse(start, start + physics_steps(duration, "force_pulse duration"), tuple(force.tolist()))


def _pick_place(value: Any, trajectory: Trajectory | None) -> tuple[int, int] | str | None:
    """None, ``"random"`` or two point indices (checked against ``trajectory`` when the path is fixed)."""
    if value is None or (isinstance(value, str) and value == "random"):
        return value
    form = "pick_place must be None, 'random' or (pick point, place point): two 0-based point indices"
    if isinstance(value, str | bytes) or not hasattr(value, "__len__") or len(value) != 2:
        raise ValueError(f"{form}, got {value!r}")
    points = []
    for v in value:
        if isinstance(v, bool | np.bool_) or not isinstance(v, int | np.integer):
            raise ValueError(f"{form}, got {value!r}")
        points.append(int(v))
    pick, place = points
    if not 0 <= pick < place:
        raise ValueError(f"pick_place must have 0 <= pick < place, got {value!r}")
    if trajectory is None:
        raise ValueError("pick_place as point indices needs a fixed trajectory; with trajectory='random' use "
                         "pick_place='random'")
    check_points((pick, place), trajectory)
    return pick, place


def check_points(points: tuple[int, int], trajectory: Trajectory) -> None:
    """``ValueError`` unless both points are stop points of ``trajectory`` (the arm is at rest there)."""
    stops = trajectory.stop_indices
    for p in points:
        if p not in stops:
            raise ValueError(f"pick_place: point {p} is not a stop point of the path (it has {len(stops)} points "
                             f"at rest: {stops}); the payload is picked and placed where the arm stops")


# ---- per episode ----

@dataclass(frozen=True)
class Draw:
    """An episode's disturbances, drawn by :func:`draw`."""

    robot: ScaraParams | None  #: the simulated robot with randomised parameters (None: the nominal one)
    carry: tuple[int, int] | None  #: physics steps [pick, place) of path time when the payload is on the tool
    noise_seed: int | None  #: seed of the episode's torque-noise stream


def draw(d: Disturbances, rng: np.random.Generator, trajectory: Trajectory, params: ScaraParams) -> Draw:
    """An episode's disturbances from ``rng``, in the order of :data:`FACTOR_NAMES`, the pick/place points, the
    noise seed; nothing is drawn for what is off."""
    robot = None
    if d.param_randomization > 0.0:
        robot = randomized(params, rng.uniform(1.0 - d.param_randomization, 1.0 + d.param_randomization,
                                               len(FACTOR_NAMES)))
    carry = None
    if d.pick_place is not None:
        points = _random_points(rng, trajectory) if d.pick_place == "random" else cast(tuple[int, int], d.pick_place)
        carry = (knot_step(trajectory, points[0]), knot_step(trajectory, points[1]))
    seed = int(rng.integers(0, 2**63)) if d.torque_noise > 0.0 else None
    return Draw(robot, carry, seed)


def _random_points(rng: np.random.Generator, trajectory: Trajectory) -> tuple[int, int]:
    """Two stop points (pick < place) drawn uniformly without replacement among the path's interior stop points
    (all its stop points if it has fewer than two inside)."""
    stops = trajectory.stop_indices
    inner = stops[1:-1]
    pool = inner if len(inner) >= 2 else stops
    pick, place = sorted(int(i) for i in rng.choice(pool, size=2, replace=False))
    return pick, place


def knot_step(trajectory: Trajectory, point: int) -> int:
    """The physics step that starts at point ``point``'s knot time."""
    return int(round(float(trajectory.knot_times[point]) / PHYSICS_DT))


def randomized(params: ScaraParams, factors: np.ndarray) -> ScaraParams:
    """``params`` with its link masses, link inertias, rotor inertias and motor viscous frictions scaled by
    ``factors`` (in :data:`FACTOR_NAMES` order)."""
    f = [float(v) for v in factors]
    changes: dict[str, object] = {}
    for i, body in enumerate(_BODIES):
        changes[f"{body}_mass"] = getattr(params, f"{body}_mass") * f[i]
        changes[f"{body}_inertia"] = tuple(v * f[4 + i] for v in getattr(params, f"{body}_inertia"))
    changes["rotor_inertias"] = tuple(v * f[8 + j] for j, v in enumerate(params.rotor_inertias))
    changes["motor_viscous"] = tuple(v * f[12 + j] for j, v in enumerate(params.motor_viscous))
    return params.replace(**changes)


def active(start, stop, n):
    """start ≤ n < stop — ints or (N,) arrays: is physics step n in a window (the pulse, the carrying)?"""
    return (start <= n) & (n < stop)


# ---- the torque channel: commanded → applied torque ----

class TorqueChannel:
    """The torque channel of N arms between the commanded and the applied torque: a FIFO of ``delay`` physics steps,
    then Gaussian noise of std ``noise_std`` (4,) [N m, N m, N, N m], clipped to ±``effort``.

    Each arm counts the physics steps it has driven since its reset; its noise stream is read in blocks of
    :data:`NOISE_BLOCK` rows, a new block at every multiple of it. While every arm was reset and stepped together
    (the single env always; the vector env until an arm resets alone or stands still) one count serves all of
    them and the arms are driven with whole-array operations — the same arithmetic as arm by arm."""

    def __init__(self, n_arms: int, delay: int, noise_std: np.ndarray | None, effort: np.ndarray) -> None:
        self.n_arms, self.delay, self.noise_std = n_arms, delay, noise_std
        self.effort = np.asarray(effort, dtype=float)
        self._fifo = np.zeros((delay + 1, n_arms, 4))
        self._count = np.zeros(n_arms, dtype=np.int64)  #: physics steps each arm has driven since its reset
        self._together: int | None = 0  #: the one count of every arm while they go together, else None
        self._rngs: list[np.random.Generator | None] = [None] * n_arms
        self._noise = np.zeros((n_arms, NOISE_BLOCK, 4)) if noise_std is not None else None

    def reset(self, ids: np.ndarray, seeds: list[int | None]) -> None:
        """Arms ``ids`` start an episode: an empty FIFO, a noise stream from each seed."""
        if len(ids) == self.n_arms:
            self._together = 0
        else:
            self._apart()
        self._count[ids] = 0
        for i, seed in zip(ids.tolist(), seeds, strict=True):
            self._rngs[i] = None if seed is None else np.random.Generator(np.random.PCG64(seed))

    def __call__(self, command: np.ndarray, ids: np.ndarray | None = None) -> np.ndarray:
        """The torques (N, 4) applied in this physics step: arms ``ids`` (None: all) through the channel, the others
        ``command`` (N, 4)."""
        if ids is None and self._together is not None:
            return self._all(command, self._together)
        self._apart()
        ids = np.arange(self.n_arms) if ids is None else ids
        count = self._count[ids]
        tau = command[ids]
        if self.delay > 0:
            first = ids[count == 0]
            if len(first):
                self._fifo[:, first] = command[first]
            slots = len(self._fifo)
            self._fifo[count % slots, ids] = tau
            tau = self._fifo[(count + 1) % slots, ids]
        if self._noise is not None:
            rows = count % NOISE_BLOCK
            self._refill(ids[rows == 0])
            tau = self._noisy(tau, self._noise[ids, rows])
        self._count[ids] = count + 1
        out = command.copy()
        out[ids] = tau
        return out

    def _all(self, command: np.ndarray, count: int) -> np.ndarray:
        """Every arm at the same ``count``: :meth:`__call__` on whole arrays."""
        tau = command
        if self.delay > 0:
            if count == 0:
                self._fifo[:] = command
            slots = len(self._fifo)
            self._fifo[count % slots] = command
            tau = self._fifo[(count + 1) % slots].copy()
        if self._noise is not None:
            row = count % NOISE_BLOCK
            if row == 0:
                self._refill(np.arange(self.n_arms))
            tau = self._noisy(tau, self._noise[:, row])
        self._together = count + 1
        return tau

    def _noisy(self, tau: np.ndarray, z: np.ndarray) -> np.ndarray:
        """clip(τ + σ·z, ±τ_max): the one formula of the noise."""
        return np.minimum(np.maximum(tau + self.noise_std * z, -self.effort), self.effort)

    def _refill(self, ids: np.ndarray) -> None:
        """The next :data:`NOISE_BLOCK` standard normal rows (4,) of arms ``ids``' streams."""
        assert self._noise is not None, "refilled only with torque noise on"
        for i in ids.tolist():
            self._noise[i] = self._rngs[i].standard_normal((NOISE_BLOCK, 4))

    def _apart(self) -> None:
        """The arms no longer go together: each keeps its own count from now on."""
        if self._together is not None:
            self._count[:] = self._together
            self._together = None


def noise_std(d: Disturbances, params: ScaraParams) -> np.ndarray | None:
    """The torque noise's std per joint [N m, N m, N, N m] (None: no noise)."""
    return d.torque_noise * params.effort if d.torque_noise > 0.0 else None
