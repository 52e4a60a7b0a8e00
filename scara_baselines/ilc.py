"""Iterative learning control (ILC) of a repeated path: computed torque + integral with a learned reference.

Reference-update ILC (Longman 2000; Elci et al. 2002, zero-phase Q-filtered P-type): trial j runs the law of
:class:`~scara_baselines.joint_space.ComputedTorqueIntegral` on the reference q_d + r_j, q̇_d + ṙ_j, q̈_d + r̈_j
(the 1 ms grid; ṙ, r̈ central differences of r). After the trial, with e_j = q_d − y_j the joint-space error of the
trial (y the measured joint positions on the 1 ms grid):

    r_{j+1}(t) = Q[r_j + α e_j(· + λ)](t),

Q a zero-phase low-pass (a Butterworth of cut-off f_Q run forward and backward, SciPy's ``filtfilt``: |Q| = |H|²,
no phase), λ a lead of whole 1 ms steps by the loop's known delay (the error of time t + λ is what the correction
at time t caused: a causal shift in the trial domain, a look-ahead in time).

Two measurements y (``measurement=``): ``"motor"`` — the motor encoders' reading the controller runs on
(``info["q"]``; an elastic joint's deflection is invisible to it; a reading ``measurement_delay`` steps old is
aligned to the time it was taken before e is formed, else ILC would make the motor run that delay ahead), and
``"tool"`` — the link-side joint positions, as a laser tracker's tool pose converted by inverse kinematics gives
them in a cell (the simulation's stand-in: ``info["q_true"]``).

α and f_Q follow a stated rule (:func:`choose_cutoff`): α fixed, f_Q the largest cut-off of a grid for which the
monotonic-convergence criterion sup_ω |Q(jω)(1 − α e^{jωλ} T̂(jω))| ≤ margin holds per joint
(:func:`convergence`), T̂ the model of the decoupled per-joint closed loop of computed torque + integral behind the
loop delay (:func:`closed_loop`). T̂ holds no elastic mode (joints 1–2's ≈ 38/41 Hz): the grid stops well below it.

The controller keeps one correction for the arm (N = 1: the single env's inner controller; several arms all get the
same r).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scara_baselines.controller import diag4, joint_reference
from scara_baselines.datasheet import Datasheet, bandwidths
from scara_baselines.filters import butterworth, zero_phase
from scara_baselines.identified import ComputedTorqueIntegralIdentified
from scara_baselines.joint_space import ComputedTorqueIntegral, bandwidth
from scara_gym.mjcf import PHYSICS_DT
from scara_gym.params import ScaraParams
from scara_gym.task import Task

#: measurement name → the info key of the joint positions the learning error is taken from
MEASUREMENTS: dict[str, str] = {"motor": "q", "tool": "q_true"}
DEFAULT_ALPHA = 0.5  #: learning gain α [1]
DEFAULT_ORDER = 2  #: Butterworth order of Q before filtfilt (the zero-phase Q has twice its roll-off)
DEFAULT_MARGIN = 0.9  #: the bound the criterion's supremum must stay under
#: the cut-offs [Hz] the rule chooses among: 0.5–15 Hz, below half the lowest elastic mode (≈ 38 Hz) which T̂ lacks
CUTOFF_GRID = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0)


def base_omega(sheet: Datasheet | None = None, params: ScaraParams | None = None,
               dt: float = PHYSICS_DT) -> tuple[float, float, float, float]:
    """The base loop's poles ω [rad/s] per joint: the datasheet's rule (:func:`scara_baselines.datasheet.bandwidths`)
    for the nominal model ``params`` (default the bare robot); without a datasheet :func:`bandwidth` of ``dt`` on
    every joint (57.1 rad/s at 1 kHz)."""
    w = bandwidths(sheet or Datasheet(), params or ScaraParams().with_payload(0.0), bandwidth(dt))
    a, b, c, d = (float(x) for x in w)
    return a, b, c, d


def pole_gains(omega) -> dict[str, tuple]:
    """K_P = 3ω², K_D = 3ω, K_I = ω³ per joint (the (s + ω)³ loops) from ω [rad/s] (one or four)."""
    w = diag4(omega, "omega")
    if not (w > 0).all():
        raise ValueError(f"omega must be positive (> 0), got {omega!r}")
    return {"kp": tuple(3.0 * w**2), "kd": tuple(3.0 * w), "ki": tuple(w**3)}


def check_alpha(alpha: float) -> float:
    """α as a float; ValueError unless 0 < α < 2."""
    if not (isinstance(alpha, int | float) and math.isfinite(alpha) and 0.0 < alpha < 2.0):
        raise ValueError(f"alpha must lie in (0, 2), got {alpha!r}")
    return float(alpha)


def check_cutoff(cutoff, dt: float = PHYSICS_DT) -> np.ndarray:
    """The cut-off(s) f_Q [Hz] as a (4,) array; ValueError unless 0 < f_Q < the Nyquist frequency 1/(2 dt)."""
    nyquist = 0.5 / dt
    f = np.broadcast_to(np.asarray(cutoff, dtype=float), (4,)) if np.ndim(cutoff) == 0 else \
        np.asarray(cutoff, dtype=float)
    if f.shape != (4,) or not np.isfinite(f).all() or not ((f > 0) & (f < nyquist)).all():
        raise ValueError(f"cutoff must be one or four numbers in (0, {nyquist:g}) Hz (the Nyquist frequency of "
                         f"dt = {dt:g} s), got {cutoff!r}")
    return f.copy()


def q_gain(freq: np.ndarray, cutoff: float, dt: float = PHYSICS_DT, order: int = DEFAULT_ORDER) -> np.ndarray:
    """|Q| at the frequencies ``freq`` [Hz]: the squared magnitude of the digital Butterworth (zero phase)."""
    from scipy.signal import freqz

    b, a = butterworth(cutoff, dt, order)
    _, h = freqz(b, a, worN=np.asarray(freq, dtype=float), fs=1.0 / dt)
    return np.abs(h) ** 2


def closed_loop(freq: np.ndarray, kp: float, kd: float, ki: float, loop_delay: float,
                output_delay: float | None = None) -> np.ndarray:
    """T̂(j2πf): the model of one joint's closed loop from reference to measured position, at ``freq`` [Hz].

    Computed torque with an exact model leaves a double integrator q̈ = v(t − T_a); v = r̈ + K_D(ṙ − ẏ) +
    K_P(r − y) + K_I ∫(r − y), y(t) = q(t − T_o): T̂(s) = e^{−s T_out}(s³ + K_D s² + K_P s + K_I) /
    (s³ + e^{−s T_d}(K_D s² + K_P s + K_I)) with T_d = ``loop_delay`` [s] (the whole loop's) and T_out =
    ``output_delay`` [s] (reference to the measurement; None: T_d, the motor encoders').
    """
    s = 2j * np.pi * np.asarray(freq, dtype=float)
    out_delay = loop_delay if output_delay is None else output_delay
    feedback = kd * s**2 + kp * s + ki
    return np.exp(-s * out_delay) * (s**3 + feedback) / (s**3 + np.exp(-s * loop_delay) * feedback)


def convergence(alpha: float, cutoff: float, kp: float, kd: float, ki: float, loop_delay: float,
                output_delay: float | None = None, lead: int = 0, dt: float = PHYSICS_DT,
                order: int = DEFAULT_ORDER, n_freq: int = 4000) -> float:
    """sup over 0 ≤ f ≤ 1/(2 dt) of |Q(f)| · |1 − α e^{j2πf λ dt} T̂(j2πf)|, λ = ``lead`` steps: below 1 the
    correction converges monotonically (in the 2-norm, to the model T̂). Arguments of :func:`closed_loop`."""
    alpha = check_alpha(alpha)
    check_cutoff(cutoff, dt)
    freq = np.linspace(0.5 / dt / n_freq, 0.5 / dt, n_freq)
    learn = alpha * np.exp(2j * np.pi * freq * lead * dt)
    value = q_gain(freq, cutoff, dt, order) * np.abs(1.0 - learn * closed_loop(freq, kp, kd, ki, loop_delay,
                                                                                output_delay))
    return float(max(value.max(), abs(1.0 - alpha)))  # f = 0: Q = 1 and T̂ = 1 (every loop here has T̂(0) = 1)


def choose_cutoff(alpha: float, kp, kd, ki, loop_delay: float, output_delay: float | None = None, lead: int = 0,
                  dt: float = PHYSICS_DT, order: int = DEFAULT_ORDER, grid=CUTOFF_GRID,
                  margin: float = DEFAULT_MARGIN) -> tuple[float, float, float, float]:
    """The rule: per joint, the largest cut-off f_Q [Hz] of ``grid`` whose :func:`convergence` is ≤ ``margin``
    with that joint's gains (ValueError if none of the grid's does)."""
    gains = [diag4(g, n) for g, n in ((kp, "kp"), (kd, "kd"), (ki, "ki"))]
    chosen = []
    for j in range(4):
        ok = [f for f in sorted(grid) if convergence(alpha, f, gains[0][j], gains[1][j], gains[2][j], loop_delay,
                                                     output_delay, lead, dt, order) <= margin]
        if not ok:
            raise ValueError(f"no cut-off of the grid {tuple(grid)} Hz meets the criterion (≤ {margin:g}) on joint "
                             f"{j}: lower alpha or the grid")
        chosen.append(float(ok[-1]))
    return tuple(chosen)  # type: ignore[return-value]


def _fit(r: np.ndarray, n: int) -> np.ndarray:
    """r (m, 4) cut or zero-padded to n rows (a correction learned on a path of another length)."""
    return r[:n] if len(r) >= n else np.vstack([r, np.zeros((n - len(r), r.shape[1]))])


def differences(r: np.ndarray, dt: float = PHYSICS_DT) -> tuple[np.ndarray, np.ndarray]:
    """(ṙ, r̈) of rows r (n, 4) on the grid ``dt`` [s]: central differences (one-sided at the ends)."""
    rd = np.gradient(r, dt, axis=0)
    return rd, np.gradient(rd, dt, axis=0)


@dataclass
class IterativeLearning(ComputedTorqueIntegral):
    """Computed torque + integral on q_d + r (:mod:`scara_baselines.ilc`); :meth:`learn` after each trial.

    Base gains: ``kp``/``kd``/``ki`` if given, else the (s + ω)³ poles of ``omega4`` (default :func:`base_omega` of
    the ``datasheet``).
    ``cutoff`` f_Q [Hz] (one or four), ``alpha`` α, ``lead`` λ [physics steps], ``measurement`` "motor" or "tool".
    """

    name = "ilc"
    alpha: float = DEFAULT_ALPHA
    cutoff: float | tuple = 2.0  #: Hz, one or per joint
    lead: int = 0  #: physics steps
    #: age of the measurement y [physics steps]: y(t) was taken at t − measurement_delay·dt (the encoders' delay)
    measurement_delay: int = 0
    measurement: str = "tool"
    order: int = DEFAULT_ORDER
    omega4: tuple | None = None  #: rad/s per joint of the base gains; None: base_omega(datasheet)
    datasheet: Datasheet | None = None  #: the drives' datasheet of the base gains' rule (None: rigid, no delay)

    def __post_init__(self) -> None:
        #: r (n, 4) on the 1 ms grid from t = 0 [rad, rad, m, rad]; None: zero (the first trial). Not a gain: kept
        #: out of the dataclass fields (gains()); set it to carry a correction over.
        self.correction: np.ndarray | None = None
        check_alpha(self.alpha)
        check_cutoff(self.cutoff, PHYSICS_DT)
        if self.measurement not in MEASUREMENTS:
            raise ValueError(f"measurement must be one of {', '.join(map(repr, MEASUREMENTS))}, got "
                             f"{self.measurement!r}")
        for name in ("lead", "measurement_delay"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"{name} must be a whole number of physics steps >= 0, got {value!r}")
        if isinstance(self.order, bool) or not isinstance(self.order, int) or not 1 <= self.order <= 8:
            raise ValueError(f"order must be a whole number in [1, 8], got {self.order!r}")
        if self.omega4 is not None:
            pole_gains(self.omega4)  # (checks it)
        parent = getattr(super(), "__post_init__", None)  # (a base class's own checks, should it grow some)
        if parent is not None:
            parent()

    def _poles(self) -> float | np.ndarray:
        """The base gains' poles: ``omega4``, else :func:`base_omega` of the datasheet (the nominal model)."""
        return np.array(self.omega4 if self.omega4 is not None else base_omega(self.datasheet), dtype=float)

    @property
    def key(self) -> str:
        """The info key of the learning measurement ("q" or "q_true")."""
        return MEASUREMENTS[self.measurement]

    def path_reference(self, task: Task) -> np.ndarray:
        """The path's own [q_d, q̇_d, q̈_d] (n, 12) on the 1 ms grid (without r)."""
        return joint_reference(self.reference, task)

    def _reference_table(self, task: Task) -> np.ndarray:
        """The base law's table (the path's, or with the feed-forward columns of an identified base) plus r."""
        table = super()._reference_table(task)
        if self.correction is None:
            return table
        table = table.copy()  # (the path's table is shared)
        m = min(len(table), len(self.correction))
        r = self.correction[:m]
        rd, rdd = differences(r)
        table[:m, 0:4] += r
        table[:m, 4:8] += rd
        table[:m, 8:12] += rdd
        return table

    def learning_error(self, t: np.ndarray, y: np.ndarray) -> np.ndarray:
        """e = q_d − y (n, 4) on the 1 ms grid of the task, y (k, 4) returned at the times ``t`` (k,) [s] (taken
        ``measurement_delay`` steps earlier) and linearly interpolated between them; zero outside their span."""
        q_d = self.path_reference(self.task)[:, 0:4]
        grid = np.arange(len(q_d)) * PHYSICS_DT
        t = np.asarray(t, dtype=float) - self.measurement_delay * PHYSICS_DT
        y = np.asarray(y, dtype=float)
        inside = (grid >= t[0] - 1e-12) & (grid <= t[-1] + 1e-12)
        e = np.zeros_like(q_d)
        for j in range(4):
            e[inside, j] = q_d[inside, j] - np.interp(grid[inside], t, y[:, j])
        return e

    def learn(self, t: np.ndarray, y: np.ndarray) -> np.ndarray:
        """One ILC update from a trial's measurement y (k, 4) at the times ``t`` [s] (the ``measurement``'s info
        key): r ← Q(r + α e(· + λ)). Returns that trial's e (n, 4) on the 1 ms grid."""
        e = self.learning_error(t, y)
        if self.lead >= len(e):
            raise ValueError(f"lead must be shorter than the path ({len(e)} steps), got {self.lead}")
        shifted = np.vstack([e[self.lead:], np.repeat(e[-1:], self.lead, axis=0)]) if self.lead else e
        r = np.zeros_like(e) if self.correction is None else _fit(self.correction, len(e))
        self.correction = zero_phase(r + self.alpha * shifted, check_cutoff(self.cutoff), PHYSICS_DT, self.order)
        return e


@dataclass
class IterativeLearningIdentified(IterativeLearning, ComputedTorqueIntegralIdentified):
    """:class:`IterativeLearning` on :class:`~scara_baselines.identified.ComputedTorqueIntegralIdentified`: the
    identified model with its friction and flexible-joint feed-forward under the learned reference."""

    name = "ilc_identified"

    def __post_init__(self) -> None:
        if self.measurement == "motor" and self.flexible_feed_forward:
            raise ValueError("measurement='motor' on the identified base would learn to undo its flexible-joint "
                             "feed-forward (the motor tracks q_d + K⁻¹τ_s, the error is taken against q_d): use "
                             "measurement='tool', or flexible_feed_forward=False")
        super().__post_init__()

    def _poles(self) -> float | np.ndarray:
        """``omega4``, else the datasheet's rule on the identified model (as the base law's own)."""
        return np.array(self.omega4, dtype=float) if self.omega4 is not None else \
            ComputedTorqueIntegralIdentified._poles(self)
