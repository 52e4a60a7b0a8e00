"""Parameter identification, the classical learner from data (issue 27): an exciting trajectory, its run in the env
through the measurements a controller gets, base parameters, OLS / WLS / physically consistent estimates, held-out
validation, and the identified model the ``*_identified`` baselines use.

``identify(env_kwargs)`` runs the whole pipeline (:func:`~scara_baselines.identification.pipeline.identify`);
``scara-identify`` (:mod:`scara_evals.identify`) is its command line.
"""

from scara_baselines.identification.excitation import Excitation, Limits, design
from scara_baselines.identification.model import IdentifiedModel
from scara_baselines.identification.pipeline import Identification, identify

__all__ = ["Excitation", "IdentifiedModel", "Identification", "Limits", "design", "identify"]
