"""scara-train: train a residual policy on a base controller (or on torques, --base none) into a run folder.

``scara-train`` and ``python -m scara_training``: the command line of :func:`scara_training.train.train` (one run
folder, ``--out``) and of :mod:`scara_training.seeds` (``--seeds 0-4 [--ray [ADDRESS]]``: one run folder per seed,
``--out/seed-K``).

The settings: :class:`scara_training.config.TrainConfig`, in three layers (the defaults, ``--config FILE``, then the
options). Ctrl-C or SIGTERM stops at the next step with a last checkpoint (exit code 130 / 143); a second one drops
the steps since the previous checkpoint. ``scara-eval --policy RUN/`` evaluates a run (its ``policy.*``, no pickle).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import signal
import sys
from pathlib import Path

import scara_gym
from scara_evals.output import InputError, Interrupted, require_extra
from scara_evals.ray_cluster import require_ray
from scara_training import config as settings
from scara_training import seeds
from scara_training.config import TrainConfig
from scara_training.run_folder import STATE, check_new_out, init_source, read_state, where_it_stands
from scara_training.seeds import SeedRun, seed_folder
from scara_training.train import train

TRAIN_EXTRA = ("stable_baselines3", "torch", "tensorboard")  #: the modules of the train extra


EPILOG = (f"The env: {scara_gym.RESIDUAL_ENV_ID} on --base ({scara_gym.ENV_ID}, acting on the torques, with --base "
          "none). A run whose --steps is at most --learning-starts (SAC, TD3) makes no update, and one whose --steps "
          "is below --eval-every evaluates at most at step 0 (the kept model is then the step-0 model, or with "
          "--no-eval-at-start the last one): scara-train says so on stderr and trains (a smoke test may want "
          "exactly that).")


def _seeds_type(text: str) -> tuple[int, ...]:
    try:
        return seeds.parse_seeds(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix(f"--seeds {text}: ")) from None


_seeds_type.__name__ = "seeds"


#: the most CPUs a Ray task may reserve for one seed (--cpus-per-run): a large node's
MAX_CPUS_PER_RUN = 1024


def _cpus_type(text: str) -> float:
    value = float(text)
    if not 0 < value <= MAX_CPUS_PER_RUN:  # (NaN fails both)
        raise argparse.ArgumentTypeError(f"must be > 0 and at most {MAX_CPUS_PER_RUN} (a Ray node's CPUs), got {text}")
    return value


_cpus_type.__name__ = "number"


def add_seed_options(ap: argparse.ArgumentParser) -> None:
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


def check_seed_options(ap: argparse.ArgumentParser, args: argparse.Namespace) -> None:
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
        try:
            require_ray("--ray", args.ray)
        except InputError as exc:
            ap.exit(2, f"scara-train: {exc}\n")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """The command line: the run's folder and how to train it, then one option per setting (TrainConfig's fields)."""
    ap = argparse.ArgumentParser(prog="scara-train", description=__doc__.splitlines()[0], epilog=EPILOG)
    ap.add_argument("--out", help="run folder (new, or with --resume an existing run); required but with "
                    "--print-config")
    ap.add_argument("--resume", action="store_true", help="continue the run in --out from its last checkpoint, with "
                    "its own settings (only --steps, the new total, may be given)")
    ap.add_argument("--config", metavar="FILE", help="settings from a TOML (.toml) or YAML (.yaml, .yml) file, the "
                    "options' names with underscores as keys (scara-train --print-config writes one); an option given "
                    "here overrides it")
    ap.add_argument("--print-config", action="store_true", help="write the settings (the defaults, --config, the "
                    "options) as a TOML config file to stdout, and do nothing else")
    ap.add_argument("--trust-pickle", action="store_true",
                    help="load pickles this project cannot vouch for (an --init .zip, a checkpoint without or with "
                    "another SHA-256 than its state.json records): a pickle can run any code, so only files you trust")
    ap.add_argument("--no-progress", dest="progress", action="store_false")
    add_seed_options(ap)
    settings.add_options(ap)
    args = ap.parse_args(argv)
    if args.out is None and (args.resume or not args.print_config):
        ap.error("the following arguments are required: --out")
    if args.out is not None and not args.out.strip():
        ap.error("--out must name a folder, got an empty name")
    check_seed_options(ap, args)
    return args


def new_config(args: argparse.Namespace) -> TrainConfig:
    """The settings of a new run: the defaults, under --config's file, under the options given; ValueError for a bad
    setting in the file or a bad init."""
    file_settings = settings.read_file(args.config) if args.config else {}
    config = settings.layered(file_settings, settings.given_options(args), source=f"--config {args.config}")
    if config.init:
        init_source(config.init, args.trust_pickle)
    return config


def resume_config(args: argparse.Namespace) -> TrainConfig:
    """The run's own settings with the new total --steps; ValueError for options that would change them."""
    given = [settings.option(k) for k in settings.given_options(args) if k != "steps"]
    given = (["--config"] if args.config else []) + given
    if given:
        raise ValueError(f"--resume continues a run with the settings of its config.json: {', '.join(given)} cannot "
                         "be given with it (only --steps, the new total)")
    out = Path(args.out)
    state = read_state(out)
    config = TrainConfig.from_run(out / "config.json")
    if args.steps is None and state["complete"]:
        raise ValueError(f"the run in {out} is complete ({state['step']} steps); pass a larger --steps (the total)")
    # train() checks that --steps exceeds the steps done
    return dataclasses.replace(config, steps=args.steps if args.steps is not None else state["target_steps"])


