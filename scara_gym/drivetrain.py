"""The drive trains of a plant's N arms (a :class:`~scara_gym.drive.Drive` other than the ideal one): what they do
at every physics step, and what their encoders measure.

Before a step (:func:`before_rows`): each motor dof's friction level F(q̇_m) (Stribeck, :func:`drive.stribeck_of`)
into ``dof_frictionloss``, the cogging torque A sin(N_p k_r q_m) into ``qfrc_applied``. After it
(:func:`after_rows`): the link-side state (motor + flex angle of an elastic joint), the encoders' reading of the
motor side (quantised, :func:`drive.quantise_of`; the velocity exact or the filtered backward difference), and the
observation delay: the state a controller is given at step k is the reading of step k − d. Per episode
(:meth:`DriveTrain.reset`): the drawn drive's per-arm model fields (the gain 1 + ε, the stiffness, the damping, the
lag) and its friction and encoder numbers; the delay line filled with the first reading (held, as a real drive's
first sample).

The kernels take the plant's (N, …) views of MuJoCo's arrays as arguments; this class holds numbers only, so it
pickles as it is.
"""

from __future__ import annotations

import numpy as np

from scara_gym import drive as drives
from scara_gym.compiled import jit
from scara_gym.drive import DrawnDrive, Drive, DriveRange, cogging_of, filtered_velocity_of, quantise_of, stribeck_of
from scara_gym.mjcf import PHYSICS_DT, DriveLayout
from scara_gym.params import ScaraParams

#: columns of :attr:`DriveTrain.numbers` (N, _COLUMNS, 4): F_c, F_s, v_s, A, N_p k_r, Δ
COULOMB, STATIC, STRIBECK, COGGING, WAVENUMBER, QUANTUM = range(6)
_COLUMNS = 6


@jit
def before_rows(qpos, qvel, motor_qpos, motor_dof, numbers, arms, frictionloss, qfrc) -> None:
    """The friction levels and the cogging torques of the ``arms`` (N,) before their step, into the motor dofs of
    ``frictionloss`` and ``qfrc`` (N, nv)."""
    for n in range(qpos.shape[0]):
        if not arms[n]:
            continue
        k = numbers[n]
        for j in range(4):
            dof = motor_dof[j]
            frictionloss[n, dof] = stribeck_of(qvel[n, dof], k[COULOMB, j], k[STATIC, j], k[STRIBECK, j])
            qfrc[n, dof] = cogging_of(qpos[n, motor_qpos[j]], k[COGGING, j], k[WAVENUMBER, j])


@jit
def after_rows(qpos, qvel, motor_qpos, motor_dof, elastic, flex_qpos, flex_dof, numbers, alpha, delay, arms, start,
               q_true, qd_true, previous, velocity, line, count, seen) -> None:
    """After the step of the ``arms`` (N,), or at their reset (``start``): the link-side state into ``q_true``,
    ``qd_true`` (N, 4); the encoders' reading (q̂ (4), v̂ (4)) into the delay ``line`` (N, D + 1, 8) at slot
    ``count`` mod (D + 1), ``count`` (N,) advanced; the reading of ``delay`` (N,) steps before into ``seen``
    (N, 8). The velocity is exact where ``alpha`` (N,) is 1, else v̂ ← v̂ + α((q̂ − q̂_prev)/dt − v̂); at a start,
    v̂ = the exact motor velocity and every slot of the line holds the first reading."""
    slots = line.shape[1]
    for n in range(qpos.shape[0]):
        if not arms[n]:
            continue
        for j in range(4):
            q_true[n, j], qd_true[n, j] = qpos[n, motor_qpos[j]], qvel[n, motor_dof[j]]
        for e in range(elastic.shape[0]):
            q_true[n, elastic[e]] += qpos[n, flex_qpos[e]]
            qd_true[n, elastic[e]] += qvel[n, flex_dof[e]]
        slot = 0 if start else count[n] % slots
        for j in range(4):
            q_hat = quantise_of(qpos[n, motor_qpos[j]], numbers[n, QUANTUM, j])
            exact = qvel[n, motor_dof[j]]
            if start or alpha[n] == 1.0:
                velocity[n, j] = exact
            else:
                velocity[n, j] = filtered_velocity_of(velocity[n, j], q_hat, previous[n, j], alpha[n], PHYSICS_DT)
            previous[n, j] = q_hat
            line[n, slot, j], line[n, slot, 4 + j] = q_hat, velocity[n, j]
        if start:
            for s in range(1, slots):
                for c in range(8):
                    line[n, s, c] = line[n, 0, c]
            count[n] = 1
        else:
            count[n] += 1
        read = (count[n] - 1 - delay[n]) % slots
        for c in range(8):
            seen[n, c] = line[n, read, c]


