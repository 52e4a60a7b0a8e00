"""The residual policy's features: the env observation re-scaled so that millimetre errors are O(1), plus the
integral of the operational-space error over the episode (the policy's own state, reset with the episode), so that a
memoryless network can express integral action, and optionally a short history of the last ``history`` control
periods (error, joint error, joint velocity error: :data:`HISTORY_PARTS`), from which a memoryless network can infer
what the model gets wrong (an unknown payload shows as an acceleration error under the base's torque).

A decision: the history holds observed quantities only, not the applied torque. The base's torque is a function of
what the observation holds (q, q̇ and the reference row) and the residual a function of earlier features, so the
torque adds nothing the history cannot express, and the features stay a function of the observations alone.

Shared by the residual env's wrapper (``scara_policies.residual_env.ResidualFeatures``) and every loaded policy; a
policy file records its :meth:`Features.spec`, and :meth:`Features.from_spec` rebuilds the same features from it.
"""

from __future__ import annotations

import math
from typing import Any, TypeGuard

import numpy as np

from scara_gym.bounds import BOUNDS as ENV_BOUNDS
from scara_gym.bounds import Bound
from scara_gym.tracking import OBSERVATION_SIZE, OBSERVATION_SLICES

CONTROL_DT = 0.01  #: s, the policy's period
KIND = "residual-v1"  #: the feature layout below (parts, joint error, error integral), as a policy file names it
RAW_KIND = "observation-v1"  #: the track env's observation as it is (a policy acting on torques directly)
INTEGRAL_SCALE = 1e3  #: the error integral is fed in mm·s
INTEGRAL_CLIP = 20.0
JOINT_ERROR_SCALE = 1e3  #: q_d − q in mrad / mm
HISTORY_CLIP = 50.0  #: a history entry is clipped to ±50 (mm, mrad, mrad/s): a transient must not swamp the rest
#: what a history frame holds, each ×1e3 (mm, mrad; mm/s, mrad/s): x_d − x, q_d − q, q̇_d − q̇
HISTORY_PARTS = ("error", "joint_error", "joint_velocity_error")
MAX_HISTORY = 50
MAX_FEATURE_SCALE = 1e6  #: the largest factor (or clip) a policy file may scale a feature by: the shipped ones ≤ 1e3

#: policy.json's numbers of ``features`` (field → its bound; docs/reliability.md#bounds)
FEATURE_BOUNDS: dict[str, Bound] = {
    "features.control_dt": ENV_BOUNDS["control_dt"],
    "features.joint_error_scale": Bound(0.0, MAX_FEATURE_SCALE, "1", "q_d − q's factor (1e3: mrad, mm)",
                                        low_open=True),
    "features.integral_scale": Bound(0.0, MAX_FEATURE_SCALE, "1", "the error integral's factor (1e3: mm·s)",
                                     low_open=True),
    "features.integral_clip": Bound(0.0, MAX_FEATURE_SCALE, "1", "the scaled integral's clip (20)", low_open=True),
    "features.scales": Bound(-MAX_FEATURE_SCALE, MAX_FEATURE_SCALE, "1", "an observation part's factor (≤ 1e3)"),
    "features.history": Bound(0, MAX_HISTORY, "control periods", "12 features a period"),
}

#: (part, scale) of the features, in order; then q_d − q (4) and the error integral (4) in mm·s (rad·ms for φ).
FEATURE_SCALES: tuple[tuple[str, float], ...] = (
    ("q", 1.0), ("qd", 1.0), ("xd_ref", 1.0), ("xdd_ref", 1.0), ("qdd_ref", 0.2), ("phase", 1.0), ("error", 1e3),
)


def n_features(scales: tuple[tuple[str, float], ...] = FEATURE_SCALES, history: int = 0) -> int:
    """The length of the feature vector of ``scales``: their observation parts, q_d − q, the integral and
    ``history`` frames of 12."""
    return sum(OBSERVATION_SLICES[n].stop - OBSERVATION_SLICES[n].start for n, _ in scales) + 8 + 12 * history


N_FEATURES = n_features()