def main(argv: list[str] | None = None) -> int:
    """Exit codes: 0 done; 1 bad input or a failed run; 2 a malformed option (argparse); 130 stopped by Ctrl-C
    (SIGINT), 143 by SIGTERM, 129 by SIGHUP (the run folder then holds a checkpoint to resume)."""
    args = parse_args(argv)
    if args.seeds is not None:
        return seeds_command(args)
    try:
        require_extra(TRAIN_EXTRA, "train", "scara-train")
        config = resume_config(args) if args.resume else new_config(args)
        done = read_state(Path(args.out))["step"] if args.resume else 0
    except ValueError as exc:
        print(f"scara-train: {exc}", file=sys.stderr)
        return 1
    if args.print_config:
        print(config.to_toml(), end="")
        return 0
    warn(config, done)
    return train_command(args, config)


def warn(config: TrainConfig, done: int = 0) -> None:
    """The settings' warnings (:func:`scara_training.config.run_warnings`) on stderr, one line each."""
    for text in settings.run_warnings(config, done):
        print(f"scara-train: warning: {text}", file=sys.stderr)


def train_command(args: argparse.Namespace, config: TrainConfig) -> int:
    """train() for the command line: the summary on stdout, a failure on stderr; the exit code (see main)."""
    try:
        summary = train(config, Path(args.out), resume=args.resume, progress=args.progress,
                        trust_pickle=args.trust_pickle)
    except Interrupted as exc:
        where = "the run folder is as it was" if args.resume else "nothing was written"
        print(f"scara-train: interrupted ({exc}) during set-up; {where}", file=sys.stderr)
        return exc.exit_code
    except ValueError as exc:
        print(f"scara-train: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # a full disk, a write error: the run folder keeps its last checkpoint
        print(f"scara-train: {exc}{where_it_stands(Path(args.out))}", file=sys.stderr)
        return 1
    print(json.dumps(summary, indent=1))
    return 128 + signal.Signals[summary["signal"]] if summary["signal"] else 0


def planned_runs(args: argparse.Namespace) -> list[SeedRun]:
    """The runs of ``--seeds``, every one checked before any is trained: a new run's folder free (``--out`` not a
    run itself), a resumed one's folder a run; ValueError otherwise."""
    root = Path(args.out)
    if (root / STATE).is_file():
        raise ValueError(f"--out {root} is a run folder; --seeds trains its runs in folders seed-K inside --out")
    if args.resume:
        found = [SeedRun(s, resume_config(argparse.Namespace(**{**vars(args), "out": str(seed_folder(root, s))})),
                         seed_folder(root, s), args.trust_pickle) for s in args.seeds]
        for r in found:
            if r.config.seed != r.seed:
                raise ValueError(f"--resume: {r.out} holds a run of seed {r.config.seed}, not {r.seed}")
        return found
    config = new_config(args)
    runs = [SeedRun(s, dataclasses.replace(config, seed=s), seed_folder(root, s), args.trust_pickle)
            for s in args.seeds]
    for r in runs:
        check_new_out(r.out)
    return runs


def _done(run: SeedRun) -> int:
    """The steps a seed's run has done (0 for a new one)."""
    return read_state(run.out)["step"] if (run.out / STATE).is_file() else 0


def seeds_command(args: argparse.Namespace) -> int:
    """``scara-train --seeds``: plan every run, train them (here or on Ray), print their summaries by folder.
    Exit codes as a plain run's: 0 all done; 1 bad input or a failed seed; 128 + signal if stopped."""
    try:
        require_extra(TRAIN_EXTRA, "train", "scara-train")
        runs = planned_runs(args)
    except ValueError as exc:
        print(f"scara-train: {exc}", file=sys.stderr)
        return 1
    for text in dict.fromkeys(t for r in runs for t in settings.run_warnings(r.config, _done(r))):  # each once
        print(f"scara-train: warning: {text}", file=sys.stderr)
    if args.ray is not None:
        try:
            results = seeds.train_on_ray(runs, args.ray, args.cpus_per_run or 1.0)
        except (ConnectionError, ValueError) as exc:  # no cluster at that address, a malformed address
            print(f"scara-train: --ray {args.ray}: {exc}", file=sys.stderr)
            return 1
    else:
        results = seeds.train_here(runs, args.progress)
    print(json.dumps(results, indent=1))
    return seeds.exit_code(runs, results)


if __name__ == "__main__":
    sys.exit(main())
