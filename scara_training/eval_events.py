"""A run's evaluations as TensorBoard scalars, at the steps its ``eval.json`` records them, and only those.

SB3's logger writes a value at its next dump (every few episodes), at the step count of that dump; a value recorded
twice between dumps keeps only the last, and one recorded after the last dump (or before ``learn``, such as the
step-0 evaluation of a fine-tuning run) is never written. So evaluations are not logged through it. Each evaluation a
checkpoint has committed gets its own event file instead, ``RUN/tb/eval/events.out.tfevents.<i>.step-<N>`` for the
run's evaluation ``i`` at env step ``N``, written by torch's ``SummaryWriter`` into a folder of its own beside it,
then renamed into place (whole or not at all) after the commit. TensorBoard shows it as the run
``eval`` beside SB3's ``run_1``: ``eval/mean_pos_rms_mm`` and ``eval/<path>/<metric>`` for each path of the
evaluation. An evaluation eval.json does not hold (one dropped by a stop) has no file; one a kill kept from its file
(between the commit and the write) gets it when the run resumes.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from scara_evals.output import fsync_dir

FOLDER = Path("tb") / "eval"  #: the evaluations' event files, inside a run folder


def scalars(evaluation: Mapping[str, Any]) -> dict[str, float]:
    """The TensorBoard scalars of one entry of eval.json: ``eval/mean_pos_rms_mm`` and ``eval/<path>/<metric>``."""
    out = {"eval/mean_pos_rms_mm": float(evaluation["mean_pos_rms_mm"])}
    for label, metrics in evaluation.items():
        if isinstance(metrics, Mapping):
            out.update({f"eval/{label}/{k}": float(v) for k, v in metrics.items()})
    return out


def write_event_file(path: Path, step: int, values: Mapping[str, float]) -> None:
    """Write the event file ``path`` holding the scalars ``values`` at ``step``, whole or not at all: torch's
    SummaryWriter writes it into a hidden folder beside it, which is renamed into place and removed."""
    from torch.utils.tensorboard import SummaryWriter

    tmp = path.parent / f".{path.name}.{os.getpid()}.partial"
    try:
        with SummaryWriter(str(tmp)) as writer:
            for tag, value in values.items():
                writer.add_scalar(tag, value, step)
        (written,) = tmp.iterdir()
        with open(written, "rb") as f:
            os.fsync(f.fileno())
        os.replace(written, path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def file_name(index: int, step: int) -> str:
    """The event file of the run's evaluation ``index`` at ``step`` (names sort in the order of the evaluations,
    the order TensorBoard reads a folder's files in)."""
    return f"events.out.tfevents.{index:06d}.step-{step}"


def write_evaluations(run: Path, history: Sequence[Mapping[str, Any]]) -> int:
    """Write the event file of each evaluation of ``history`` (a committed eval.json) that has none yet in the run
    folder ``run``; how many were written (:func:`write_event_file`: each whole or not at all)."""
    folder = Path(run) / FOLDER
    for leftover in folder.glob(".*.partial"):  # of a session killed while writing one (the run's lock is ours)
        shutil.rmtree(leftover, ignore_errors=True)
    written = 0
    for index, evaluation in enumerate(history):
        path = folder / file_name(index, int(evaluation["steps"]))
        if not path.is_file():
            folder.mkdir(parents=True, exist_ok=True)
            write_event_file(path, int(evaluation["steps"]), scalars(evaluation))
            written += 1
    if written:
        fsync_dir(folder)
    return written
