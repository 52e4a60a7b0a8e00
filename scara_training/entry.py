"""``scara-train`` and ``scara-tune`` with the stop signals handled from their first instant
(:func:`scara_evals.entry.run`)."""

from __future__ import annotations

from scara_evals.entry import run


def scara_train() -> int:
    return run("scara_training.cli", "scara-train")


def scara_tune() -> int:
    return run("scara_training.tune.cli", "scara-tune")
