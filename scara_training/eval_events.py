"""A run's evaluations as TensorBoard scalars, at the steps its ``eval.json`` records them, and only those.

SB3's logger writes a value at its next dump (every few episodes), at the step count of that dump; a value recorded
twice between dumps keeps only the last, and one recorded after the last dump (or before ``learn``, such as the
step-0 evaluation of a fine-tuning run) is never written. So evaluations are not logged through it. Each evaluation a
checkpoint has committed gets its own event file instead, ``RUN/tb/eval/events.out.tfevents.<i>.step-<N>`` for the
run's evaluation ``i`` at env step ``N``, written whole (atomically) after the commit. TensorBoard shows it as the run
``eval`` beside SB3's ``run_1``: ``eval/mean_pos_rms_mm`` and ``eval/<path>/<metric>`` for each path of the
evaluation. An evaluation eval.json does not hold (one dropped by a stop) has no file; one a kill kept from its file
(between the commit and the write) gets it when the run resumes.
"""

from __future__ import annotations

import io
import os
import time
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


def event_file(step: int, values: Mapping[str, float], wall_time: float) -> bytes:
    """An event file holding the scalars ``values`` at ``step`` (``wall_time``: seconds since the epoch)."""
    from tensorboard.compat.proto import event_pb2, summary_pb2
    from tensorboard.summary.writer.record_writer import RecordWriter

    buffer = io.BytesIO()
    records = RecordWriter(buffer)
    records.write(event_pb2.Event(wall_time=wall_time, file_version="brain.Event:2").SerializeToString())
    summary = summary_pb2.Summary(value=[summary_pb2.Summary.Value(tag=tag, simple_value=v) for tag, v in
                                         values.items()])
    records.write(event_pb2.Event(wall_time=wall_time, step=step, summary=summary).SerializeToString())
    return buffer.getvalue()


def file_name(index: int, step: int) -> str:
    """The event file of the run's evaluation ``index`` at ``step`` (names sort in the order of the evaluations,
    the order TensorBoard reads a folder's files in)."""
    return f"events.out.tfevents.{index:06d}.step-{step}"


def write_evaluations(run: Path, history: Sequence[Mapping[str, Any]]) -> int:
    """Write the event file of each evaluation of ``history`` (a committed eval.json) that has none yet in the run
    folder ``run``; how many were written. Each appears whole or not at all (written apart, then renamed: its
    partial name is no TensorBoard file)."""
    folder = Path(run) / FOLDER
    written = 0
    for index, evaluation in enumerate(history):
        path = folder / file_name(index, int(evaluation["steps"]))
        if path.is_file():
            continue
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / f".{index:06d}.{os.getpid()}.partial"
        try:
            with open(tmp, "wb") as f:
                f.write(event_file(int(evaluation["steps"]), scalars(evaluation), time.time()))
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        written += 1
    if written:
        fsync_dir(folder)
    return written
