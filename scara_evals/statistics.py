"""Statistics over seeds (rliable): a trained policy is a distribution, not a number.

A **method** is what is compared: a learned method is several **runs** (its training seeds, ``scara-eval --method
NAME=RUN1,RUN2,...``); a classical controller, or a single ``--policy``, is a method of **one run**. A scenario's
**tasks** are its held-out conditions: every (condition, seed) of its jobs — the paths (and drawn payloads) of
``random``, the payloads of ``sweep``, the seeds of ``--seeds N``. Every run of every method is evaluated on the same
tasks, so each method has a score matrix of runs × tasks, here the RMS position error ``pos_rms_mm`` [mm].

- **Direction.** The scores are errors, lower is better, and are used as they are: the IQM, median and mean are of
  the errors, in mm. For the probability of improvement, whose rliable form is P(X > Y), the errors are negated:
  ``probability_of_improvement(-e_A, -e_B)`` is **P(A has a lower error than B)** (ties count ½), per task over the
  runs of A × the runs of B, averaged over the tasks; P(B < A) = 1 − P(A < B).
- **Aggregates** (rliable's): the IQM (``aggregate_iqm``: the 25 % trimmed mean of all runs × tasks), the median
  (``aggregate_median``: the median over tasks of the per-task mean over runs) and the mean (``aggregate_mean``).
- **Confidence intervals**: rliable's ``get_interval_estimates``, percentile method, :data:`CONFIDENCE` = 95 %,
  :data:`REPS` = 2000 replications. For the aggregates the stratified bootstrap resamples the runs within each task
  **and** the tasks (``task_bootstrap=True``): the paths are a sample of the random paths, not a fixed benchmark
  suite, and this is what gives a method of one run (a deterministic controller) an interval at all — its interval
  spans the task dimension only. For the probability of improvement rliable resamples the runs of each method
  independently within each task (tasks held fixed; rliable has no task bootstrap there): between two methods of one
  run it is exactly the point estimate, [p, p].
- **Seed.** rliable 1.2.0's bootstrap draws its indices from numpy's *global* legacy RNG (``np.random.choice``; the
  ``random_state`` argument reaches arch only and does not change them). Every estimate is therefore computed with
  ``np.random`` seeded with :data:`SEED` just before it, and the global state restored after: a method's interval
  does not depend on which other methods ran, and a run reproduces to the bit.

rliable and arch are the optional ``stats`` extra (``pip install 'scara-gym[stats]'``); this module imports them
only when it computes something.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from importlib.util import find_spec
from typing import Any, cast

import numpy as np

METRIC = "pos_rms_mm"  #: the score: a run's RMS position error [mm], lower is better
CONFIDENCE = 0.95  #: the confidence intervals' coverage
REPS = 2000  #: bootstrap replications per interval
SEED = 0  #: numpy's global RNG is seeded with it before each bootstrap
AGGREGATES = ("iqm", "median", "mean")
HEADERS = {"iqm": "IQM", "median": "median", "mean": "mean"}  #: the tables' names of the aggregates
INSTALL = "pip install 'scara-gym[stats]'"


def available() -> bool:
    """Whether rliable (and with it arch) is installed."""
    return find_spec("rliable") is not None


def _rliable():
    try:
        from rliable import library, metrics
    except ImportError as exc:  # pragma: no cover - depends on the installed extras
        raise ImportError(f"statistics over seeds need rliable: {INSTALL}") from exc
    return library, metrics


@contextmanager
def seeded_global_rng(seed: int) -> Iterator[None]:
    """numpy's global legacy RNG seeded with ``seed`` inside the block, its previous state back after it."""
    state = np.random.get_state()  # noqa: NPY002 - rliable draws from the legacy global RNG: it is what is seeded
    np.random.seed(seed)  # noqa: NPY002
    try:
        yield
    finally:
        np.random.set_state(state)  # noqa: NPY002


