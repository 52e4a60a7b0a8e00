"""The plant: N arms of one MuJoCo model, what the robot is and meets, apart from the task (dm_control's Physics).

One class for the single env (N = 1) and the vector env (N arms): the state views ((N, …) arrays bound once), each
arm's model fields (its payload, friction factor and randomised robot), the per-step disturbances between the
commanded and the applied torque (:mod:`scara_gym.disturbances`: the drive's delay and noise, the force pulse,
the payload's pick and place), divergence, and pickling. N = 1 steps one ``MjData`` with ``mj_step``; N > 1 steps
``mujoco.batch.Batch`` (state rows that persist between calls, per-simulation model fields, its own threads): the
same MuJoCo step, the same bits arm for arm (tests/test_vector_env.py).

A torque law run at every physics step (an inner controller) is called by :meth:`Plant.run_law` with the arms'
times (N,) and states (N, 4); :mod:`scara_gym.actuation` adds the residual and clips.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import mujoco
import mujoco.batch
import numpy as np

from scara_gym import actuation, disturbances, mjcf, native_step
from scara_gym.actuation import saturate_rows
from scara_gym.compiled import jit
from scara_gym.drive import Drive, DriveRange
from scara_gym.drivetrain import DriveTrain
from scara_gym.episode import Episode
from scara_gym.mjcf import PHYSICS_DT
from scara_gym.native_step import mj_step
from scara_gym.params import ScaraParams
from scara_gym.tracking import NONFINITE_TORQUE

#: MuJoCo's warnings that mean it reset or zeroed something of the simulation: the episode has diverged.
DIVERGENCE_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                       mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADCTRL)
_DIVERGENCE = slice(int(DIVERGENCE_WARNINGS[0]), int(DIVERGENCE_WARNINGS[-1]) + 1)
assert list(range(64))[_DIVERGENCE] == [int(w) for w in DIVERGENCE_WARNINGS]  # one contiguous run of MjData.warning
#: The live views of the MuJoCo state, bound again after unpickling.
_VIEWS = ("data", "batch", "qpos", "qvel", "ctrl", "time", "body_mass", "body_inertia", "damping", "armature", "xfrc",
          "warning_counts", "_scratch", "native", "fields", "q_true", "qd_true", "q_law", "qd_law", "seen")
#: the per-arm model fields a drive writes at each reset (and pickling keeps), and the data fields it writes at
#: every step
_DRIVE_FIELDS = ("actuator_gainprm", "actuator_dynprm", "jnt_stiffness", "jnt_stiffnesspoly", "dof_frictionloss")

Law = Callable[[np.ndarray, np.ndarray, np.ndarray], object]  #: τ(t (N,), q (N, 4), q̇ (N, 4))


class Plant:
    """N SCARA arms of ``params``'s model with the disturbances ``disturbances`` (see the module docstring)."""

    # MuJoCo's objects (untyped bindings), bound by _bind: None at N = 1
    batch: Any  #: mujoco.batch.Batch
    time: Any  #: the arms' times (N,)
    warning_counts: Any  #: N = 1: a view of MjData's counts of :data:`DIVERGENCE_WARNINGS` (None at N > 1)
    native: tuple[int, int, int] | None
    fields: dict[str, np.ndarray]  #: the per-arm fields a drive writes (empty for ideal drives)

    def __init__(self, params: ScaraParams, d: disturbances.Disturbances, n: int, nthread: int = 1,
                 drive: Drive | DriveRange | None = None) -> None:
        self.params, self.disturbances, self.n, self.nthread = params, d, int(n), int(nthread)
        if isinstance(drive, Drive) and drive.is_ideal:
            drive = None  # today's robot: nothing of the drive code runs
        # a range's model from its high end: the same structure as its low end, and its friction constraint if any
        # end has friction (every per-arm number is written at each reset)
        self.model = mjcf.load_model(params, drive=drive.high if isinstance(drive, DriveRange) else drive)
        self.layout = mjcf.drive_layout(self.model)
        self._motor_dof = self.layout.motor_dof
        self.wrist = self.model.body("wrist").id
        #: the drive trains of the arms (None: ideal drives)
        self.train = None if drive is None else DriveTrain(drive, self.layout, params, n)
        delay = d.delay_steps + (0 if self.train is None else self.train.action_delay)
        noise = disturbances.noise_std(d, params)
        self.channel = disturbances.TorqueChannel(n, delay, noise, params.effort) \
            if delay > 0 or noise is not None else None
        #: must the plant act at every physics step (a plain bool)?
        self.per_step = d.per_physics_step or self.train is not None
        #: each arm's physics step (path time / 1 ms), counted where a per-step disturbance reads it (``per_step``)
        self.step_index = np.zeros(n, dtype=np.int64)
        self.carrying = np.ones(n, dtype=bool)  #: is the payload on each arm's tool?
        self.carry = np.zeros((n, 2), dtype=np.int64)  #: each arm's [pick, place) physics steps (pick_place)
        self.payload = np.zeros(n)  #: each arm's payload mass while carried [kg]
        self._effort = params.effort  # τ_max (4,)
        self._all_arms = np.ones(n, dtype=bool)
        #: each arm's count of divergence warnings at its reset (-1: MuJoCo raised)
        self.warning_baseline = np.zeros(n, dtype=np.int64)
        self._bind()

    # ---- MuJoCo's state and per-arm model fields ----
    def _bind(self, data: mujoco.MjData | None = None) -> None:
        """The (N, …) views of the state and of the per-arm model fields (N = 1: of ``data``, a new one if None)."""
        m, d = self.model, self.disturbances
        if self.n == 1:
            self.batch, self.data = None, data if data is not None else mujoco.MjData(m)
            self._scratch = mujoco.MjData(m)  # mj_setConst's workspace: the live state is never touched
            self.qpos, self.qvel, self.ctrl = (x.reshape(1, -1) for x in (self.data.qpos, self.data.qvel,
                                                                          self.data.ctrl))
            self.time = None
            self.body_mass, self.body_inertia = m.body_mass[None], m.body_inertia[None]
            self.damping, self.armature = m.dof_damping[None], m.dof_armature[None]
            self.xfrc = self.data.xfrc_applied[None]
            self.warning_counts = self.data.warning.number[_DIVERGENCE]
            #: (mj_step, model, data) addresses for compiled steps (:mod:`scara_gym.native_step`); None at N > 1
            self.native = native_step.addresses(m, self.data)
            self.fields = {} if self.train is None else {name: getattr(m, name)[None] for name in _DRIVE_FIELDS} | {
                "dof_damping": self.damping, "qfrc_applied": self.data.qfrc_applied[None]}
            self._bind_state()
            return
        self.data, self._scratch, self.warning_counts, self.native = None, None, None, None
        self.batch = b = mujoco.batch.Batch(m, self.n, nthread=self.nthread)
        self.qpos, self.qvel, self.ctrl, self.time = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl"), b.bind("time")
        self.body_mass, self.body_inertia, self.damping = b.expand("body_mass"), b.expand("body_inertia"), \
            b.expand("dof_damping")
        self.armature = _per_arm_field(b, "dof_armature", "param_randomization") if d.param_randomization > 0 \
            else None
        self.xfrc = _per_arm_field(b, "xfrc_applied", "force_pulse") if d.force_pulse is not None else None
        self.fields = {} if self.train is None else {
            name: _per_arm_field(b, name, "drive") for name in _DRIVE_FIELDS} | {
            "dof_damping": self.damping, "qfrc_applied": _per_arm_field(b, "qfrc_applied", "drive")}
        self._bind_state()

    def _bind_state(self) -> None:
        """The arms' true (link-side) state :attr:`q_true`, :attr:`qd_true` (N, 4), what their controllers are
        given :attr:`q_law`, :attr:`qd_law` (N, 4) and :attr:`seen` (N, 8, or None: the true state): views of
        MuJoCo's state for ideal drives, the drive trains' arrays otherwise."""
        t = self.train
        if t is None:
            self.q_true, self.qd_true, self.q_law, self.qd_law, self.seen = self.qpos, self.qvel, self.qpos, \
                self.qvel, None
        else:
            self.q_true, self.qd_true, self.seen = t.q_true, t.qd_true, t.seen
            self.q_law, self.qd_law = t.seen[:, :4], t.seen[:, 4:]

    def _set_const(self, ids: np.ndarray) -> None:
        if self.batch is None:
            mujoco.mj_setConst(self.model, self._scratch)
        else:
            self.batch.set_const(ids)

    def _write_payloads(self, ids: Sequence[int]) -> None:
        """The payload of arms ``ids`` (``payload`` while carried, else 0) into their model fields."""
        for i in ids:
            bid, mass, inertia = mjcf.payload_fields(self.model, self.params.with_payload(
                float(self.payload[i]) if self.carrying[i] else 0.0))
            self.body_mass[i, bid] = mass
            self.body_inertia[i, bid] = inertia

    # ---- episodes ----
    def reset(self, ids: np.ndarray, episodes: Sequence[Episode]) -> None:
        """Arms ``ids`` start ``episodes`` (one each): their model fields, drive, initial state and counters."""
        id_list = ids.tolist()
        for i, ep in zip(id_list, episodes, strict=True):
            self.step_index[i] = ep.first_step
            self.carrying[i] = ep.carrying(ep.first_step)
            self.carry[i] = ep.carry if ep.carry is not None else (0, 0)
            self.payload[i] = ep.payload_mass
            if self.train is not None:
                assert ep.drive is not None, "an episode of a plant with drives draws its drive"
                self.train.reset(i, ep.drive, self.fields)
            self._write_robot(i, ep)
        self._set_const(ids)
        if self.channel is not None:
            self.channel.reset(ids, [ep.noise_seed for ep in episodes])
        if self.batch is None:
            ep = episodes[0]
            mujoco.mj_resetData(self.model, self.data)
            self._set_state(0, ep)
            self.data.time = ep.start_time
            mujoco.mj_forward(self.model, self.data)
        else:
            self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
            for i, ep in zip(id_list, episodes, strict=True):
                self._set_state(i, ep)
                self.time[i] = ep.start_time
            self.batch.forward(ids)
        if self.train is not None:
            self.train.start(ids, self.qpos, self.qvel)
        self.warning_baseline[ids] = self.warnings()[ids]

    def _set_state(self, i: int, ep: Episode) -> None:
        """Arm i at the episode's q0, q̇0: on the motor coordinates, every flex hinge at rest (undeflected)."""
        if self.train is None:
            self.qpos[i], self.qvel[i] = ep.q0, ep.qd0
            return
        self.qpos[i], self.qvel[i] = 0.0, 0.0
        self.qpos[i, self.layout.motor_qpos], self.qvel[i, self._motor_dof] = ep.q0, ep.qd0

    def _write_robot(self, i: int, ep: Episode) -> None:
        """Arm i's payload (0 until a pick), friction factor and randomised robot into its model fields."""
        payload = ep.payload_mass if self.carrying[i] else 0.0
        if ep.robot is not None:
            robot = ep.robot.with_payload(payload)
            bids, masses, inertias = mjcf.body_fields(self.model, robot)
            self.body_mass[i, bids], self.body_inertia[i, bids] = masses, inertias
            self.armature[i, self._motor_dof] = robot.armature
            self._write_damping(i, robot.viscous * ep.friction_scale)
            return
        self._write_payloads([i])
        self._write_damping(i, self.params.viscous * ep.friction_scale)

    def _write_damping(self, i: int, viscous: np.ndarray) -> None:
        """Arm i's motor dofs' damping: ``viscous`` (4,), times its drive's viscous factor."""
        self.damping[i, self._motor_dof] = viscous if self.train is None else viscous * self.train.viscous[i]

    # ---- stepping ----
    def hold(self, tau: np.ndarray, nstep: int, arms: np.ndarray | None = None) -> np.ndarray:
        """The commanded torques ``tau`` (N, 4) held for ``nstep`` physics steps by ``arms`` (None: all); returns
        the torques applied in the last physics step (N, 4)."""
        if self.per_step:
            for _ in range(nstep):
                applied = self.physics_step(tau, arms)
            return applied
        if self.batch is None:  # one arm: it steps whenever it is asked to
            if arms is None or arms[0]:
                self.ctrl[:] = tau
                mujoco.mj_step(self.model, self.data, nstep)
            return tau
        if arms is None:
            self.ctrl[:] = tau
        else:
            self.ctrl[arms] = tau[arms]
        self._simulate(arms, nstep)  # (step_index counts only for the per-step disturbances, which read it)
        return tau

    def run_law(self, law: Law, residual: np.ndarray, bound: np.ndarray, t0: np.ndarray, nstep: int,
                arms: np.ndarray | None, failed: np.ndarray, applied: np.ndarray) -> np.ndarray:
        """``nstep`` physics steps of τ = clip(u + r, ±τ_max) with u = ``law(t, q, q̇)`` called at every one
        (t = ``t0`` + k·1 ms) and r the ``residual`` within its headroom ``bound`` (4,)
        (:func:`actuation.within_headroom`; +inf: whole), for ``arms`` (None: all). An arm whose τ is not finite
        stops with ``failed[i] = NONFINITE_TORQUE``. The torques applied go into ``applied`` (N, 4); returns the
        physics steps at which each arm's torque hit its limit (N,)."""
        saturated = np.zeros(self.n, dtype=np.int64)
        running = self._all_arms.copy() if arms is None else arms.copy()
        if self.native is not None and not self.per_step:  # one arm: τ and its step in one compiled call
            tau, native = np.empty((1, 4)), self.native
            for sub in range(nstep):
                u = law(t0 if sub == 0 else t0 + sub * PHYSICS_DT, self.q_law.copy(), self.qd_law.copy())
                if not _step_one(actuation.torques(u, 1), residual, bound, self._effort, running, tau, applied,
                                 saturated, failed, NONFINITE_TORQUE, *native, self.ctrl):
                    break
            return saturated
        every = arms is None
        for sub in range(nstep):
            u = law(t0 if sub == 0 else t0 + sub * PHYSICS_DT, self.q_law.copy(), self.qd_law.copy())
            tau, every = actuation.inner_torque(u, residual, bound, self._effort, running, applied, saturated,
                                                failed, NONFINITE_TORQUE)
            if every:
                applied[:] = self.hold(tau, 1)
                continue
            if not running.any():
                break
            applied[running] = self.hold(tau, 1, running)[running]
        return saturated

    def physics_step(self, tau: np.ndarray, arms: np.ndarray | None = None) -> np.ndarray:
        """One 1 ms physics step of ``arms`` (None: all) with the commanded torques ``tau`` (N, 4) through the
        disturbances (the drive, the force pulse; the payload's pick or place after the step); returns the torques
        applied (N, 4)."""
        d = self.disturbances
        ids = None if arms is None else np.flatnonzero(arms)
        if self.channel is not None:
            tau = self.channel(tau, None if ids is None or len(ids) == self.n else ids)
        every = slice(None) if ids is None else ids
        mask = self._all_arms if arms is None else arms
        if self.train is not None:
            self.train.before(self.qpos, self.qvel, mask, self.fields["dof_frictionloss"],
                              self.fields["qfrc_applied"])
        if d.force_pulse is not None:
            on = disturbances.active(d.force_pulse.start, d.force_pulse.stop, self.step_index[every])
            self.xfrc[every, self.wrist, :3] = np.where(np.asarray(on)[:, None], d.force_pulse.force, 0.0)
        self.ctrl[every] = tau[every]
        self._simulate(arms, 1)
        if self.train is not None:
            self.train.after(self.qpos, self.qvel, mask)
        self.step_index[every] += 1
        if d.pick_place is not None:
            rows = np.arange(self.n) if ids is None else ids
            now = disturbances.active(self.carry[rows, 0], self.carry[rows, 1], self.step_index[rows])
            changed = rows[now != self.carrying[rows]]
            if len(changed):
                self.carrying[changed] = ~self.carrying[changed]
                self._write_payloads(changed.tolist())
                self._set_const(changed)
        return tau

    def _simulate(self, arms: np.ndarray | None, nstep: int) -> None:
        if self.batch is None:
            if arms is None or arms[0]:
                mujoco.mj_step(self.model, self.data, nstep)
            return
        ids = None if arms is None or arms.all() else np.flatnonzero(arms)
        if ids is not None and len(ids) == 0:
            return
        try:
            self.batch.step(ids, nstep=nstep)
        except mujoco.batch.SimulationError as exc:  # MuJoCo raised in some arms: they diverged
            self.warning_baseline[exc.ids] = -1

    # ---- divergence ----
    def warnings(self) -> np.ndarray:
        """MuJoCo's count per arm (N,) of the warnings after which the simulation is no longer the robot's (it
        resets a bad state itself): :data:`DIVERGENCE_WARNINGS`."""
        if self.batch is None:
            return np.array([sum(self.warning_counts.tolist())], dtype=np.int64)
        return self.batch.warning[:, _DIVERGENCE, 1].sum(axis=1).astype(np.int64)

    def warned(self) -> np.ndarray:
        """Has MuJoCo warned of a divergence (or raised) in each arm since its reset? (N,) bool."""
        if self.batch is None:
            return _TRUE if sum(self.warning_counts.tolist()) != self.warning_baseline[0] else _FALSE
        return self.warnings() != self.warning_baseline

    def copy_arm(self, i: int, data: mujoco.MjData) -> None:
        """Arm i's state into ``data`` (an MjData of :attr:`model`), its positions computed (for rendering)."""
        if self.batch is None:
            mujoco.mj_copyData(data, self.model, self.data)
        else:
            self.batch.get_data(i, data)
        mujoco.mj_forward(self.model, data)

    # ---- pickling: MuJoCo's objects are rebuilt from their state and per-arm model fields ----
    def __getstate__(self) -> dict:
        state = {k: v for k, v in self.__dict__.items() if k not in _VIEWS}
        if self.batch is None:  # the model (its fields included) and the data pickle themselves
            state["_rows"] = self.data
        else:
            state["_rows"] = (self.batch.state.copy(), self.body_mass.copy(), self.body_inertia.copy(),
                              self.damping.copy(), None if self.armature is None else self.armature.copy(),
                              None if self.xfrc is None else self.xfrc.copy(),
                              None if self.train is None else {k: self.fields[k].copy() for k in _DRIVE_FIELDS})
        return state

    def __setstate__(self, state: dict) -> None:
        rows = state.pop("_rows")
        self.__dict__.update(state)
        if self.n == 1:
            self._bind(rows)
            return
        rows, mass, inertia, damping, armature, xfrc, drive_fields = rows
        self._bind()
        self.body_mass[:], self.body_inertia[:], self.damping[:] = mass, inertia, damping
        if armature is not None:
            self.armature[:] = armature
        for name, values in (drive_fields or {}).items():
            self.fields[name][:] = values
        self.batch.set_const()
        self.batch.state[:] = rows
        if xfrc is not None:
            self.xfrc[:] = xfrc


