"""The file of a ``scara-tune`` search (TOML): the settings every trial shares, the settings searched and how
(docs/scale.md#scara-tune). Three tables:

- ``[train]``: scara-train settings (the names of ``scara-train --print-config``) shared by every trial; ``steps``
  is a trial's budget, ``eval_every`` how often it reports its evaluation to the scheduler.
- ``[search]``: each searched setting as one distribution: ``{ loguniform = [lo, hi] }``, ``{ uniform = [lo, hi] }``
  or ``{ choice = [a, b, ...] }``; every value it can take must be a valid setting (:func:`_distribution` says how
  that is known before Ray starts).
- ``[tune]``: ``samples`` (trials), ``seed`` (of the search: which values they draw), ``cpus_per_trial``,
  ``max_failures`` (restarts of a trial whose worker died: it resumes its run folder), and the ASHA scheduler's
  ``grace_period`` (env steps before a trial may be stopped) and ``reduction_factor`` (1/η of the trials go on at
  each rung). Each lies in its row of :data:`TUNE_BOUNDS` (docs/reliability.md#bounds).

Read without Ray; :func:`tune_distribution` makes Ray Tune's object of one distribution.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scara_gym import files
from scara_training.config import NAMES, STEPS, Range, TrainConfig, hints, type_words
from scara_training.run_folder import init_source

DISTRIBUTIONS = ("loguniform", "uniform", "choice")
#: [tune]'s keys and their defaults
TUNE_DEFAULTS: dict[str, Any] = {"samples": 8, "seed": 0, "cpus_per_trial": 1, "max_failures": 2,
                                 "grace_period": None, "reduction_factor": 3}
MAX_TRIALS = 10_000  #: [tune] samples: each trial is a scara-train run folder
MAX_SEARCH_SEED = 2**63 - 1  #: [tune] seed: numpy's default_rng takes any; 63 bits say all a search needs
MAX_CPUS_PER_TRIAL = 1024  #: [tune] cpus_per_trial: a large node's CPUs (scara-train --cpus-per-run's bound)
MAX_FAILURES = 100  #: [tune] max_failures: restarts of one trial
MAX_REDUCTION_FACTOR = 100  #: [tune] reduction_factor: 1/η of the trials go on at each rung


@dataclass(frozen=True)
class TuneBound:
    """The bound of a [tune] key: its :class:`~scara_training.config.Range`, whether it is whole, and whether it
    may be left unset (None: the default said in its why)."""

    range: Range
    whole: bool
    optional: bool = False


#: [tune] key → its bound (a row each of docs/reliability.md#bounds; tests/test_bounds_cli.py tries every one)
TUNE_BOUNDS: dict[str, TuneBound] = {
    "samples": TuneBound(Range(1, MAX_TRIALS, "trials", "each a scara-train run folder"), whole=True),
    "seed": TuneBound(Range(0, MAX_SEARCH_SEED, "1", "the search's seed (which values the trials draw)"), whole=True),
    "cpus_per_trial": TuneBound(Range(0, MAX_CPUS_PER_TRIAL, "CPUs", "a Ray trial's reservation: a large node's "
                                      "CPUs (a fraction shares one)", low_open=True), whole=False),
    "max_failures": TuneBound(Range(0, MAX_FAILURES, "restarts", "of a trial whose worker died (it resumes its "
                                    "run folder)"), whole=True),
    "grace_period": TuneBound(dataclasses.replace(STEPS, why="ASHA's: env steps before a trial may be stopped "
                                                  "(unset: two evaluations)"), whole=True, optional=True),
    "reduction_factor": TuneBound(Range(2, MAX_REDUCTION_FACTOR, "1", "ASHA's η: 1/η of the trials go on at each "
                                        "rung"), whole=True),
}
METRIC = "mean_pos_rms_mm"  #: what a trial reports at each evaluation (eval.json's), lower is better


@dataclass(frozen=True)
class SearchSpace:
    """A checked search: ``train`` (settings of every trial), ``search`` (setting → (distribution, its values)),
    ``tune`` (:data:`TUNE_DEFAULTS`' keys, every one set)."""

    train: dict[str, Any]
    search: dict[str, tuple[str, list[Any]]]
    tune: dict[str, Any] = field(default_factory=lambda: dict(TUNE_DEFAULTS))
    trust_pickle: bool = False  #: the trials may load an ``init`` model that is a foreign pickle (--trust-pickle)

    def config(self, values: dict[str, Any]) -> TrainConfig:
        """The settings of a trial that drew ``values`` (a range's draw clamped into its [lo, hi]: Ray Tune's
        loguniform, exp of a uniform log, may round an ulp past an end)."""
        drawn = {name: min(max(v, self.search[name][1][0]), self.search[name][1][1])
                 if name in self.search and self.search[name][0] != "choice" else v for name, v in values.items()}
        return TrainConfig.from_dict({**self.train, **drawn}, source="a trial's settings")

    @property
    def steps(self) -> int:
        """The env steps of a whole trial."""
        return TrainConfig.from_dict(self.train).steps

    @property
    def grace_period(self) -> int:
        """ASHA's grace period [env steps]: the file's, or by default two evaluations."""
        given = self.tune["grace_period"]
        return int(given) if given is not None else min(self.steps, 2 * TrainConfig.from_dict(self.train).eval_every)


def read_space(path: str | Path, trust_pickle: bool = False) -> SearchSpace:
    """The search of a TOML file; ValueError naming ``--space FILE`` and the key for anything wrong. An ``init``
    (in [train] or among a choice's values) that is a pickle not signed by this user's scara-train is refused here,
    naming the file, unless ``trust_pickle``: before Ray starts, not in every trial."""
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
    inits = [("[train] init", train["init"])] if train.get("init") else []
    inits += [("[search] init", v) for v in searched.get("init", ("choice", []))[1] if v]
    for at, init in inits:
        try:
            init_source(init, trust_pickle)  # (reads a run folder's state.json only: no pickle)
        except ValueError as exc:
            raise ValueError(f"{where} {at}: {exc}") from None
    return SearchSpace(train, searched, _tune_settings(tune, where), trust_pickle)


def _table(data: dict, name: str, where: str) -> dict[str, Any]:
    table = data.get(name, {})
    if not isinstance(table, dict):
        raise ValueError(f"{where}: [{name}] must be a table")
    return table


def _distribution(name: str, spec: Any, train: dict[str, Any], where: str) -> tuple[str, list[Any]]:
    """(kind, values) of ``[search] name = spec``, checked so that every value it can draw is a valid setting.

    A choice draws its values only: each is checked as the setting. A range (``uniform``, ``loguniform``) draws
    any float of [lo, hi] (:meth:`SearchSpace.config` clamps a draw that rounding put an ulp outside): it is taken
    only for a float setting whose bound is a range of numbers and nothing else (``Bound.only_range``: not an
    integer such as ``history``, not ``control_dt`` or a delay, which must be whole multiples of the physics step,
    not a list). Then both ends valid means every draw is valid, so checking the ends is a proof, not a sample:
    the setting's own bound is an interval, and the only rule across settings that such a setting enters
    (``window`` holds at least one ``control_dt``) is monotone in it, so its valid values, the others fixed, are an
    interval too, and an interval holding lo and hi holds [lo, hi]."""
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
        bound = TrainConfig.__dataclass_fields__[name].metadata["bound"]
        if hints()[name] is not float or bound is None or not bound.only_range:
            raise ValueError(f"{at}: a {kind} draws any number in [lo, hi], but {name} is {type_words(hints()[name])}"
                             f"{f' and must be {bound.words}' if bound else ''}: give the values to try as "
                             "{ choice = [a, b, ...] }")
        values = [float(v) for v in values]
    for v in values:
        TrainConfig.from_dict({**train, name: v}, source=f"{at} (a value it draws: {v!r})")
    return kind, values


def _tune_settings(tune: dict[str, Any], where: str) -> dict[str, Any]:
    """[tune]'s settings, the defaults for those not given, each checked against its row of :data:`TUNE_BOUNDS`."""
    unknown = sorted(set(tune) - set(TUNE_DEFAULTS))
    if unknown:
        raise ValueError(f"{where} [tune]: unknown keys {', '.join(unknown)}; known: {', '.join(TUNE_DEFAULTS)}")
    out = {**TUNE_DEFAULTS, **tune}
    for key, bound in TUNE_BOUNDS.items():
        if out[key] is not None or not bound.optional:
            out[key] = bound.range.checked(out[key], f"{where} [tune] {key}", bound.whole)
    return out


def tune_distribution(kind: str, values: list[Any]):
    """Ray Tune's distribution of ``(kind, values)``."""
    from ray import tune

    return {"loguniform": lambda: tune.loguniform(*values), "uniform": lambda: tune.uniform(*values),
            "choice": lambda: tune.choice(values)}[kind]()
