"""The report's controllers as baseline policies, and its IK algorithms.

``scara_baselines.make("robust", eps=0.001)`` builds a controller by name with the report's gains as defaults; any gain
can be overridden by keyword. ``scara_baselines.clik.ALGORITHMS`` holds the IK algorithms.
"""

from __future__ import annotations

from collections.abc import Callable

from scara_baselines.controller import Controller
from scara_baselines.joint_space import Adaptive, ComputedTorqueIntegral, InverseDynamics, PDGravity, PIDGravity, Robust
from scara_baselines.operational_space import OperationalSpaceInverseDynamics

#: name → factory; the report's gains are the defaults.
REGISTRY: dict[str, Callable[..., Controller]] = {
    "pd_gravity": PDGravity,
    "inverse_dynamics": InverseDynamics,
    "robust": Robust,
    "robust_eps0.001": lambda **kw: Robust(**{"eps": 0.001, **kw}),
    "adaptive": Adaptive,
    "os_inverse_dynamics": OperationalSpaceInverseDynamics,
    "pid_gravity": PIDGravity,
    "computed_torque_integral": ComputedTorqueIntegral,
}


def names() -> list[str]:
    """The registered controllers (what ``scara-eval --controllers all`` runs)."""
    return list(REGISTRY)


def make(name: str, **gains) -> Controller:
    """A controller by registry name; keyword arguments override its gains."""
    if name not in REGISTRY:
        raise ValueError(f"unknown controller {name!r}; the controllers are {', '.join(REGISTRY)}")
    try:
        return REGISTRY[name](**gains)
    except TypeError as exc:
        raise ValueError(f"{name}: {exc}") from None


__all__ = ["REGISTRY", "Adaptive", "ComputedTorqueIntegral", "Controller", "InverseDynamics",
           "OperationalSpaceInverseDynamics", "PDGravity", "PIDGravity", "Robust", "make", "names"]
