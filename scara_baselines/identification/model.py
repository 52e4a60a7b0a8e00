"""The identified model: a :class:`~scara_gym.params.ScaraParams` with the estimated π, plus Coulomb friction and
torque offsets, which the model-based baselines accept (``*_identified``), saved as JSON (data, never code)."""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scara_baselines.identification.regressor import COULOMB, N_PARAMETERS, OFFSET
from scara_gym import files
from scara_gym.params import DYNAMIC_PARAMETER_NAMES, ScaraParams, dynamic_parameters

MAX_FILE_BYTES = 1 << 20  #: an identified model's file is a few kB


@dataclass(frozen=True)
class IdentifiedModel:
    """``params``: the robot with the identified π (bare: identified without payload); ``coulomb`` F_c and
    ``offset`` o per joint [N m, N m, N, N m]; ``robot_seconds``: the excitation's robot time."""

    params: ScaraParams
    coulomb: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    offset: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    robot_seconds: float = 0.0

    @classmethod
    def from_theta(cls, theta: np.ndarray, nominal: ScaraParams, robot_seconds: float = 0.0) -> IdentifiedModel:
        """The model of a full θ (22,) (consistent: masses > 0, moments ≥ 0) on the geometry of ``nominal``."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (N_PARAMETERS,) or not np.isfinite(theta).all():
            raise ValueError(f"theta must hold {N_PARAMETERS} finite numbers, got shape {theta.shape}")
        return cls(with_pi(nominal, theta[:COULOMB]), _four(theta[COULOMB:OFFSET]), _four(theta[OFFSET:]),
                   float(robot_seconds))

    def check_robot(self, params: ScaraParams) -> None:
        """ValueError unless ``params`` has this model's geometry and gears (the regressor's known constants)."""
        mine, theirs = _geometry(self.params), _geometry(params)
        if mine != theirs:
            diff = {k: (mine[k], theirs[k]) for k in mine if mine[k] != theirs[k]}
            raise ValueError(f"the identified model is of another robot: (identified, task's) {diff}")

    def feed_forward(self, qd: np.ndarray) -> np.ndarray:
        """F_c sgn(q̇) + o for velocities (n, 4) [N m, N]."""
        return np.asarray(self.coulomb) * np.sign(qd) + np.asarray(self.offset)

    def to_dict(self) -> dict:
        pi = dict(zip(DYNAMIC_PARAMETER_NAMES, dynamic_parameters(self.params).tolist(), strict=True))
        return {"format": "scara-gym identified model 1", "geometry": _geometry(self.params), "pi": pi,
                "coulomb": list(self.coulomb), "offset": list(self.offset), "robot_seconds": self.robot_seconds}

    def save(self, path: str | Path) -> None:
        """Write the model as JSON, atomically (a temporary file renamed)."""
        path = Path(path)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "w") as f:
                json.dump(self.to_dict(), f, indent=1)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    @classmethod
    def load(cls, path: str | Path, nominal: ScaraParams | None = None) -> IdentifiedModel:
        """Read a model :meth:`save` wrote (JSON only; ValueError naming what is wrong)."""
        path = Path(path)
        try:
            data = files.load_json(path, str(path), MAX_FILE_BYTES)
            pi = np.array([float(data["pi"][n]) for n in DYNAMIC_PARAMETER_NAMES])
            theta = np.concatenate([pi, np.array(data["coulomb"], float), np.array(data["offset"], float)])
            seconds = float(data.get("robot_seconds", 0.0))
            robot = (nominal or ScaraParams()).replace(**{k: tuple(v) if isinstance(v, list) else float(v)
                                                          for k, v in data["geometry"].items()})
        except (OSError, ValueError, KeyError, TypeError, AttributeError, RecursionError) as exc:
            raise ValueError(f"{path}: not an identified model ({type(exc).__name__}: {exc})") from None
        if (theta[COULOMB:OFFSET] < 0).any() or (theta[:COULOMB] < 0).any() or not np.isfinite(seconds):
            raise ValueError(f"{path}: negative parameters or friction: not a physically consistent model")
        return cls.from_theta(theta, robot, seconds)


def with_pi(nominal: ScaraParams, pi: np.ndarray) -> ScaraParams:
    """``nominal`` (bare: its payload is dropped) with the 14 dynamic parameters ``pi`` (DYNAMIC_PARAMETER_NAMES
    order): dynamic_parameters(result) == pi. The tip mass beyond the quill goes to the wrist (the payload stays 0,
    so that ``with_payload`` adds a known load on top); I_l2 to link 2 (the quill's spin 0); I_l4 to the wrist."""
    p = nominal.with_payload(0.0)
    m1, i1, im1, f1, m2, i2, im2, f2, m3, im3, f3, i4, im4, f4 = (float(x) for x in pi)
    quill = p.quill_mass if m3 - p.quill_mass > 0.0 else 0.5 * m3
    return p.replace(
        link1_mass=m1, link1_inertia=_moments(p.link1_inertia, i1), link2_mass=m2,
        link2_inertia=_moments(p.link2_inertia, i2), quill_inertia=_moments(p.quill_inertia, 0.0),
        quill_mass=quill, wrist_mass=m3 - quill, wrist_inertia=_moments(p.wrist_inertia, i4),
        payload_inertia=(0.0, 0.0, 0.0), rotor_inertias=(im1, im2, im3, im4), motor_viscous=(f1, f2, f3, f4))


#: The robot's numbers an identified model takes as known (the regressor's constants) and keeps with it.
GEOMETRY = ("a1", "a2", "l1", "l2", "d0", "gear_ratios", "gravity")


def _geometry(params: ScaraParams) -> dict:
    return {k: list(getattr(params, k)) if isinstance(getattr(params, k), tuple) else getattr(params, k)
            for k in GEOMETRY}


def _moments(nominal: tuple[float, float, float], izz: float) -> tuple[float, float, float]:
    """Principal moments with I_zz = ``izz``: the nominal I_xx, I_yy if they still meet the triangle inequalities,
    else (I_zz/2, I_zz/2, I_zz) (only I_zz enters the dynamics: every axis is vertical)."""
    ixx, iyy = nominal[0], nominal[1]
    if ixx + iyy >= izz and iyy + izz >= ixx and izz + ixx >= iyy:
        return ixx, iyy, izz
    return 0.5 * izz, 0.5 * izz, izz


def _four(x: np.ndarray) -> tuple[float, float, float, float]:
    a, b, c, d = (float(v) for v in x)
    if not all(math.isfinite(v) for v in (a, b, c, d)):
        raise ValueError(f"friction terms must be finite, got {x.tolist()}")
    return a, b, c, d
