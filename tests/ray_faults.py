"""Fault injection for tests/test_ray.py, on the test side: a Ray task that dies once, as a worker killed mid-run
would, to show that Ray retries it.

A test arms the task ``key`` by writing ``<key>.die`` into the faults folder; the wrapped task removes the file and
ends its worker process at once (``os._exit``, no clean-up), so that it dies once. The file's text, if any, is a
step: a seed's task then dies at its first evaluation of that step or later. The wrappers replace the packages' task
functions in the driver (monkeypatched) and are pickled to the workers with them.
"""

import os
from collections.abc import Callable
from pathlib import Path


def armed(folder: Path, key: str) -> int | None:
    """The step at which the task ``key`` is to die (0: at once), disarming it; None if it is not armed."""
    marker = Path(folder) / f"{key}.die"
    try:
        text = marker.read_text().strip()
        marker.unlink()
    except FileNotFoundError:
        return None
    return int(text) if text else 0


def dying_seed_task(folder: Path, task: Callable) -> Callable:
    """scara_training.seeds.seed_task, dying once where its seed's folder name is armed."""

    def seed_task(run, on_evaluation=None):
        die_at = armed(folder, run.out.name)
        if die_at == 0:
            os._exit(1)
        if die_at is not None:
            def on_evaluation(evaluation: dict) -> None:
                if evaluation["steps"] >= die_at:
                    os._exit(1)
        return task(run, on_evaluation=on_evaluation)

    return seed_task


def dying_unit_task(folder: Path, task: Callable) -> Callable:
    """scara_evals.on_ray.unit_task, dying once where ``unit-<index>`` is armed."""

    def unit_task(index, unit):
        if armed(folder, f"unit-{index}") is not None:
            os._exit(1)
        return task(index, unit)

    return unit_task