def _matrix(scores: Any) -> np.ndarray:
    a = np.asarray(scores, dtype=np.float64)
    if a.ndim != 2 or 0 in a.shape:
        raise ValueError(f"scores must be a non-empty runs × tasks matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("scores must be finite")
    return a


def aggregates(scores: np.ndarray) -> np.ndarray:
    """[IQM, median, mean] of a runs × tasks matrix, by rliable's functions."""
    _, metrics = _rliable()
    return np.array([metrics.aggregate_iqm(scores), metrics.aggregate_median(scores), metrics.aggregate_mean(scores)])


def interval_estimates(errors: Any, reps: int = REPS, seed: int = SEED,
                       confidence: float = CONFIDENCE) -> dict[str, float | int]:
    """The IQM, median and mean of ``errors`` (runs × tasks) with their stratified bootstrap intervals over runs and
    tasks: {"n_runs", "n_tasks", "iqm", "iqm_ci_low", "iqm_ci_high", "median", …, "mean_ci_high"}."""
    library, _ = _rliable()
    errors = _matrix(errors)
    with seeded_global_rng(seed):
        point, interval = library.get_interval_estimates({"m": errors}, aggregates, reps=reps,
                                                         confidence_interval_size=confidence, task_bootstrap=True)
    out: dict[str, float | int] = {"n_runs": errors.shape[0], "n_tasks": errors.shape[1]}
    for i, name in enumerate(AGGREGATES):
        out[name] = float(point["m"][i])
        out[f"{name}_ci_low"], out[f"{name}_ci_high"] = float(interval["m"][0, i]), float(interval["m"][1, i])
    return out


def probability_of_improvement(scores_x: np.ndarray, scores_y: np.ndarray) -> float:
    """rliable's ``metrics.probability_of_improvement`` — P(X_m > Y_m) over the runs, ties ½, averaged over the tasks
    m — computed by counting pairs instead of a Mann-Whitney test per task: the same U statistic (a multiple of ½,
    exact in floats), the same division and mean, so the same number to the bit (tested), ≈ 100× faster. The
    bootstrap calls it once per replication."""
    x, y = scores_x[:, None, :], scores_y[None, :, :]
    u = np.sum(x > y, axis=(0, 1)) + 0.5 * np.sum(x == y, axis=(0, 1))
    return float(np.mean(u / (scores_x.shape[0] * scores_y.shape[0])))


def probability_of_lower_error(errors_a: Any, errors_b: Any, reps: int = REPS, seed: int = SEED,
                               confidence: float = CONFIDENCE) -> dict[str, float]:
    """P(A has a lower error than B) (see the module's docstring) with its bootstrap interval over the runs:
    {"probability", "ci_low", "ci_high"}. The point estimate is rliable's own function."""
    library, metrics = _rliable()
    a, b = -_matrix(errors_a), -_matrix(errors_b)
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"A and B must have the same tasks, got {a.shape[1]} and {b.shape[1]}")
    p = float(metrics.probability_of_improvement(a, b))
    if a.shape[0] == 1 and b.shape[0] == 1:  # every replication resamples the one run of each: p itself
        return {"probability": p, "ci_low": p, "ci_high": p}
    with seeded_global_rng(seed):
        _, interval = library.get_interval_estimates({"ab": [a, b]}, probability_of_improvement, reps=reps,
                                                     confidence_interval_size=confidence)
    return {"probability": p, "ci_low": float(interval["ab"][0, 0]), "ci_high": float(interval["ab"][1, 0])}


def task_key(row: dict) -> tuple[str, int]:
    """The task of a metric row: its condition (``payload_mass=2.0``, ``""`` for none) and its seed."""
    from scara_evals.scenarios import condition_label

    return condition_label(row.get("condition", {})), int(row.get("seed", 0))


def task_label(key: tuple[str, int]) -> str:
    return f"{key[0]}, seed={key[1]}" if key[0] else f"seed={key[1]}"


def score_matrices(rows: Sequence[dict], metric: str = METRIC) -> tuple[dict[str, np.ndarray], list[tuple[str, int]],
                                                                        dict[str, list[list[dict]]]]:
    """Per method its runs × tasks matrix of ``metric`` from a scenario's metric rows (one per run and task).

    A row of a ``--method`` run carries ``method`` and ``run``; any other row is a method of its own (its ``name``)
    with one run. Returns (matrices, the tasks in column order, the rows of each method as [run][task]). Every run
    must have every task once: a ValueError otherwise."""
    runs: dict[str, dict[int, dict[tuple[str, int], dict]]] = {}
    for r in rows:
        cells = runs.setdefault(str(r.get("method", r["name"])), {}).setdefault(int(r.get("run", 0)), {})
        key = task_key(r)
        if key in cells:
            raise ValueError(f"{r['name']}: task {task_label(key)} twice")
        cells[key] = r
    tasks = sorted({k for method in runs.values() for cells in method.values() for k in cells})
    matrices, cells_of = {}, {}
    for method, by_run in runs.items():
        grid = [[by_run[run].get(t) for t in tasks] for run in sorted(by_run)]
        missing = [task_label(t) for line in grid for t, c in zip(tasks, line, strict=True) if c is None]
        if missing:
            raise ValueError(f"method {method}: no run on {', '.join(sorted(set(missing)))}")
        full = cast(list[list[dict]], grid)  # every cell is there (checked just above)
        matrices[method] = np.array([[float(c[metric]) for c in line] for line in full])
        cells_of[method] = full
    return matrices, tasks, cells_of


