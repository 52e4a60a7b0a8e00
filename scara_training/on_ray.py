"""``scara-train --seeds ... --ray``: each seed a Ray task that trains its run folder where the driver says.

A task reserves ``--cpus-per-run`` CPUs (default 1) and writes the folder at the absolute path the driver gives,
on whichever node runs it: so the cluster needs a filesystem shared at the same path by every node (or the runs
stay on one machine); the driver checks that each folder it asked for is there. A task whose worker dies is retried
(:data:`~scara_evals.ray_cluster.RETRIES`) and resumes the folder from its last checkpoint, as
``scara-train --resume`` does (not the bits of an uninterrupted run: docs/scale.md); one that died before its first
checkpoint starts again, as if new. An exception (a bad setting, a full disk) is not retried.
"""

from __future__ import annotations

import dataclasses
import os
import socket
from typing import Any

from scara_evals.faults import armed
from scara_evals.ray_cluster import RETRIES, connected
from scara_training.seeds import SeedRun, failure, train_or_resume

WAIT_AFTER_CANCEL_S = 60.0  #: after Ctrl-C, how long the cancelled seeds get to write their last checkpoint


def seed_task(run: SeedRun) -> dict[str, Any]:
    """The body of a seed's Ray task: {"summary", "node"} (the host that trained it)."""
    die_at = armed(run.out.name)
    if die_at == 0:
        os._exit(1)
    hook = None
    if die_at is not None:
        def hook(evaluation: dict) -> None:
            if evaluation["steps"] >= die_at:
                os._exit(1)
    return {"summary": train_or_resume(run.config, run.out, on_evaluation=hook), "node": socket.gethostname()}


def train_on_ray(runs: list[SeedRun], address: str | None, cpus_per_run: float = 1.0) -> dict[str, dict]:
    """Train the runs as Ray tasks on the cluster at ``address`` ("" or None: ``ray.init()``'s); by folder name
    its summary, or a :func:`~scara_training.seeds.failure`."""
    import ray

    runs = [dataclasses.replace(r, out=r.out.absolute()) for r in runs]  # a worker's directory is not ours
    with connected(address):
        task = ray.remote(num_cpus=cpus_per_run, max_retries=RETRIES)(seed_task)
        refs = [task.remote(r) for r in runs]
        results: dict[str, dict] = {}
        try:
            for r, ref in zip(runs, refs, strict=True):
                results[r.out.name] = _result(r, ref)
        except KeyboardInterrupt:
            _cancel(refs)
            for r in runs:
                results.setdefault(r.out.name, failure("interrupted (SIGINT); the run folder keeps its last "
                                                       "checkpoint: --resume continues it", 130))
    return results


def _result(run: SeedRun, ref) -> dict:
    """The summary of a finished task, or its failure (an exception, a worker that died past its retries, a folder
    written on another node's filesystem)."""
    import ray

    try:
        got = ray.get(ref)
    except ray.exceptions.RayTaskError as exc:
        cause = exc.cause if isinstance(exc.cause, BaseException) else exc
        return failure(str(cause) if isinstance(cause, ValueError | OSError) else f"{type(cause).__name__}: {cause}")
    except ray.exceptions.RayError as exc:
        return failure(f"its task failed after {RETRIES} retries: {type(exc).__name__}: {exc}")
    if not (run.out / "state.json").is_file():
        return failure(f"trained on node {got['node']}, but {run.out} is not on this machine: the nodes need a "
                       "filesystem shared at the same path (docs/scale.md)")
    return got["summary"]


def _cancel(refs: list) -> None:
    """Ask the tasks to stop (a SIGINT: each ends at its next step with a last checkpoint), and give them time."""
    import ray

    for ref in refs:
        ray.cancel(ref)
    ray.wait(refs, num_returns=len(refs), timeout=WAIT_AFTER_CANCEL_S)
