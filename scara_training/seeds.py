"""Several seeds (``scara-train --seeds 0-4``): one run per seed, each in its own run folder, one after another here
or as Ray tasks (``--ray``, :func:`train_on_ray`).

The layout: ``--out runs/x --seeds 0-2`` trains ``runs/x/seed-0``, ``runs/x/seed-1`` and ``runs/x/seed-2``, each
exactly the run folder that ``scara-train --out runs/x/seed-K --seed K`` (with the same other settings) writes:
the same files, the same model bits. ``runs/x`` itself holds only them. ``--resume`` with ``--seeds`` continues
every seed's folder (to ``--steps``, the total, or its own target).

On Ray, a task reserves ``--cpus-per-run`` CPUs (default 1) and writes the folder at the absolute path the driver
gives, on whichever node runs it: so the cluster needs a filesystem shared at the same path by every node (or the
runs stay on one machine); the driver checks that each folder it asked for is there. A task whose worker dies is
retried (:data:`~scara_evals.ray_cluster.RETRIES`) and resumes the folder from its last checkpoint, as
``scara-train --resume`` does (not the bits of an uninterrupted run: docs/scale.md); one that died before its first
checkpoint starts again, as if new. An exception (a bad setting, a full disk) is not retried.
"""

from __future__ import annotations

import dataclasses
import json
import signal
import socket
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from scara_evals import ray_cluster
from scara_evals.output import Interrupted, StopSignals
from scara_training.config import TrainConfig
from scara_training.run_folder import STATE, read_state, where_it_stands
from scara_training.train import train

SEED_MAX = 2**32 - 1  #: TrainConfig's bound of a seed
MAX_SEEDS = 1000  #: more seeds than this in one command is taken for a typo (0-10000)
WAIT_AFTER_CANCEL_S = 60.0  #: after Ctrl-C, how long the seeds' Ray tasks get to write their last checkpoint


def parse_seeds(text: str) -> tuple[int, ...]:
    """The seeds of ``--seeds``: a comma list of seeds and ranges, ``0-4``, ``0,2,5``, ``0-2,7``; ValueError naming
    --seeds for an empty list, a seed that is not a whole number in [0, 2**32 - 1], a range whose end is below its
    start, a seed given twice, or more than :data:`MAX_SEEDS` seeds."""
    seeds: list[int] = []
    for part in (p.strip() for p in text.split(",")):
        lo, dash, hi = part.partition("-")
        try:
            first, last = int(lo), int(hi if dash else lo)
        except ValueError:
            raise ValueError(f"--seeds {text}: {part!r} is neither a seed nor a range A-B of whole numbers") from None
        if not (0 <= first <= SEED_MAX and 0 <= last <= SEED_MAX):
            raise ValueError(f"--seeds {text}: a seed must be in [0, {SEED_MAX}], got {part!r}")
        if last < first:
            raise ValueError(f"--seeds {text}: the range {part} ends below its start")
        if len(seeds) + last - first + 1 > MAX_SEEDS:
            raise ValueError(f"--seeds {text}: more than {MAX_SEEDS} seeds")
        seeds += range(first, last + 1)
    twice = sorted({s for s in seeds if seeds.count(s) > 1})
    if twice:
        raise ValueError(f"--seeds {text}: {', '.join(map(str, twice))} given twice")
    return tuple(seeds)


def seed_folder(out: Path, seed: int) -> Path:
    """The run folder of ``seed`` in ``out``."""
    return Path(out) / f"seed-{seed}"


@dataclasses.dataclass(frozen=True)
class SeedRun:
    """One seed's run: its settings, its folder, and whether it may load pickles it did not write
    (``--trust-pickle``: an ``init`` SB3 zip, a run of an older scara-train)."""

    seed: int
    config: TrainConfig
    out: Path
    trust_pickle: bool = False


def train_or_resume(config: TrainConfig, out: Path, progress: bool = False,
                    on_evaluation: Callable[[dict], None] | None = None, trust_pickle: bool = False) -> dict:
    """Train the run ``out`` to ``config.steps``: a new run if it has no checkpoint yet, else resumed from its last
    one (a retried task); a run already there is left as it is. Its summary. ``trust_pickle``: as :func:`train`'s."""
    if not (out / STATE).is_file():
        return train(config, out, progress=progress, on_evaluation=on_evaluation, trust_pickle=trust_pickle)
    state = read_state(out)
    if state["step"] < config.steps:
        return train(config, out, resume=True, progress=progress, on_evaluation=on_evaluation,
                     trust_pickle=trust_pickle)
    # done already: a task that died after its last checkpoint (its summary.json is of this session, or none)
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").is_file() else {}
    if summary.get("steps") == state["step"]:
        return summary
    return {"steps": state["step"], "target_steps": state["target_steps"], "complete": state["complete"],
            "interrupted": False, "signal": None, "best_mean_pos_rms_mm": state["best_mean_pos_rms_mm"],
            "best_step": state["best_step"]}


