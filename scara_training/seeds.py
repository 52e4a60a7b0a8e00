"""``scara-train --seeds 0-4``: one run per seed, each in its own run folder, one after another here or as Ray tasks
(``--ray``, :mod:`scara_training.on_ray`).

The layout: ``--out runs/x --seeds 0-2`` trains ``runs/x/seed-0``, ``runs/x/seed-1`` and ``runs/x/seed-2``, each
exactly the run folder that ``scara-train --out runs/x/seed-K --seed K`` (with the same other settings) writes:
the same files, the same model bits. ``runs/x`` itself holds only them. ``--resume`` with ``--seeds`` continues
every seed's folder (to ``--steps``, the total, or its own target).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import signal
import sys
from collections.abc import Callable
from pathlib import Path

from scara_training.config import TrainConfig

SEED_MAX = 2**32 - 1  #: TrainConfig's bound of a seed
MAX_SEEDS = 1000  #: more seeds than this in one command is taken for a typo (0-10000)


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


def _seeds_type(text: str) -> tuple[int, ...]:
    try:
        return parse_seeds(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix(f"--seeds {text}: ")) from None


_seeds_type.__name__ = "seeds"


def _cpus_type(text: str) -> float:
    value = float(text)
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


_cpus_type.__name__ = "number"


def add_options(ap: argparse.ArgumentParser) -> None:
    """--seeds, --ray and --cpus-per-run."""
    group = ap.add_argument_group("several seeds (docs/scale.md)")
    group.add_argument("--seeds", type=_seeds_type, default=None, metavar="LIST",
                       help="train one run per seed into --out/seed-K (0-4, 0,2,5); instead of --seed")
    group.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                       help="with --seeds: each seed a Ray task on the cluster at ADDRESS (none: ray.init()'s, a "
                       "local cluster); a task whose worker dies is retried from its last checkpoint; needs the ray "
                       "extra")
    group.add_argument("--cpus-per-run", type=_cpus_type, default=None, metavar="N",
                       help="with --ray: the CPUs Ray reserves for each seed (default 1; match --n-envs)")


def check_options(ap: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Exit 2 (argparse's error) for options that do not go together, or for --ray without Ray installed."""
    if args.seeds is None:
        for name, given in (("--ray", args.ray is not None), ("--cpus-per-run", args.cpus_per_run is not None)):
            if given:
                ap.error(f"{name} trains the seeds of --seeds: give --seeds too")
        return
    if args.seed is not None:
        ap.error("--seed and --seeds: give one (--seeds 3 trains seed 3 into --out/seed-3)")
    if args.print_config:
        ap.error("--print-config writes one config: not with --seeds")
    if args.cpus_per_run is not None and args.ray is None:
        ap.error("--cpus-per-run is the CPUs of a Ray task: give --ray too")
    if args.ray is not None:
        from scara_evals.output import InputError
        from scara_evals.ray_cluster import require_ray

        try:
            require_ray("--ray")
        except InputError as exc:
            ap.exit(2, f"scara-train: {exc}\n")


@dataclasses.dataclass(frozen=True)
class SeedRun:
    """One seed's run: its settings and its folder."""

    seed: int
    config: TrainConfig
    out: Path


def planned_runs(args: argparse.Namespace) -> list[SeedRun]:
    """The runs of ``--seeds``, every one checked before any is trained: a new run's folder free (``--out`` not a
    run itself), a resumed one's folder a run; ValueError otherwise."""
    from scara_training import run

    root = Path(args.out)
    if (root / run.STATE).is_file():
        raise ValueError(f"--out {root} is a run folder; --seeds trains its runs in folders seed-K inside --out")
    if args.resume:
        found = [SeedRun(s, run.resume_config(argparse.Namespace(**{**vars(args), "out": str(seed_folder(root, s))})),
                         seed_folder(root, s)) for s in args.seeds]
        for r in found:
            if r.config.seed != r.seed:
                raise ValueError(f"--resume: {r.out} holds a run of seed {r.config.seed}, not {r.seed}")
        return found
    config = run.new_config(args)
    runs = [SeedRun(s, dataclasses.replace(config, seed=s), seed_folder(root, s)) for s in args.seeds]
    for r in runs:
        run._check_new_out(r.out)
    return runs


def train_or_resume(config: TrainConfig, out: Path, progress: bool = False,
                    on_evaluation: Callable[[dict], None] | None = None) -> dict:
    """Train the run ``out`` to ``config.steps``: a new run if it has no checkpoint yet, else resumed from its last
    one (a retried task); a run already there is left as it is. Its summary."""
    from scara_training import run

    if not (out / run.STATE).is_file():
        return run.train(config, out, progress=progress, on_evaluation=on_evaluation)
    state = run.read_state(out)
    if state["step"] < config.steps:
        return run.train(config, out, resume=True, progress=progress, on_evaluation=on_evaluation)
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
    from scara_evals.output import Interrupted
    from scara_training import run

    out: dict[str, dict] = {}
    for r in runs:
        try:
            summary = train_or_resume(r.config, r.out, progress)
        except Interrupted as exc:
            out[r.out.name] = failure(f"interrupted ({exc}) during set-up", exc.exit_code)
            break
        except (ValueError, OSError) as exc:
            out[r.out.name] = failure(f"{exc}{run._where_it_stands(r.out)}")
            break
        out[r.out.name] = summary
        if summary["signal"]:
            break
    return out


def command(args: argparse.Namespace) -> int:
    """``scara-train --seeds``: plan every run, train them (here or on Ray), print their summaries by folder.
    Exit codes as a plain run's: 0 all done; 1 bad input or a failed seed; 128 + signal if stopped."""
    from scara_evals.output import require_extra

    try:
        require_extra(("stable_baselines3", "torch", "tensorboard"), "train", "scara-train")
        runs = planned_runs(args)
    except ValueError as exc:
        print(f"scara-train: {exc}", file=sys.stderr)
        return 1
    if args.ray is not None:
        from scara_training.on_ray import train_on_ray

        try:
            results = train_on_ray(runs, args.ray, args.cpus_per_run or 1.0)
        except (ConnectionError, ValueError) as exc:  # no cluster at that address, a malformed address
            print(f"scara-train: --ray {args.ray}: {exc}", file=sys.stderr)
            return 1
    else:
        results = train_here(runs, args.progress)
    print(json.dumps(results, indent=1))
    return exit_code(runs, results)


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
