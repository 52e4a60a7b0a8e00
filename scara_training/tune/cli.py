"""``scara-tune --space FILE --out DIR``: a Ray Tune search over scara-train settings with the ASHA scheduler.

Each trial is a scara-train run in ``DIR/trials/<trial id>/`` that reports ``mean_pos_rms_mm`` (its evaluation on
held-out paths, lower is better) at each evaluation; ASHA stops the trials that trail at its rungs. At the end:
``DIR/best.toml``, the settings of the trial with the lowest evaluation (a whole config, which
``scara-train --config DIR/best.toml --out RUN`` trains again), and ``DIR/trials.json``, every trial's values, state
and best evaluation. Ray Tune's own records go to ``DIR/tune/``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from scara_evals.output import InputError, StopSignals, atomic_write_text, require_extra
from scara_evals.ray_cluster import connected, require_ray
from scara_training.cli import TRAIN_EXTRA
from scara_training.tune.space import METRIC, SearchSpace, read_space, tune_distribution
from scara_training.tune.trial import run_trial, trial_folder

BEST, TRIALS_JSON = "best.toml", "trials.json"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="scara-tune", description=__doc__.splitlines()[0])
    ap.add_argument("--space", required=True, metavar="FILE", help="the search (TOML: [train], [search], [tune]; "
                    "an example: scara_training/tune/residual.toml)")
    ap.add_argument("--out", required=True, help="a new folder for the trials' runs, best.toml and trials.json")
    ap.add_argument("--trust-pickle", action="store_true",
                    help="let the trials start from an init model that is a pickle your scara-train did not write "
                         "(an SB3 .zip, an RL Zoo run, another's run folder): it can run any code (only a file you "
                         "trust)")
    ap.add_argument("--address", default=None, help="the Ray cluster to run on (default: ray.init()'s, a local "
                    "cluster)")
    return ap.parse_args(argv)


def _require_ray(address: str | None) -> None:
    """Exit 2 naming the ray extra, or the address nothing answers at (after the search file is checked: a file's
    mistakes are said whether Ray is installed or not)."""
    try:
        require_ray("scara-tune")
        require_ray("--address", address)
    except InputError as exc:
        print(f"scara-tune: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def main(argv: list[str] | None = None) -> int:
    """Exit codes: 0 done; 1 bad input or no trial that reported; 2 a malformed option or no Ray; 143 stopped by
    SIGTERM, 129 by SIGHUP (130 by a SIGINT that Ray Tune did not take)."""
    args = parse_args(argv)
    out = Path(args.out).absolute()
    try:
        require_extra(TRAIN_EXTRA, "train", "scara-tune")
        space = read_space(args.space, args.trust_pickle)
        if out.exists() and (not out.is_dir() or any(out.iterdir())):
            raise ValueError(f"--out {args.out} exists and is not an empty folder")
    except ValueError as exc:
        print(f"scara-tune: {exc}", file=sys.stderr)
        return 1
    _require_ray(args.address)
    # the command's own handlers of the stop signals, which connected() puts back over Ray's (whose SIGTERM is a
    # sys.exit): SIGTERM or SIGHUP ends the search with 128 + its number and one line (Ray Tune takes SIGINT
    # itself while it runs: it stops the trials and returns what they did)
    with StopSignals() as stop:
        try:
            with connected(args.address):
                if (beyond := beyond_cluster(space)) is not None:
                    print(f"scara-tune: --space {args.space} [tune] {beyond}", file=sys.stderr)
                    return 1
                trials = search(space, out)
        except (ConnectionError, ValueError) as exc:  # no cluster at that address, a malformed address
            print(f"scara-tune: --address {args.address}: {exc}", file=sys.stderr)
            return 1
        except KeyboardInterrupt as caught:
            stopped = stop.as_interrupted(caught)
            print(f"scara-tune: interrupted ({stopped}); the trials' run folders in {out / 'trials'} keep their last "
                  "checkpoints, and no best.toml was written", file=sys.stderr)
            return stopped.exit_code
    reported = [t for t in trials if t["best"] is not None]
    atomic_write_text(out / TRIALS_JSON, json.dumps(trials, indent=1))
    if not reported:
        print(f"scara-tune: no trial reported an evaluation (see {out / TRIALS_JSON})", file=sys.stderr)
        return 1
    best = min(reported, key=lambda t: t["best"])
    atomic_write_text(out / BEST, f"# scara-tune: the best of {len(trials)} trials, {best['trial']} "
                      f"({METRIC} {best['best']:.6g})\n" + space.config(best["values"]).to_toml())
    print(json.dumps({"best": best, "config": str(out / BEST)}, indent=1))
    return 0


def beyond_cluster(space: SearchSpace) -> str | None:
    """Why no trial of ``space`` could start on the connected cluster (None if one can): a trial reserving more
    CPUs than the cluster has, for which Ray Tune would wait for ever. (A cluster that would grow on demand is
    judged by the CPUs it has now.)"""
    import ray

    cpus, need = float(ray.cluster_resources().get("CPU", 0.0)), space.tune["cpus_per_trial"]
    if need > cpus:
        return (f"cpus_per_trial {need:g} exceeds the cluster's {cpus:g} CPU(s): no trial could start (Ray Tune "
                "would wait for ever)")
    return None


def search(space: SearchSpace, out: Path) -> list[dict[str, Any]]:
    """Run the search on the connected Ray cluster; every trial as :func:`trial_record` makes it."""
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler
    from ray.tune.search.basic_variant import BasicVariantGenerator

    settings = space.tune
    trainable = tune.with_resources(tune.with_parameters(run_trial, space=space, out=str(out)),
                                    {"cpu": settings["cpus_per_trial"]})
    scheduler = ASHAScheduler(time_attr="steps", max_t=space.steps, grace_period=space.grace_period,
                              reduction_factor=settings["reduction_factor"])
    tuner = tune.Tuner(
        trainable,
        param_space={name: tune_distribution(kind, values) for name, (kind, values) in space.search.items()},
        tune_config=tune.TuneConfig(metric=METRIC, mode="min", scheduler=scheduler, num_samples=settings["samples"],
                                    search_alg=BasicVariantGenerator(random_state=settings["seed"])),
        run_config=tune.RunConfig(name="tune", storage_path=str(out),
                                  failure_config=tune.FailureConfig(max_failures=settings["max_failures"]),
                                  verbose=1))
    grid = tuner.fit()
    return sorted((trial_record(result, out, space.steps) for result in grid), key=lambda t: t["trial"])


def trial_record(result, out: Path, steps: int) -> dict[str, Any]:
    """A trial: its id, drawn values, run folder, the steps it trained (``complete``: all ``steps``), its best
    evaluation (from its eval.json: what scara-train recorded), and its error if it failed."""
    trial = result.metrics.get("trial_id")  # (a trial that never reported has no metrics: its Tune folder's name)
    folder = trial_folder(out, trial) if trial else None
    evaluations = json.loads((folder / "eval.json").read_text()) if folder and (folder / "eval.json").is_file() else []
    scores = [e[METRIC] for e in evaluations if isinstance(e.get(METRIC), float) and math.isfinite(e[METRIC])]
    state = folder / "state.json" if folder else None
    done = json.loads(state.read_text())["step"] if state and state.is_file() else 0
    return {"trial": trial or Path(result.path).name, "values": dict(result.config),
            "folder": str(folder) if folder else None, "steps": done, "complete": done >= steps,
            "evaluations": len(evaluations), "best": min(scores) if scores else None,
            "error": None if result.error is None else str(result.error)}