class DriveTrain:
    """The drive state of N arms of one drive structure (see the module docstring)."""

    def __init__(self, drive: Drive | DriveRange, layout: DriveLayout, params: ScaraParams, n: int) -> None:
        structure = drive.low if isinstance(drive, DriveRange) else drive
        self.drive, self.layout, self.params, self.n = drive, layout, params, n
        self.action_delay = structure.action_delay  #: [physics steps], the same for every arm
        longest = max(drive.low.observation_delay, drive.high.observation_delay) if isinstance(drive, DriveRange) \
            else drive.observation_delay
        self.numbers = np.zeros((n, _COLUMNS, 4))
        self.numbers[:, STRIBECK] = 1.0  # (read only where F_s > F_c)
        self.alpha = np.ones(n)
        self.delay = np.zeros(n, dtype=np.int64)
        self.line = np.zeros((n, longest + 1, 8))
        self.count = np.zeros(n, dtype=np.int64)
        self.previous, self.velocity = np.zeros((n, 4)), np.zeros((n, 4))
        self.q_true, self.qd_true = np.zeros((n, 4)), np.zeros((n, 4))
        self.seen = np.zeros((n, 8))  #: what each arm's controller is given: (q̂, v̂) of ``delay`` steps before
        self.viscous = np.ones((n, 4))  #: each arm's factor on k_r²F_m this episode
        self.drawn: list[DrawnDrive | None] = [None] * n  #: each arm's drive this episode

    def reset(self, i: int, drawn: DrawnDrive, fields: dict[str, np.ndarray]) -> None:
        """Arm i's numbers and model ``fields`` (per-arm views: ``actuator_gainprm``, ``actuator_dynprm``,
        ``jnt_stiffness``, ``jnt_stiffnesspoly``, ``dof_damping``) for the episode's ``drawn`` drive."""
        d, p, lay = drawn.drive, self.params, self.layout
        k = self.numbers[i]
        k[COULOMB], k[STATIC] = drawn.coulomb, drawn.static
        k[STRIBECK] = d.stribeck_velocity
        k[COGGING] = d.cogging
        k[WAVENUMBER] = np.array(d.cogging_periods) * np.array(p.gear_ratios)
        k[QUANTUM] = drives.encoder_quantum(d, p)
        self.alpha[i] = drives.filter_coefficient(d.velocity_filter_hz)
        self.delay[i] = d.observation_delay
        self.viscous[i] = np.array(d.viscous_scale) * drawn.friction_factor
        fields["actuator_gainprm"][i, :, 0] = drawn.gain
        lagged = np.array(d.current_lag) > 0.0
        fields["actuator_dynprm"][i, lagged, 0] = np.array(d.current_lag)[lagged]
        damping = drives.elastic_damping(d, p)
        for e, joint in enumerate(lay.elastic.tolist()):
            jnt = lay.flex_joint[e]
            fields["jnt_stiffness"][i, jnt] = d.stiffness[joint]
            fields["jnt_stiffnesspoly"][i, jnt] = (0.0, d.hardening[joint])
            fields["dof_damping"][i, lay.flex_dof[e]] = damping[joint]
        self.drawn[i] = drawn

    def start(self, ids: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """The arms ``ids`` begin their episodes at the state in ``qpos``, ``qvel`` (N, nq), (N, nv)."""
        arms = np.zeros(self.n, dtype=bool)
        arms[ids] = True
        self._after(qpos, qvel, arms, True)

    def before(self, qpos: np.ndarray, qvel: np.ndarray, arms: np.ndarray, frictionloss: np.ndarray,
               qfrc: np.ndarray) -> None:
        """:func:`before_rows` for the ``arms`` (N,) about to step."""
        lay = self.layout
        before_rows(qpos, qvel, lay.motor_qpos, lay.motor_dof, self.numbers, arms, frictionloss, qfrc)

    def after(self, qpos: np.ndarray, qvel: np.ndarray, arms: np.ndarray) -> None:
        """:func:`after_rows` for the ``arms`` (N,) that stepped."""
        self._after(qpos, qvel, arms, False)

    def _after(self, qpos: np.ndarray, qvel: np.ndarray, arms: np.ndarray, start: bool) -> None:
        lay = self.layout
        after_rows(qpos, qvel, lay.motor_qpos, lay.motor_dof, lay.elastic, lay.flex_qpos, lay.flex_dof, self.numbers,
                   self.alpha, self.delay, arms, start, self.q_true, self.qd_true, self.previous, self.velocity,
                   self.line, self.count, self.seen)