def failure(message: str, exit_code: int = 1) -> dict:
    """The result of a seed that did not end: its error and the exit code it gives the command."""
    return {"error": message, "exit_code": exit_code}


def train_here(runs: list[SeedRun], progress: bool) -> dict[str, dict]:
    """Train the runs one after another in this process; by folder name its summary (or :func:`failure`). A
    failure or a stop signal ends the command there: the seeds after it are not started."""
    out: dict[str, dict] = {}
    for r in runs:
        try:
            summary = train_or_resume(r.config, r.out, progress, trust_pickle=r.trust_pickle)
        except Interrupted as exc:
            out[r.out.name] = failure(f"interrupted ({exc}) during set-up", exc.exit_code)
            break
        except (ValueError, OSError) as exc:
            out[r.out.name] = failure(f"{exc}{where_it_stands(r.out)}")
            break
        out[r.out.name] = summary
        if summary["signal"]:
            break
    return out


def seed_task(run: SeedRun, on_evaluation: Callable[[dict], None] | None = None) -> dict[str, Any]:
    """The body of a seed's Ray task: {"summary", "node"} (the host that trained it)."""
    return {"summary": train_or_resume(run.config, run.out, on_evaluation=on_evaluation,
                                       trust_pickle=run.trust_pickle),
            "node": socket.gethostname()}


def train_on_ray(runs: list[SeedRun], address: str | None, cpus_per_run: float = 1.0) -> dict[str, dict]:
    """Train the runs as Ray tasks on the cluster at ``address`` ("" or None: ``ray.init()``'s); by folder name
    its summary, or a :func:`failure`."""
    runs = [dataclasses.replace(r, out=r.out.absolute()) for r in runs]  # a worker's directory is not ours
    results: dict[str, dict] = {}
    # the command's own handlers of the stop signals, which connected() puts back over Ray's (whose SIGTERM is a
    # sys.exit): a stop signal ends the command as it does without Ray, with 128 + its number
    with StopSignals() as stop:
        try:
            with ray_cluster.connected(address):
                refs = ray_cluster.submit(seed_task, [(r,) for r in runs], num_cpus=cpus_per_run)
                try:
                    for r, ref in zip(runs, refs, strict=True):
                        results[r.out.name] = _result(r, *ray_cluster.outcome(ref))
                except KeyboardInterrupt as caught:
                    _interrupted(runs, results, stop.as_interrupted(caught))
                    try:
                        with StopSignals():  # a second signal: the tasks are not waited for (Ray's shutdown
                            ray_cluster.stop(refs, WAIT_AFTER_CANCEL_S)  # ends them)
                    except KeyboardInterrupt:
                        pass
        except KeyboardInterrupt as caught:  # while Ray started or shut down
            _interrupted(runs, results, stop.as_interrupted(caught))
    return results


def _interrupted(runs: list[SeedRun], results: dict[str, dict], exc: Interrupted) -> None:
    """The runs without a result stopped by the signal of ``exc``."""
    for r in runs:
        results.setdefault(r.out.name, failure(f"interrupted ({exc}); the run folder keeps its last checkpoint: "
                                               "--resume continues it", exc.exit_code))


def _result(run: SeedRun, got: Any, error: str | None) -> dict:
    """The summary of a finished task, or its failure (an exception, a worker that died past its retries, a folder
    written on another node's filesystem)."""
    if error is not None:
        return failure(error)
    if not (run.out / STATE).is_file():
        return failure(f"trained on node {got['node']}, but {run.out} is not on this machine: the nodes need a "
                       "filesystem shared at the same path (docs/scale.md)")
    return got["summary"]


def exit_code(runs: list[SeedRun], results: dict[str, dict]) -> int:
    """The code of the first seed that did not end well (its failure's, or 128 + the signal that stopped it; 1 if
    it did not start), each failure said on stderr; 0 if every seed ended."""
    code = 0
    for r in runs:
        result = results.get(r.out.name, failure("not started: the command stopped before it"))
        if "error" in result:
            print(f"scara-train: {r.out.name}: {result['error']}", file=sys.stderr)
        found = result["exit_code"] if "error" in result else \
            128 + signal.Signals[result["signal"]] if result["signal"] else 0
        code = code or found
    return code