class Features:
    """obs → policy features (float32); stateful: the error integral and the history, reset at each episode start
    (the history then holds the episode's first frame ``history`` times, as a frame stack pads)."""

    def __init__(self, control_dt: float = CONTROL_DT, scales: tuple[tuple[str, float], ...] = FEATURE_SCALES,
                 joint_error_scale: float = JOINT_ERROR_SCALE, integral_scale: float = INTEGRAL_SCALE,
                 integral_clip: float = INTEGRAL_CLIP, history: int = 0) -> None:
        check_history(history)
        self.control_dt = control_dt
        self.scales = tuple((str(n), float(s)) for n, s in scales)
        self.joint_error_scale = joint_error_scale
        self.integral_scale = integral_scale
        self.integral_clip = integral_clip
        self.history = history
        self.size = n_features(self.scales, history)
        self.reset()

    def reset(self) -> None:
        """A new episode: the error integral starts at zero, the history empty."""
        self.integral = np.zeros(4)
        self.frames: list[np.ndarray] = []

    def __call__(self, obs: np.ndarray, step: bool = True) -> np.ndarray:
        """The features of ``obs``; ``step``: one control period has passed (the integral advances)."""
        err = obs[OBSERVATION_SLICES["error"]].astype(np.float64)
        if step:
            self.integral = self.integral + err * self.control_dt
        q_err = obs[OBSERVATION_SLICES["q_ref"]] - obs[OBSERVATION_SLICES["q"]]
        parts = [obs[OBSERVATION_SLICES[n]] * s for n, s in self.scales]
        parts.append(self.joint_error_scale * q_err)
        parts.append(np.clip(self.integral_scale * self.integral, -self.integral_clip, self.integral_clip))
        if self.history:
            parts.extend(self._past(obs, err, q_err, step))
        return np.concatenate(parts).astype(np.float32)

    def _past(self, obs: np.ndarray, err: np.ndarray, q_err: np.ndarray, step: bool) -> list[np.ndarray]:
        """The frames of the last ``history`` periods, newest first (at the episode's start: its first frame); then,
        if a period has passed (``step``), the current frame joins them."""
        qd_err = obs[OBSERVATION_SLICES["qd_ref"]] - obs[OBSERVATION_SLICES["qd"]]
        frame = np.clip(1e3 * np.concatenate([err, q_err, qd_err]), -HISTORY_CLIP, HISTORY_CLIP)
        if not self.frames:
            self.frames = [frame] * self.history
        past = self.frames
        if step:
            self.frames = [frame, *past[:-1]]
        return past

    def spec(self) -> dict[str, Any]:
        """These features as JSON data (what a policy file records)."""
        return {"kind": KIND, "control_dt": self.control_dt, "scales": [list(p) for p in self.scales],
                "joint_error_scale": self.joint_error_scale, "integral_scale": self.integral_scale,
                "integral_clip": self.integral_clip, **({"history": self.history} if self.history else {})}

    @classmethod
    def from_spec(cls, spec: Any) -> Features | RawObservation:
        """The features a :meth:`spec` (or :meth:`RawObservation.spec`) describes; ValueError naming the first field
        that is wrong."""
        if isinstance(spec, dict) and spec.get("kind") == RAW_KIND:
            return RawObservation.from_spec(spec)
        if not isinstance(spec, dict) or spec.get("kind") != KIND:
            got = spec.get("kind") if isinstance(spec, dict) else type(spec).__name__
            raise ValueError(f"features.kind must be {KIND!r} or {RAW_KIND!r}, got {got!r}")
        numbers = ("control_dt", "joint_error_scale", "integral_scale", "integral_clip")
        for key in numbers:
            check_number(spec.get(key), f"features.{key}")
        scales = spec.get("scales")
        if not isinstance(scales, list) or not scales or not all(_is_part(p) for p in scales):
            raise ValueError("features.scales must be a list of [observation part, number] with parts of "
                             f"{', '.join(OBSERVATION_SLICES)} and numbers in "
                             f"{FEATURE_BOUNDS['features.scales'].text()}; got {scales!r}")
        history = spec.get("history", 0)
        if not _is_count(history):
            raise ValueError(f"features.history must be an integer in [0, {MAX_HISTORY}], got {history!r}")
        return cls(spec["control_dt"], tuple((n, s) for n, s in scales),
                   **{k: spec[k] for k in numbers if k != "control_dt"}, history=history)


class RawObservation:
    """The track env's observation as the policy's input (float32), for a policy acting on torques directly."""

    def __init__(self, control_dt: float = CONTROL_DT) -> None:
        self.control_dt = control_dt
        self.size = OBSERVATION_SIZE

    def reset(self) -> None:
        """Nothing to forget."""

    def __call__(self, obs: np.ndarray, step: bool = True) -> np.ndarray:
        return np.asarray(obs, dtype=np.float32)

    def spec(self) -> dict[str, Any]:
        return {"kind": RAW_KIND, "control_dt": self.control_dt}

    @classmethod
    def from_spec(cls, spec: dict[str, Any]) -> RawObservation:
        return cls(check_number(spec.get("control_dt"), "features.control_dt"))


def check_history(history: Any) -> None:
    """ValueError unless ``history`` is a frame count in [0, MAX_HISTORY]."""
    if not _is_count(history):
        raise ValueError(f"history must be an integer in [0, {MAX_HISTORY}], got {history!r}")


def _is_count(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= MAX_HISTORY


def finite_number(value: Any) -> TypeGuard[float]:
    """Whether ``value`` is a finite int or float (no bool; an int beyond a float is not)."""
    if not isinstance(value, int | float) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _is_part(pair: Any) -> bool:
    return isinstance(pair, list) and len(pair) == 2 and pair[0] in OBSERVATION_SLICES and inside(
        pair[1], FEATURE_BOUNDS["features.scales"])


def inside(value: Any, bound: Bound) -> bool:
    """Whether ``value`` is a number (an int or float, no bool) inside ``bound``: comparisons only, so NaN, inf and
    an int beyond a float are outside (a bound's high is finite)."""
    if not isinstance(value, int | float) or isinstance(value, bool):
        return False
    return bool((value > bound.low if bound.low_open else value >= bound.low) and value <= bound.high)


def check_number(value: Any, name: str, bounds: dict[str, Bound] | None = None) -> Any:
    """``value`` if it is a number inside ``(bounds or FEATURE_BOUNDS)[name]``; ValueError naming ``name``, the
    bound, its unit and why otherwise."""
    bound = (bounds or FEATURE_BOUNDS)[name]
    if not inside(value, bound):
        kind = "positive" if bound.low_open and bound.low == 0 else "finite"
        raise ValueError(f"{name} must be a {kind} number in {bound.text()} {bound.unit} ({bound.why}), got {value!r}")
    return value
