"""The report's controllers as baseline policies, and its IK algorithms.

``scara_baselines.make("robust", eps=0.001)`` builds a controller by name with the report's gains as defaults; any gain
can be overridden by keyword. ``scara_baselines.clik.ALGORITHMS`` holds the IK algorithms.
"""

from __future__ import annotations

from collections.abc import Callable

from scara_baselines.controller import Controller, Reference
from scara_baselines.identified import AdaptiveIdentified, ComputedTorqueIntegralIdentified, ComputedTorqueIntegralTuned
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
#: The baselines that use what an engineer learns of the robot (scara_baselines.identified): a datasheet's gains
#: and an identified model, given as keywords (``datasheet=``, ``identified=``); ``scara-eval`` supplies both on the
#: drive scenarios (and leaves them out of ``--controllers all``).
LEARNED: dict[str, Callable[..., Controller]] = {
    "computed_torque_integral_tuned": ComputedTorqueIntegralTuned,
    "computed_torque_integral_identified": ComputedTorqueIntegralIdentified,
    "adaptive_identified": AdaptiveIdentified,
}


def names() -> list[str]:
    """The registered controllers (what ``scara-eval --controllers all`` runs)."""
    return list(REGISTRY)


def known() -> list[str]:
    """Every controller a name builds: the registered ones and the learned ones (a residual's base may be either;
    a learned one is given its ``identified=`` and ``datasheet=`` by whoever builds it)."""
    return [*REGISTRY, *LEARNED]


def make(name: str, **gains) -> Controller:
    """A controller by registry name, or by import path ``"package.module:Factory"`` (a user's own
    :class:`Controller` subclass or a function returning one: importing it runs that module, the user's own code);
    keyword arguments override its gains. ``identified=`` (an identified model) gives any model-based baseline
    the identified model; ``datasheet=`` a joint-space one its gains and, with the model, its feed-forward
    (:func:`scara_baselines.identified.on_model`)."""
    factory = _imported(name) if ":" in name else REGISTRY.get(name) or LEARNED.get(name)
    if factory is None:
        raise ValueError(f"unknown controller {name!r}; the controllers are {', '.join([*REGISTRY, *LEARNED])}, or "
                         "an import path "
                         "package.module:ControllerClass")
    if ("identified" in gains or "datasheet" in gains) and isinstance(factory, type):
        from scara_baselines.identified import on_model

        factory = on_model(factory)
    try:
        controller = factory(**gains)
    except ValueError:
        raise
    except Exception as exc:  # noqa: BLE001 - a user's constructor may raise anything: one line naming it
        raise ValueError(f"{name}: {type(exc).__name__}: {exc}") from None
    if not isinstance(controller, Controller):
        raise ValueError(f"{name} made a {type(controller).__name__}, not a scara_baselines.Controller: subclass it "
                         "(its law written once over arrays) to run in scara-eval; a per-arm object with reset(task) "
                         "and __call__(t, q, qd) runs as gym.make('Scara-Track-v0', inner_controller=...)")
    return controller


def _imported(path: str) -> Callable[..., Controller]:
    """The attribute ``path`` = ``"package.module:Name"`` names; ValueError if it cannot be imported."""
    import importlib

    module, _, attr = path.partition(":")
    try:
        factory = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError, ValueError) as exc:
        raise ValueError(f"controller {path!r} cannot be imported ({type(exc).__name__}: {exc})") from None
    if not callable(factory):
        raise ValueError(f"controller {path!r} is not a class or function")
    return factory


__all__ = ["LEARNED", "REGISTRY", "Adaptive", "AdaptiveIdentified", "ComputedTorqueIntegralIdentified",
           "ComputedTorqueIntegralTuned", "ComputedTorqueIntegral", "Controller", "InverseDynamics",
           "OperationalSpaceInverseDynamics", "PDGravity", "PIDGravity", "Reference", "Robust", "make", "names"]