_TRUE, _FALSE = np.ones(1, dtype=bool), np.zeros(1, dtype=bool)


@jit
def _step_one(u, residual, bound, effort, running, tau, applied, saturated, failed, nonfinite, function, model, data,
              ctrl) -> bool:
    """One physics step of one arm (N = 1) under τ = clip(u + r) (:func:`actuation.saturate_rows`), unless its τ is
    not finite: then it stops (False). ``function``, ``model``, ``data``: :attr:`Plant.native`."""
    saturate_rows(u, residual, bound, effort, running, tau, applied, saturated, failed, nonfinite)
    if not running[0]:
        return False
    for j in range(4):
        ctrl[0, j] = tau[0, j]
    mj_step(function, model, data)
    return True


def _per_arm_field(batch: mujoco.batch.Batch, name: str, kwarg: str) -> np.ndarray:
    """The live (N, …) per-arm values of a model field (``expand``) or a data field (``bind``) that ``kwarg``
    needs per arm; ``ValueError`` naming both if this MuJoCo's batch cannot give it per simulation."""
    if name in mujoco.batch.MODEL_FIELDS:
        return batch.expand(name)
    if name in mujoco.batch.DATA_FIELDS:
        field = batch.bind(name)
        if field.flags.writeable:
            return field
    raise ValueError(f"{kwarg} needs a per-arm {name}, which this MuJoCo's batch (mujoco.batch) cannot give per "
                     "simulation; use the single env for it")
