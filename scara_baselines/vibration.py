"""The vibration guard of the datasheet-tuned joint loops: a servo drive's oscillation detection, which lowers the
velocity gain of a joint that rings.

On an elastic joint fed back from its motor encoder, the datasheet's rule (:mod:`scara_baselines.datasheet`) puts the
velocity loop's crossover just above the transmission's mode on the catalogue's robot. A drive softer or slower than
its catalogue (worn joints, a longer delay than the datasheet's) moves the mode or the phase under the crossover: the
motor's velocity error rings at 40–60 Hz and grows to the torque limits within a second. The guard measures that ring
as a drive's oscillation detection does:

- the motor velocity error q̃̇_j of each elastic joint, band-passed to :data:`BAND_HZ` (2nd-order Butterworth: the
  modes and the delay-limited crossover, above the path's content);
- its mean square E_j over :data:`TIME_CONSTANT` (an exponential average);
- expressed as the torque it drives through the velocity gain, a share of the effort limit:
  level_j = √E_j · K_D,j b̂_jj,max / τ_max,j.

When a joint's level exceeds :data:`THRESHOLD`, the gains of every elastic joint step down by :data:`SHRINK`, at
most once per :data:`HOLDOFF`: first K_D alone, down to :data:`FLOOR` × the rule's (the velocity loop, where the
ring is; K_P and K_I keep the path's stiffness); if the joint still rings, the bandwidth ω of the whole (s + ω)³
placement, down to :data:`OMEGA_FLOOR` × the rule's (K_D ∝ ω, K_P ∝ ω², K_I ∝ ω³).

A ring that grows by itself is told from one the path drives by its growth: where a joint's mean square over
:data:`FAST_TIME_CONSTANT` is over :data:`GROWTH` × its mean square over :data:`TIME_CONSTANT`, at a level (the
same torque share, from the fast mean square) over :data:`GROWTH_LEVEL`, the ring's amplitude grows
e-fold in 20 ms or less (for A e^{σt} the mean ratio is (1 + 2σ·50 ms)/(1 + 2σ·5 ms), 5 at σ = 80 /s; the ripple
of a 40–60 Hz ring's square reaches 5 from σ ≈ 50 /s). That is a velocity loop without phase margin (a loop delay
beyond the datasheet's), which reaches the torque limits within 20 ms, before the slow level sees it, and does not
come back from them. K_D then goes straight to :data:`FLOOR` × the rule's (ω kept), counted as a step; a further
ring or growth steps ω as above. The thresholds were measured at a 1 ms call period.

A ring near the torque limits is the third case: a joint's command, a share of its effort limit, grown by the
ring's present rate over :data:`HEADROOM_HORIZON`, |u_j|/τ_max,j · e^{σ̂ T}, over :data:`HEADROOM` while its slow
level is over :data:`HEADROOM_LEVEL`. σ̂ is the growth the two mean squares' ratio R implies for A e^{σt},
σ̂ = (R − 1)/(2(τ_s − R τ_f)) (none below R = 1, unbounded from R = τ_s/τ_f; the ripple of a steady 50 Hz ring's
square alone projects by up to 1.04, so such a ring steps from a command of ≈ 0.87). It counts as a ring (K_D × ½,
then ω): the ring's torque peaks on top of the path's take the joint to its limit before the slow level reaches
:data:`THRESHOLD` (a worn joint ringing at 0.3 under a path torque of 0.6, a wider draw's ring growing 40 % a
half-period). It reads the command of the law's previous call (:meth:`Guard.record`), the base's own: a residual
added after the law is not in it.

A limit of the growth test: it cannot tell a ring that grows from one that starts at once. The first calls of a burst
out of a quiet background also have a ratio of up to 10 (the two averages' factors), so an impact or a step of the
velocity error whose fast level exceeds :data:`GROWTH_LEVEL` lowers K_D for the episode: the env's largest
``force_pulse`` (1000 N for 5 ms) on a random industrial path does, and costs that run 1.45 → 5.1 mm; 600 N does not.
Holding the test for a few ms would tell them apart, and was measured to lose wider-draw runs
(docs/measurements/vibration_guard.md). The constants are compiled into the kernel.

The loop with K_D scaled by c stays Hurwitz at every ω while c > 1/9 (s³ + c·3ω s² + 3ω² s + ω³). The lowered
gains hold to the end of the episode, as a drive's second gain set does until it is reset. The numbers are
decisions, measured (docs/measurements/vibration_guard.md): the level stays below 0.34 in every industrial and
surviving worn run of the benchmark's random paths and reaches 4 in the worn runs that leave the path; K_D alone
keeps every worn run on the path; on the wider draws with twice the datasheet's loop delay, only a K_D lowered
before the torque limits keeps the run, and K_D at 0.2 with ω kept keeps a residual policy on a base that would
otherwise lose its stiffness to ω's steps.
"""