def pairs(names: Sequence[str], first: Iterable[str] = ()) -> list[tuple[str, str]]:
    """The (A, B) pairs compared: with ``first`` (the ``--method`` methods), each of them against every method after
    it in ``names``; without, every pair of ``names`` once."""
    first = [n for n in first if n in names]
    if not first:
        return list(itertools.combinations(names, 2))
    return [(a, b) for i, a in enumerate(first) for b in names if b not in first[:i + 1]]


def scenario_statistics(rows: Sequence[dict], first: Sequence[str] = (), metric: str = METRIC, reps: int = REPS,
                        seed: int = SEED, confidence: float = CONFIDENCE) -> dict[str, Any] | None:
    """The statistics of one scenario's metric rows, or None if it has fewer than two tasks: the settings, the tasks,
    per method its interval estimates, run labels and how many of its runs × tasks ended early (:func:`score_matrices`;
    the ``first`` methods lead), and P(A lower error than B) of each of :func:`pairs`."""
    matrices, tasks, cells = score_matrices(rows, metric)
    if len(tasks) < 2:
        return None
    names = [n for n in first if n in matrices] + sorted(n for n in matrices if n not in first)
    methods = {}
    for name in names:
        grid = cells[name]
        methods[name] = {**interval_estimates(matrices[name], reps, seed, confidence),
                         "runs": [line[0]["name"] for line in grid],
                         "n_ended_early": sum(bool(c.get("termination")) for line in grid for c in line)}
    compared = [{"a": a, "b": b, **probability_of_lower_error(matrices[a], matrices[b], reps, seed, confidence)}
                for a, b in pairs(names, first)]
    return {"metric": metric, "direction": "lower is better", "confidence": confidence, "reps": reps, "seed": seed,
            "bootstrap": "rliable stratified bootstrap, percentile; aggregates: over runs and tasks "
                         "(task_bootstrap=True); probability of improvement: over runs",
            "probability": f"P(a has a lower {metric} than b), ties 1/2, per task over runs, averaged over tasks",
            "tasks": [task_label(t) for t in tasks], "methods": methods, "probability_of_improvement": compared}


def _interval(stats: dict, name: str, fmt: str = "{:.4f}") -> str:
    return (f"{fmt.format(stats[name])} [{fmt.format(stats[name + '_ci_low'])}–"
            f"{fmt.format(stats[name + '_ci_high'])}]")


def method_table(stats: dict[str, Any], markdown: bool = True) -> str:
    """Per method: runs, tasks, the IQM, median and mean of the metric with their intervals, and how many of its
    runs × tasks ended early."""
    from scara_evals.tables import Column, table

    level = f"{stats['confidence']:.0%}"
    cols: list[Column] = [
        Column("method", lambda r: r["method"], metric=False), Column("runs", lambda r: str(r["n_runs"])),
        Column("tasks", lambda r: str(r["n_tasks"])),
        *(Column(f"{HEADERS[name]} mm [{level} CI]", _cell(name)) for name in AGGREGATES),
        Column("ended early", lambda r: f"{r['n_ended_early']}/{r['n_runs'] * r['n_tasks']}"),
    ]
    return table([{"method": n, **m} for n, m in stats["methods"].items()], cols, markdown)


def _cell(name: str) -> Callable[[dict], str]:
    return lambda row: _interval(row, name)


def improvement_table(stats: dict[str, Any], markdown: bool = True) -> str:
    """Per compared pair: P(A has a lower error than B) with its interval."""
    from scara_evals.tables import Column, table

    head = f"P(A lower error than B) [{stats['confidence']:.0%} CI]"
    cols = [Column("A", lambda r: r["a"], metric=False), Column("B", lambda r: r["b"], metric=False),
            Column(head, lambda r: f"{r['probability']:.3f} [{r['ci_low']:.3f}–{r['ci_high']:.3f}]")]
    return table(stats["probability_of_improvement"], cols, markdown)


def describe(stats: dict[str, Any]) -> str:
    """One sentence on what the tables aggregate."""
    return (f"{stats['metric']} [mm], lower is better, over runs (training seeds; one for a controller) × "
            f"{len(stats['tasks'])} tasks ({', '.join(stats['tasks'])}); {stats['confidence']:.0%} stratified "
            f"bootstrap intervals (rliable, {stats['reps']} replications, seed {stats['seed']}; aggregates resample "
            "runs and tasks, the probability of improvement runs only).")
