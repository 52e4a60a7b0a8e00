"""The file of a ``scara-tune`` search (TOML): the settings every trial shares, the settings searched and how
(docs/scale.md#scara-tune). Three tables:

- ``[train]``: scara-train settings (the names of ``scara-train --print-config``) shared by every trial; ``steps``
  is a trial's budget, ``eval_every`` how often it reports its evaluation to the scheduler.
- ``[search]``: each searched setting as one distribution: ``{ loguniform = [lo, hi] }``, ``{ uniform = [lo, hi] }``
  or ``{ choice = [a, b, ...] }``; every value it can take must be a valid setting.
- ``[tune]``: ``samples`` (trials), ``seed`` (of the search: which values they draw), ``cpus_per_trial``,
  ``max_failures`` (restarts of a trial whose worker died: it resumes its run folder), and the ASHA scheduler's
  ``grace_period`` (env steps before a trial may be stopped) and ``reduction_factor`` (1/η of the trials go on at
  each rung).

Read without Ray; :func:`tune_distribution` makes Ray Tune's object of one distribution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scara_gym import files
from scara_training.config import NAMES, TrainConfig

DISTRIBUTIONS = ("loguniform", "uniform", "choice")
#: [tune]'s keys and their defaults
TUNE_DEFAULTS: dict[str, Any] = {"samples": 8, "seed": 0, "cpus_per_trial": 1, "max_failures": 2,
                                 "grace_period": None, "reduction_factor": 3}
METRIC = "mean_pos_rms_mm"  #: what a trial reports at each evaluation (eval.json's), lower is better


@dataclass(frozen=True)
class SearchSpace:
    """A checked search: ``train`` (settings of every trial), ``search`` (setting → (distribution, its values)),
    ``tune`` (:data:`TUNE_DEFAULTS`' keys, every one set)."""

    train: dict[str, Any]
    search: dict[str, tuple[str, list[Any]]]
    tune: dict[str, Any] = field(default_factory=lambda: dict(TUNE_DEFAULTS))

    def config(self, values: dict[str, Any]) -> TrainConfig:
        """The settings of a trial that drew ``values``."""
        return TrainConfig.from_dict({**self.train, **values}, source="a trial's settings")

    @property
    def steps(self) -> int:
        """The env steps of a whole trial."""
        return TrainConfig.from_dict(self.train).steps

    @property
    def grace_period(self) -> int:
        """ASHA's grace period [env steps]: the file's, or by default two evaluations."""
        given = self.tune["grace_period"]
        return int(given) if given is not None else min(self.steps, 2 * TrainConfig.from_dict(self.train).eval_every)


def read_space(path: str | Path) -> SearchSpace:
    """The search of a TOML file; ValueError naming ``--space FILE`` and the key for anything wrong."""
    path = Path(path)
    where = f"--space {path}"
    data = files.load_toml(path, where)
    unknown = sorted(set(data) - {"train", "search", "tune"})
    if unknown:
        raise ValueError(f"{where}: unknown tables {', '.join(unknown)}; a search has [train], [search] and [tune]")
    train, search, tune = (_table(data, name, where) for name in ("train", "search", "tune"))
    TrainConfig.from_dict(train, source=f"{where} [train]")
    if not search:
        raise ValueError(f"{where}: [search] names no setting to search")
    both = sorted(set(train) & set(search))
    if both:
        raise ValueError(f"{where}: {', '.join(both)} both in [train] and [search]")
    searched = {name: _distribution(name, spec, train, where) for name, spec in search.items()}
    return SearchSpace(train, searched, _tune_settings(tune, where))


def _table(data: dict, name: str, where: str) -> dict[str, Any]:
    table = data.get(name, {})
    if not isinstance(table, dict):
        raise ValueError(f"{where}: [{name}] must be a table")
    return table


def _distribution(name: str, spec: Any, train: dict[str, Any], where: str) -> tuple[str, list[Any]]:
    """(kind, values) of ``[search] name = spec``, each value (the bounds of a range) a valid setting."""
    at = f"{where} [search] {name}"
    if name not in NAMES:
        raise ValueError(f"{at}: not a scara-train setting; known: {', '.join(NAMES)}")
    if not (isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in DISTRIBUTIONS):
        raise ValueError(f"{at}: must be one of {{ loguniform = [lo, hi] }}, {{ uniform = [lo, hi] }}, "
                         "{ choice = [a, b, ...] }")
    kind, values = next(iter(spec.items()))
    if not isinstance(values, list) or not values:
        raise ValueError(f"{at}: {kind} needs a non-empty list")
    if kind != "choice":
        numbers = len(values) == 2 and all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
        if not numbers or not values[0] < values[1] or (kind == "loguniform" and values[0] <= 0):
            raise ValueError(f"{at}: {kind} needs [lo, hi] with lo < hi{' and lo > 0' if kind == 'loguniform' else ''}"
                             f", got {values!r}")
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"{at}: the bounds must be finite, got {values!r}")
    # every value it can draw must be a valid setting: the ends, and values inside (a range draws floats: an
    # integer setting refuses them here, before Ray starts, not in every trial)
    inside = [] if kind == "choice" else [
        values[0] + f * (values[1] - values[0]) if kind == "uniform" else
        values[0] * (values[1] / values[0]) ** f for f in (0.37, 0.5, 0.91)]
    for v in [*values, *inside]:
        TrainConfig.from_dict({**train, name: v}, source=f"{at} (a value it draws: {v!r})")
    return kind, values


def _tune_settings(tune: dict[str, Any], where: str) -> dict[str, Any]:
    unknown = sorted(set(tune) - set(TUNE_DEFAULTS))
    if unknown:
        raise ValueError(f"{where} [tune]: unknown keys {', '.join(unknown)}; known: {', '.join(TUNE_DEFAULTS)}")
    out = {**TUNE_DEFAULTS, **tune}
    checks = {"samples": lambda v: 1 <= v <= 10_000, "seed": lambda v: 0 <= v <= 2**63,
              "cpus_per_trial": lambda v: 0 < v <= 1024, "max_failures": lambda v: 0 <= v <= 100,
              "grace_period": lambda v: v is None or 1 <= v <= 10**9, "reduction_factor": lambda v: 2 <= v <= 100}
    for key, ok in checks.items():
        value = out[key]
        number = value is None or (isinstance(value, int | float) and not isinstance(value, bool))
        whole = key == "cpus_per_trial" or value is None or isinstance(value, int)
        if not (number and whole and (value is None or math.isfinite(value)) and ok(value)):
            raise ValueError(f"{where} [tune] {key}: bad value {value!r} (samples 1-10000, cpus_per_trial in (0, "
                             "1024], max_failures 0-100, grace_period 1-1e9 steps, reduction_factor 2-100)")
    return out


def tune_distribution(kind: str, values: list[Any]):
    """Ray Tune's distribution of ``(kind, values)``."""
    from ray import tune

    return {"loguniform": lambda: tune.loguniform(*values), "uniform": lambda: tune.uniform(*values),
            "choice": lambda: tune.choice(values)}[kind]()
