"""A trial of ``scara-tune``: a scara-train run with the trial's settings in its own run folder, reporting each of its
evaluations to Ray Tune once its checkpoint is written (the scheduler may stop the trial there: the folder then
ends at that checkpoint)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from scara_training.seeds import train_or_resume
from scara_training.tune.space import METRIC, SearchSpace

TRIALS = "trials"  #: the folder of the trials' run folders, in scara-tune's --out


def trial_folder(out: Path, trial_id: str) -> Path:
    """The run folder of a trial."""
    return Path(out) / TRIALS / trial_id


def run_trial(values: dict[str, Any], space: SearchSpace, out: str) -> None:
    """Ray Tune's function trainable: train the trial that drew ``values`` (a trial restarted after its worker died
    resumes its folder), reporting ``mean_pos_rms_mm`` and ``steps`` at each evaluation."""
    from ray import tune

    config = space.config(values)
    folder = trial_folder(Path(out), tune.get_context().get_trial_id())

    def report(evaluation: dict) -> None:
        tune.report({METRIC: float(evaluation[METRIC]), "steps": int(evaluation["steps"])})

    # the last evaluation is reported once the run has ended: at max_t the scheduler stops the trial at once,
    # which would cut off the run's last files
    train_or_resume(config, folder, on_evaluation=lambda e: report(e) if e["steps"] < config.steps else None,
                    trust_pickle=space.trust_pickle)
    history = json.loads((folder / "eval.json").read_text())
    if history and history[-1]["steps"] >= config.steps:
        report(history[-1])
