"""Parameter identification, the classical learner from data (issue 27): an exciting trajectory, its run in the env
through the measurements a controller gets, base parameters, OLS / WLS / physically consistent estimates, held-out
validation, and the identified model the ``*_identified`` baselines use.

``identify(env_kwargs)`` runs the whole pipeline (:func:`~scara_baselines.identification.pipeline.identify`);
``scara-identify`` (:mod:`scara_evals.identify`) is its command line.
"""

from __future__ import annotations

import importlib
from typing import Any

#: name → the module that holds it (imported on first use: the baselines that take an identified model need
#: neither SciPy's optimisers nor Gymnasium to run)
_WHERE = {"Excitation": "excitation", "Limits": "excitation", "design": "excitation", "IdentifiedModel": "model",
          "Identification": "pipeline", "identify": "pipeline"}
__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
