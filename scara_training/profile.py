"""Where a training session's wall time goes: SB3's gradient updates, the env steps (and resets), the evaluations and
the checkpoints, each timed where it happens; the rest (SB3's bookkeeping, the policy's action in collection, the
replay buffer) is what remains of the session's wall time. ``summary.json`` holds the parts of its session."""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

PARTS = ("updates", "env", "evaluation", "checkpoint")  #: timed parts; "other" is the rest of the wall time


class Profile:
    """Seconds spent per part since it was made (``perf_counter``)."""

    def __init__(self) -> None:
        self.t0 = time.perf_counter()
        self.seconds = dict.fromkeys(PARTS, 0.0)

    @contextmanager
    def part(self, name: str) -> Iterator[None]:
        """Time the block as part ``name``."""
        start = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] += time.perf_counter() - start

    def timed(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        """``fn``, its calls timed as part ``name``."""

        @functools.wraps(fn)
        def call(*args, **kwargs):
            with self.part(name):
                return fn(*args, **kwargs)

        return call

    def report(self) -> dict[str, float]:
        """{part: seconds} with ``other`` (the untimed rest) and ``wall``."""
        wall = time.perf_counter() - self.t0
        return {**self.seconds, "other": max(0.0, wall - sum(self.seconds.values())), "wall": wall}


@contextmanager
def instrumented(model, venv, profile: Profile) -> Iterator[None]:
    """Within the block, ``model``'s gradient updates (its class's ``train``) and ``venv``'s steps and resets are
    timed into ``profile``. The model's class is patched, not the model: a saved model holds no trace of it."""
    cls = type(model)
    original = cls.__dict__.get("train")
    cls.train = profile.timed("updates", cls.train)
    venv.step_wait, venv.reset = profile.timed("env", venv.step_wait), profile.timed("env", venv.reset)
    try:
        yield
    finally:
        if original is None:
            del cls.train
        else:
            cls.train = original
        del venv.step_wait, venv.reset
