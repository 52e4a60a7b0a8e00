"""``scara-eval --ray``: the evaluation's units of jobs (:func:`scara_evals.runner.plan`) as Ray tasks, one CPU each,
in place of the local worker processes; the results come back to this process, which writes the results folder as
a local run does.

The units are those of a local run (one per controller and scenario, whatever the CPUs), submitted largest first:
metrics.json is a local run's but for the timings (see docs/scale.md). The results are yielded in the plan's
order, the order ``--workers 1`` runs them in.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any

from scara_evals.ray_cluster import gather, submit
from scara_evals.runner import Job, plan, run_unit, unit_size


def unit_task(index: int, unit: list[Job]) -> list[dict[str, Any]]:
    """The body of a Ray task: run one unit of jobs (``index``: its place in the plan)."""
    return run_unit(unit, nthread=1)  # a task holds one CPU


def run_jobs_on_ray(jobs: list[Job], progress: Callable[[int], None] | None = None) -> Iterator[dict]:
    """Results of ``jobs`` run on the connected Ray cluster, in the plan's order. A task whose worker dies is
    retried (:data:`~scara_evals.ray_cluster.RETRIES`); if this generator is left early (an error, Ctrl-C) the
    tasks not done are cancelled."""
    units = plan(jobs)
    first = sorted(range(len(units)), key=lambda i: -unit_size(units[i]))  # the largest first, as the local pool
    by_index = dict(zip(first, submit(unit_task, [(i, units[i]) for i in first]), strict=True))
    with contextlib.closing(gather([by_index[i] for i in range(len(units))])) as results:
        for unit, result in zip(units, results, strict=True):
            yield from result
            if progress:
                progress(len(unit))