from __future__ import annotations

import numpy as np

from scara_gym.compiled import jit

BAND_HZ = (25.0, 150.0)  #: [Hz] pass band of the velocity error's filter
TIME_CONSTANT = 0.05  #: [s] of the mean square's exponential average
THRESHOLD = 0.5  #: the level (torque share of the effort limit) above which the gains step down
SHRINK = 0.5  #: the factor of each step: on K_D first, then on ω
FLOOR = 0.2  #: the lowest factor of K_D's own
OMEGA_FLOOR = 0.3  #: the lowest factor of ω
HOLDOFF = 0.01  #: [s] between two steps down
FAST_TIME_CONSTANT = 0.005  #: [s] of the fast mean square that tells a growing ring
GROWTH = 5.0  #: fast over slow mean square above which a ring grows (σ ≥ 80 /s on the mean, ≈ 50 /s at peaks)
GROWTH_LEVEL = 0.15  #: the fast level (torque share) from which a growth counts
HEADROOM = 0.9  #: the torque share a ringing joint's command may be projected to reach before the gains step
HEADROOM_HORIZON = HOLDOFF  #: [s] how far the ring's growth is projected: one hold-off, the next step's earliest
HEADROOM_LEVEL = 0.1  #: the slow level from which a joint counts as ringing for the headroom test


def band_sections(dt: float) -> np.ndarray:
    """Second-order sections (2, 6) of the :data:`BAND_HZ` band-pass at the sampling period ``dt`` [s] (scipy's
    ``butter(2, BAND_HZ, "bandpass", output="sos")``). ValueError if the period's Nyquist frequency is not above
    the band."""
    from scipy import signal

    if not 0.5 / dt > BAND_HZ[1]:
        raise ValueError(f"the vibration guard needs a call period dt below {0.5 / BAND_HZ[1]:g} s (its band reaches "
                         f"{BAND_HZ[1]:g} Hz), got dt = {dt:g} s; pass vibration_guard=False")
    return np.ascontiguousarray(signal.butter(2, BAND_HZ, "bandpass", fs=1.0 / dt, output="sos"))


class Guard:
    """The guard's state for N arms on the ``joints`` it watches: filter memory, mean square, the factors on K_D and
    on ω, hold-off. ``gain`` (len(joints),): b̂_jj,max / τ_max,j, the torque share per unit K_D q̃̇ [s/rad]."""

    def __init__(self, n: int, joints: tuple[int, ...], gain: np.ndarray, dt: float) -> None:
        self.joints = np.asarray(joints, dtype=np.int64)
        self.gain = np.array(gain, dtype=float)  # (its own: the caller's array is not aliased)
        self.sections = band_sections(dt)
        self.alpha, self.holdoff = dt / TIME_CONSTANT, int(round(HOLDOFF / dt))
        self.fast_alpha = dt / FAST_TIME_CONSTANT
        m = len(self.joints)
        self.memory = np.zeros((n, m, len(self.sections), 2))
        self.mean_square, self.fast_mean_square = np.zeros((n, m)), np.zeros((n, m))
        self.velocity_scale, self.bandwidth_scale = np.ones(n), np.ones(n)  #: K_D's own factor, ω's
        self.hold = np.zeros(n, dtype=np.int64)
        self.torque_share = np.zeros((n, m))  #: |u_j|/τ_max,j of the law's last call (:meth:`record`)

    def __setstate__(self, state: dict) -> None:
        """A guard pickled before the fast mean square and the headroom test: theirs at rest."""
        n, m = state["mean_square"].shape
        state.setdefault("fast_alpha", state["alpha"] * TIME_CONSTANT / FAST_TIME_CONSTANT)
        state.setdefault("fast_mean_square", np.zeros((n, m)))
        state.setdefault("torque_share", np.zeros((n, m)))
        self.__dict__.update(state)

    def reset(self, arms: np.ndarray) -> None:
        """The arms' filters and averages at rest and their factors back to 1 (the gains are the law's to reset)."""
        self.memory[arms], self.mean_square[arms], self.fast_mean_square[arms], self.hold[arms] = 0.0, 0.0, 0.0, 0
        self.velocity_scale[arms], self.bandwidth_scale[arms] = 1.0, 1.0
        self.torque_share[arms] = 0.0

    def record(self, tau: np.ndarray, effort: np.ndarray) -> None:
        """The law's torques ``tau`` (N, 4) [N·m or N] of this call on the effort limits ``effort`` (4,): what the
        next call's headroom test reads."""
        _record(tau, effort, self.joints, self.torque_share)

    def update(self, ref: np.ndarray, qd: np.ndarray, velocity: int, gains: np.ndarray, rows: np.ndarray) -> None:
        """Advance by one call with q̃̇ = ``ref[:, velocity:velocity + 4]`` − q̇ (N, 4); where a joint rings, lower the
        rows (3, N, 4) of K_P, K_D, K_I from the rule's ``gains`` (3, 4)."""
        _guard(ref, qd, velocity, self.joints, self.sections, self.memory, self.mean_square, self.fast_mean_square,
               self.velocity_scale, self.bandwidth_scale, self.hold, self.gain, gains, self.alpha, self.fast_alpha,
               self.holdoff, rows, self.torque_share)


