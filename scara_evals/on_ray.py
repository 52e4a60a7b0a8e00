"""``scara-eval --ray``: the evaluation's units of jobs (:func:`scara_evals.runner.plan`) as Ray tasks, one CPU each,
in place of the local worker processes; the results come back to this process, which writes the results folder as
a local run does.

The units are planned for as many CPUs as the cluster has and submitted slowest first. How the jobs are grouped
does not change a number (each arm of a vector rollout is simulated on its own): metrics.json is a local run's but
for the timings (see docs/scale.md). The results are yielded in the plan's order, the order ``--workers 1`` runs
them in.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from typing import Any

from scara_evals.faults import die_if_armed
from scara_evals.ray_cluster import RETRIES
from scara_evals.runner import Job, plan, run_unit, unit_size


def unit_task(index: int, unit: list[Job]) -> list[dict[str, Any]]:
    """The body of a Ray task: run one unit of jobs (``index``: its place in the plan)."""
    die_if_armed(f"unit-{index}")
    return run_unit(unit, nthread=1)  # a task holds one CPU


@functools.cache
def _remote():
    import ray

    return ray.remote(num_cpus=1, max_retries=RETRIES)(unit_task)


def run_jobs_on_ray(jobs: list[Job], progress: Callable[[int], None] | None = None) -> Iterator[dict]:
    """Results of ``jobs`` run on the connected Ray cluster, in the plan's order. A task whose worker dies is
    retried (:data:`~scara_evals.ray_cluster.RETRIES`); if this generator is left early (an error, Ctrl-C) the
    tasks not done are cancelled."""
    import ray

    units = plan(jobs)
    by_index = {i: _remote().remote(i, units[i])  # the largest first, as the local pool takes them
                for i in sorted(range(len(units)), key=lambda i: -unit_size(units[i]))}
    refs = [by_index[i] for i in range(len(units))]
    done = 0
    try:
        for ref, unit in zip(refs, units, strict=True):
            yield from ray.get(ref)
            done += 1
            if progress:
                progress(len(unit))
    finally:
        for ref in refs[done:]:
            ray.cancel(ref, force=True)
