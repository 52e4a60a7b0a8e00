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

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scara_baselines.controller import ACCELERATION, POSITION, VELOCITY, Controller, joint_reference
from scara_baselines.datasheet import Datasheet, bandwidths, flexible_reference, largest_inertia, velocity_gain_bound
from scara_baselines.identification.model import IdentifiedModel
from scara_baselines.joint_space import Adaptive, ComputedTorqueIntegral, bandwidth
from scara_baselines.vibration import Guard, band_sections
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


class _OnModel:
    """The identified model in place of the nominal one, with the task's known payload; ``identified`` is checked
    (a model file read) at construction."""

    identified: IdentifiedModel | str | Path | None
    _identified: IdentifiedModel | None

    def __post_init__(self) -> None:
        self._identified = _model(self.identified)
        parent = getattr(super(), "__post_init__", None)
        if parent is not None:
            parent()

    def _nominal(self, task: Task) -> ScaraParams:
        model, p = self._identified, task.params
        if model is None:
            return p
        model.check_robot(p)
        return model.params.with_payload(p.payload_mass, p.payload_inertia)


class _Learned(_OnModel):
    """The joint-space part: the identified model, and the reference table with the feed-forward terms;
    ``datasheet`` is checked at construction."""

    datasheet: Datasheet | None
    friction_feed_forward: bool
    flexible_feed_forward: bool
    reference: str
    _sheet: Datasheet

    def __post_init__(self) -> None:
        self._sheet = _sheet(self.datasheet)
        for name in ("friction_feed_forward", "flexible_feed_forward", "vibration_guard"):
            if hasattr(self, name) and not isinstance(getattr(self, name), bool):  # (the guard: CT + I's alone)
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        super().__post_init__()

    def _reference_table(self, task: Task) -> np.ndarray:
        """The path's table with the feed-forward terms, one per path and nominal model (the arms of one path
        share it, as they share the path's)."""
        table = joint_reference(self.reference, task)
        cache = self.__dict__.setdefault("_tables", {})
        key = (id(table), task.params)
        hit = cache.get(key)
        if hit is None or hit[0] is not table:
            if len(cache) > 16:
                cache.clear()
            hit = cache[key] = (table, self._with_feed_forward(task, table))
        return hit[1]

    def _with_feed_forward(self, task: Task, table: np.ndarray) -> np.ndarray:
        model, sheet = self._identified, self._sheet
        q, qd, qdd = (table[:, POSITION:POSITION + 4], table[:, VELOCITY:VELOCITY + 4],
                      table[:, ACCELERATION:ACCELERATION + 4])
        flexible = self.flexible_feed_forward and bool(sheet.elastic)
        if flexible:
            q, qd, qdd = flexible_reference(q, qd, qdd, self._spring_torque(task, q, qd, qdd), sheet, PHYSICS_DT)
        ff = model.feed_forward(table[:, VELOCITY:VELOCITY + 4]) if model is not None and \
            self.friction_feed_forward else None
        if ff is None and not flexible:
            return table
        return np.hstack([q, qd, qdd] + ([ff] if ff is not None else []))

    def _spring_torque(self, task: Task, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """τ_s (n, 4) the transmissions carry along the reference: the model's inverse dynamics less the rotors'
        share (the catalogue's k_r²I_m q̈: the identified split of joint 1's rotor and link is the prior's) and the
        motor-side viscous friction."""
        p = self._nominal(task)
        k = np.broadcast_to(dynamics.constants(p), (len(q), dynamics.N_CONSTANTS))
        return dynamics.inverse_dynamics_rows(q, qd, qdd, k) - task.params.armature * qdd - p.viscous * qd

    def _poles(self) -> float | np.ndarray:
        """ω per joint: ``omega`` if given, else the datasheet's rule on this law's model (its b̂ scales the gain)
        with the catalogue's rotor inertias (the nominal model's)."""
        if self.omega is not None:  # type: ignore[attr-defined]
            return super()._poles()  # type: ignore[misc]
        p, nominal = self._nominal(self.tasks[0]).with_payload(0.0), self.tasks[0].params.with_payload(0.0)  # type: ignore[attr-defined]
        return bandwidths(self._sheet, p, bandwidth(self.dt), nominal)  # type: ignore[attr-defined]


_VARIANTS: dict[type, type] = {}


def on_model(cls: type) -> type:
    """The model-based baseline ``cls`` with the keyword ``identified=`` (its law unchanged, on the identified
    model): how ``scara_baselines.make(name, identified=...)`` gives any of them an identified model. A joint-space
    one also takes ``datasheet=``, ``friction_feed_forward=`` and ``flexible_feed_forward=`` (the feed-forward terms
    in its reference table); the operational-space law, whose reference is the tool's path, takes the model alone."""
    if issubclass(cls, _OnModel):
        return cls
    joint_space = cls.__module__ == "scara_baselines.joint_space"
    if not issubclass(cls, Controller) or not (joint_space or cls.__module__ == "scara_baselines.operational_space"):
        raise ValueError(f"identified= applies to the model-based baselines, not {cls.__name__}")
    hit = _VARIANTS.get(cls)
    if hit is None:
        name = f"{cls.__name__}OnModel"
        fields: list = [("identified", IdentifiedModel | str | Path | None, None)]
        if joint_space:  # the feed-forward terms and the datasheet's gains are joint-space ones
            fields += [("datasheet", Datasheet | None, None), ("friction_feed_forward", bool, True),
                       ("flexible_feed_forward", bool, True)]
        hit = _VARIANTS[cls] = dataclasses.make_dataclass(
            name, fields, bases=(_Learned if joint_space else _OnModel, cls),
            namespace={"name": f"{cls.name}_on_model", "__module__": __name__, "__qualname__": name})
        globals()[name] = hit  # (pickle finds it by module and name)
    return hit


@dataclass
class ComputedTorqueIntegralIdentified(_Learned, ComputedTorqueIntegral):
    """Computed torque + integral (:class:`~scara_baselines.joint_space.ComputedTorqueIntegral`) on the identified
    model, τ += F̂_c sgn(q̇_d) + ô, the motor reference q_d + K⁻¹τ_s of the catalogue stiffness, and per-joint
    ω from the datasheet's rule (unless ``omega`` or the gains are given).

    ``vibration_guard`` (default on): the elastic joints' gains lowered where they ring
    (:mod:`scara_baselines.vibration`); without an elastic joint in the datasheet it does nothing.

    Assumes: the identified rigid model and friction, the catalogue stiffness and loop delay; the state it is given
    is the motor encoders' reading. Nothing of the simulated drive.
    """

    name = "computed_torque_integral_identified"
    identified: IdentifiedModel | str | Path | None = None
    datasheet: Datasheet | None = None
    friction_feed_forward: bool = True
    flexible_feed_forward: bool = True
    vibration_guard: bool = True

    def _check_reset(self, tasks: list[Task], arms) -> np.ndarray:
        if self.vibration_guard and self._sheet.elastic:  # the guard's band at this period, before a reset changes
            band_sections(tasks[0].dt if arms is None else self.dt)  # anything
        return super()._check_reset(tasks, arms)

    def _allocate(self, n: int) -> None:
        super()._allocate(n)
        joints = self._sheet.elastic if self.vibration_guard else ()
        p = self._nominal(self.tasks[0]).with_payload(0.0)
        self._guard = Guard(n, joints, largest_inertia(p)[list(joints)] / self._effort[list(joints)], self.dt) \
            if joints else None

    def _reset_arms(self, arms: np.ndarray) -> None:
        super()._reset_arms(arms)
        if self._guard is not None:
            self._guard.reset(arms)

    def law(self, q, qd, ref, out) -> None:
        """The law of :class:`~scara_baselines.joint_space.ComputedTorqueIntegral`, its gains first lowered by the
        vibration guard where an elastic joint rings; its torques recorded for the guard's headroom test."""
        if self._guard is not None:
            self._guard.update(ref, qd, VELOCITY, self._placed, self._rows_of_gains)
        super().law(q, qd, ref, out)
        if self._guard is not None:
            self._guard.record(out, self._effort)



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
        sheet = self._sheet
        if sheet.loop_delay > 0.0:
            p = self._nominal(self.tasks[0]).with_payload(0.0)  # the law's b̂; the rotors' J: the catalogue's
            bound = velocity_gain_bound(sheet, p, self.tasks[0].params.with_payload(0.0))
            scale = np.minimum(1.0, bound / (self._kd + largest_inertia(p) * self._lam))
            self._kd, self._lam = self._kd * scale, self._lam * scale