@jit
def _record(tau, effort, joints, torque_share):
    for i in range(torque_share.shape[0]):  # (one compiled call a law call, the guard's 1 kHz rate)
        for m in range(joints.shape[0]):
            torque_share[i, m] = abs(tau[i, joints[m]]) / effort[joints[m]]


@jit
def projected_share(share: float, fast_mean_square: float, mean_square: float) -> float:
    """|u|/τ_max grown over :data:`HEADROOM_HORIZON` at the rate σ̂ the mean squares' ratio R implies for A e^{σt}:
    (1 + 2σ τ_s)/(1 + 2σ τ_f) = R, none below R = 1, unbounded (inf) from R = τ_s/τ_f; 0 for a share of 0."""
    if not fast_mean_square > mean_square or share == 0.0:
        return share
    if not mean_square > 0.0:
        return np.inf
    ratio = fast_mean_square / mean_square
    span = TIME_CONSTANT - ratio * FAST_TIME_CONSTANT
    if span <= 0.0:
        return np.inf
    return share * np.exp(min(50.0, HEADROOM_HORIZON * (ratio - 1.0) / (2.0 * span)))


@jit
def _guard(ref, qd, velocity, joints, sos, memory, mean_square, fast_mean_square, velocity_scale, bandwidth_scale,
           hold, gain, gains, alpha, fast_alpha, holdoff, rows, torque_share):
    for i in range(qd.shape[0]):
        ring, growing = False, False
        for m in range(joints.shape[0]):
            x = ref[i, velocity + joints[m]] - qd[i, joints[m]]
            if not np.isfinite(x):  # (a filter fed NaN would stay NaN: the joint would be unwatched for good)
                continue
            for s in range(sos.shape[0]):  # direct form II transposed, as scipy's sosfilt (a0 = 1)
                y = sos[s, 0] * x + memory[i, m, s, 0]
                memory[i, m, s, 0] = sos[s, 1] * x - sos[s, 4] * y + memory[i, m, s, 1]
                memory[i, m, s, 1] = sos[s, 2] * x - sos[s, 5] * y
                x = y
            mean_square[i, m] += alpha * (x * x - mean_square[i, m])
            fast_mean_square[i, m] += fast_alpha * (x * x - fast_mean_square[i, m])
            share = rows[1, i, joints[m]] * gain[m]
            level = np.sqrt(mean_square[i, m]) * share
            ring = ring or level > THRESHOLD or (level > HEADROOM_LEVEL and projected_share(
                torque_share[i, m], fast_mean_square[i, m], mean_square[i, m]) > HEADROOM)
            growing = growing or (fast_mean_square[i, m] > GROWTH * mean_square[i, m]
                                  and np.sqrt(fast_mean_square[i, m]) * share > GROWTH_LEVEL)
        if hold[i] > 0:
            hold[i] -= 1
            continue
        if growing and velocity_scale[i] > FLOOR:
            velocity_scale[i] = FLOOR
        elif ring and velocity_scale[i] > FLOOR:  # (a growth above the floor took the branch before)
            velocity_scale[i] = max(FLOOR, velocity_scale[i] * SHRINK)
        elif (ring or growing) and bandwidth_scale[i] > OMEGA_FLOOR:
            bandwidth_scale[i] = max(OMEGA_FLOOR, bandwidth_scale[i] * SHRINK)
        else:
            continue
        hold[i] = holdoff
        c = bandwidth_scale[i]
        for m in range(joints.shape[0]):
            j = joints[m]
            rows[0, i, j], rows[1, i, j], rows[2, i, j] = (gains[0, j] * c * c, gains[1, j] * velocity_scale[i] * c,
                                                           gains[2, j] * c * c * c)
