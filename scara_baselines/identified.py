"""The model-based baselines on what an engineer learns before reaching for RL (issue 27): the identified model
(:mod:`scara_baselines.identification`) in place of the nominal one, its Coulomb friction and offsets as
feed-forward, the flexible-joint feed-forward on the catalogue stiffness, and gains from the datasheet's rule
(:mod:`scara_baselines.datasheet`).

- ``computed_torque_integral_tuned``: computed torque + integral with the datasheet's gains, the nominal model;
- ``computed_torque_integral_identified``: the same gains on the identified model, with friction and flexible-joint
  feed-forward;
- ``adaptive_identified``: Slotine–Li from the identified π̂(0), friction feed-forward, its velocity gain
  K_D + b̂Λ capped by the same rule.

The feed-forward terms live in the reference table the laws read (columns :data:`FEED_FORWARD` on), so each law
stays written once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scara_baselines.controller import ACCELERATION, POSITION, VELOCITY, joint_reference
from scara_baselines.datasheet import PHASE_MARGIN, Datasheet, bandwidths, flexible_reference, largest_inertia
from scara_baselines.identification.model import IdentifiedModel
from scara_baselines.joint_space import Adaptive, ComputedTorqueIntegral, bandwidth
from scara_gym import dynamics
from scara_gym.mjcf import PHYSICS_DT
from scara_gym.params import ScaraParams
from scara_gym.task import Task


def _model(identified: IdentifiedModel | str | Path | None) -> IdentifiedModel | None:
    if identified is None or isinstance(identified, IdentifiedModel):
        return identified
    if isinstance(identified, str | Path):
        return IdentifiedModel.load(identified)
    raise ValueError(f"identified must be an IdentifiedModel, the path of one's JSON file, or None, got "
                     f"{type(identified).__name__}")


def _sheet(datasheet: Datasheet | None) -> Datasheet:
    if datasheet is None:
        return Datasheet()
    if not isinstance(datasheet, Datasheet):
        raise ValueError(f"datasheet must be a scara_baselines.datasheet.Datasheet or None, got "
                         f"{type(datasheet).__name__}")
    return datasheet


class _Learned:
    """The shared part: the identified model with the task's known payload, and the reference table with the
    feed-forward terms."""

    identified: IdentifiedModel | str | Path | None
    datasheet: Datasheet | None
    friction_feed_forward: bool
    flexible_feed_forward: bool
    reference: str

    def _nominal(self, task: Task) -> ScaraParams:
        model = _model(self.identified)
        if model is None:
            return task.params
        p = task.params
        return model.params.with_payload(p.payload_mass, p.payload_inertia)

    def _reference_table(self, task: Task) -> np.ndarray:
        table = joint_reference(self.reference, task)
        model, sheet = _model(self.identified), _sheet(self.datasheet)
        q, qd, qdd = (table[:, POSITION:POSITION + 4], table[:, VELOCITY:VELOCITY + 4],
                      table[:, ACCELERATION:ACCELERATION + 4])
        flexible = self.flexible_feed_forward and bool(sheet.elastic)
        if flexible:
            links = self._nominal(task).replace(rotor_inertias=(0.0,) * 4, motor_viscous=(0.0,) * 4)
            k = np.broadcast_to(dynamics.constants(links), (len(table), dynamics.N_CONSTANTS))
            q, qd, qdd = flexible_reference(q, qd, qdd, dynamics.inverse_dynamics_rows(q, qd, qdd, k), sheet,
                                            PHYSICS_DT)
        ff = model.feed_forward(table[:, VELOCITY:VELOCITY + 4]) if model is not None and \
            self.friction_feed_forward else None
        if ff is None and not flexible:
            return table
        return np.hstack([q, qd, qdd] + ([ff] if ff is not None else []))


@dataclass
class ComputedTorqueIntegralIdentified(_Learned, ComputedTorqueIntegral):
    """Computed torque + integral (:class:`~scara_baselines.joint_space.ComputedTorqueIntegral`) on the identified
    model, τ += F̂_c sgn(q̇_d) + ô, the motor reference q_d + K⁻¹τ_s of the catalogue stiffness, and per-joint
    ω from the datasheet's rule (unless ``omega`` or the gains are given).

    Assumes: the identified rigid model and friction, the catalogue stiffness and loop delay; the state it is given
    is the motor encoders' reading. Nothing of the simulated drive.
    """

    name = "computed_torque_integral_identified"
    identified: IdentifiedModel | str | Path | None = None
    datasheet: Datasheet | None = None
    friction_feed_forward: bool = True
    flexible_feed_forward: bool = True

    def _allocate(self, n: int) -> None:
        if self.omega is None and self.kp is None:
            p = self._nominal(self.tasks[0]).with_payload(0.0)
            self.omega = tuple(bandwidths(_sheet(self.datasheet), p, bandwidth(self.dt)).tolist())
        super()._allocate(n)


@dataclass
class ComputedTorqueIntegralTuned(ComputedTorqueIntegralIdentified):
    """Computed torque + integral with the datasheet's gains on the nominal model: no identification, no
    feed-forward (the yardstick that tells tuning from learning)."""

    name = "computed_torque_integral_tuned"
    friction_feed_forward: bool = False
    flexible_feed_forward: bool = False


@dataclass
class AdaptiveIdentified(_Learned, Adaptive):
    """Slotine–Li adaptive control (:class:`~scara_baselines.joint_space.Adaptive`) from π̂(0) of the identified
    model, with its friction feed-forward; each joint's velocity gain K_D + b̂Λ at most the datasheet rule's
    (π/2 − φ_m) J_j / T_d (K_D and Λ scaled down together).

    Assumes: the identified model, the payload's parameters unknown (adapted), the catalogue's loop delay; the
    state it is given is the motor encoders' reading.
    """

    name = "adaptive_identified"
    identified: IdentifiedModel | str | Path | None = None
    datasheet: Datasheet | None = None
    friction_feed_forward: bool = True
    flexible_feed_forward: bool = False

    def _allocate(self, n: int) -> None:
        super()._allocate(n)
        sheet = _sheet(self.datasheet)
        if sheet.loop_delay > 0.0:
            p = self._nominal(self.tasks[0]).with_payload(0.0)
            b = largest_inertia(p)
            inertia = np.where(np.isfinite(sheet.stiffness), p.armature, b)
            bound = (0.5 * math.pi - PHASE_MARGIN) * inertia / sheet.loop_delay
            gain = self._kd + b * self._lam
            scale = np.minimum(1.0, bound / gain)
            self._kd, self._lam = self._kd * scale, self._lam * scale
