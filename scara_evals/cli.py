"""``scara-eval`` (and ``python -m scara_evals``): run baselines, IK algorithms and policies over scenarios.

With no arguments: every baseline and every IK algorithm on the ``report`` scenario; prints the tables, writes
``metrics.json``, ``metrics.csv``, ``report.md`` and figures to a new folder. Every argument is checked before any
job runs; the folder is claimed from the start, assembled beside its final name and renamed at the end, so an
interrupted run (Ctrl-C: exit code 130, SIGTERM: 143) leaves nothing (see docs/reliability.md).
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import importlib.util
import json
import multiprocessing
import os
import re
import socket
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym

import scara_baselines
import scara_gym
import scara_policies
from scara_baselines.clik import ALGORITHMS
from scara_evals import statistics
from scara_evals.output import InputError, ResultFolder, StopSignals, require_extra
from scara_evals.ray_cluster import connected, require_ray
from scara_evals.runner import Job, mean_over_seeds, run_jobs, summarise, worker_pool
from scara_evals.scenarios import SCENARIOS, condition_label, jobs_for
from scara_evals.tables import IK_COLUMNS, scenario_table, table
from scara_gym.drive import PRESETS
from scara_policies.loading import PICKLE_REFUSED, load_policy, needs_pickle, pickle_clause
from scara_policies.sidecar import ENV_IDS, PolicyEnv, is_zoo_run, parse_env_kwargs

if TYPE_CHECKING:
    from scara_gym.rendering import Recording


def shipped_policies() -> dict[str, Path]:
    """The shipped policies present in the safe format (they need neither stable-baselines3 nor torch)."""
    return scara_policies.shipped()


#: The most seeds per scenario and workers a command takes (the benchmark runs 20 seeds; 10 000 runs of a 45 s path
#: are days of this machine, and a job list beyond would fill its memory before the first run).
MAX_SEEDS, MAX_WORKERS = 10_000, 256
#: scara-eval's numeric options, each a whole number from 1: option → (its most, unit, why; docs/reliability.md#bounds)
COUNTS: dict[str, tuple[int, str, str]] = {
    "--seeds": (MAX_SEEDS, "seeds", "per multi-seed scenario: a job each, all built before the first runs"),
    "--workers": (MAX_WORKERS, "processes", "a worker process each"),
}


def _count(most: int):
    def parse(text: str) -> int:
        value = int(text)
        if not 1 <= value <= most:
            raise argparse.ArgumentTypeError(f"must be in [1, {most}], got {value}")
        return value

    parse.__name__ = "int"  # argparse: "invalid int value: 'x'"
    return parse


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="scara-eval", description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default="all", help="comma list or 'all'/'none' "
                    f"({', '.join(scara_baselines.names() + list(scara_policies.shipped()))}; not in 'all', the "
                    f"learned baselines: {', '.join(scara_baselines.LEARNED)}), or your own "
                    "scara_baselines.Controller by import path: package.module:ClassName (docs/baselines.md); "
                    "importing the module runs its code, which is what naming it here asks for")
    ap.add_argument("--ik", default="all", help=f"comma list or 'all'/'none' ({', '.join(ALGORITHMS)})")
    ap.add_argument("--scenarios", default="report", help=f"comma list or 'all' ({', '.join(SCENARIOS)})")
    ap.add_argument("--policy", action="append", default=[], help="a trained policy: a folder with policy.json "
                    "(a training run folder, a shipped policy); an SB3 .zip or an RL Zoo run folder only with "
                    "--trust-pickle; repeatable")
    ap.add_argument("--env-id", default=None, choices=ENV_IDS,
                    help=f"the env an SB3 .zip --policy was trained in (default {PolicyEnv.env_id}, when "
                    f"--env-kwargs is given alone); a scara-train model.zip was trained in {scara_gym.RESIDUAL_ENV_ID} "
                    f"({scara_gym.ENV_ID} if trained with --base none)")
    ap.add_argument("--env-kwargs", default=None, help="its kwargs as a JSON object, e.g. '{\"control_dt\": 0.01}' "
                    "(the period, base, residual scale; paths, payloads and noise are the scenario's)")
    ap.add_argument("--trust-pickle", action="store_true",
                    help="also load --policy files that are pickles (SB3 .zip, a run folder without policy.json): "
                    "a pickle can run any code when it is loaded, so only files you trust")
    ap.add_argument("--drive", default=None, choices=sorted(PRESETS),
                    help="run every scenario on these drives (scara_gym.drive presets; 'ideal': none), replacing a "
                         "scenario's own")
    ap.add_argument("--path", default=None, metavar="FILE.toml",
                    help="your own path: the controllers and policies run the scenarios on it instead of the report's "
                    "path (not the scenarios of random paths; the IK algorithms keep the report's); a TOML file of "
                    "[[points]] x, y, z [m], phi [rad], mark and segment_time, blend_time [s], read as data "
                    "(docs/evals.md)")
    ap.add_argument("--seeds", type=_count(COUNTS["--seeds"][0]), default=None,
                    help=f"seeds per multi-seed scenario, 1 to {MAX_SEEDS} (default: the scenario's)")
    ap.add_argument("--out", default=None, help="output folder (default: results/eval-<time>); must not exist")
    ap.add_argument("--force", action="store_true",
                    help="replace an existing output folder, if scara-eval created it (it holds the marker file "
                    ".scara-eval-result)")
    ap.add_argument("--workers", type=_count(COUNTS["--workers"][0]), default=min(2, os.cpu_count() or 1),
                    help=f"parallel worker processes, 1 to {MAX_WORKERS}")
    ap.add_argument("--no-figures", dest="figures", action="store_false",
                    help="skip the PNG figures (skipped anyway, with a note, without matplotlib: the plots extra)")
    ap.add_argument("--video", action="store_true", help="also record an MP4 of each controller on the report path")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                    help="run the jobs as tasks on a Ray cluster instead of --workers processes: ADDRESS, or none "
                    "for ray.init()'s (a local cluster); needs the ray extra (docs/scale.md)")
    add_method_option(ap)
    args = ap.parse_args(argv)
    if args.ray is not None:
        try:
            require_ray("--ray", args.ray)
        except InputError as exc:
            ap.exit(2, f"scara-eval: {exc}\n")
    return args


def add_method_option(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--commission", action="store_true",
                    help="commission each residual policy on each scenario's robot type before its runs: its "
                    "residual's authority g in {0, 0.5, 1} kept from one run each on a commissioning path, g = 0 "
                    "the base alone; its robot time counts as the method's; every residual run then keeps a torque "
                    "reserve, the residual cut to keep the command within 0.9 of each effort limit "
                    "(scara_evals.commissioning)")
    ap.add_argument("--method", action="append", default=[], metavar="NAME=PATH,PATH,...",
                    help="several runs (training seeds) of one learned method, each PATH a policy as for --policy; "
                    "evaluated on the same scenario runs, and on scenarios of several tasks (random, sweep, "
                    "--seeds N) reported as one method: IQM, 95%% bootstrap intervals and the probability of "
                    f"improvement over runs x tasks (needs {statistics.INSTALL}); repeatable")


def _select(value: str, valid: list[str], what: str, option: str, also: Sequence[str] = ()) -> list[str]:
    """The names of a comma list ``value``, each in ``valid`` or ``also`` ('all': every one of ``valid``)."""
    if value == "all":
        return list(valid)
    if value in ("none", ""):
        return []
    names = [_name(v) for v in value.split(",") if v.strip()]
    bad = [n for n in names if n not in valid and n not in also]
    if bad:
        raise InputError(f"{option}: unknown {what} {', '.join(map(repr, bad))}; valid: "
                         f"{', '.join([*valid, *also])}")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"{option}: {', '.join(twice)} given twice")
    return names


def _name(text: str) -> str:
    """A name of a comma list, without the spaces around it and around an import path's colon."""
    return ":".join(part.strip() for part in text.split(":"))


def _run_folder_of(model: Path) -> Path | None:
    """The training run folder (config.json + model.zip) whose model file ``model`` is, or in whose checkpoints/."""
    m = model.resolve()
    candidates = [m.parent] + ([m.parents[2]] if m.parent.parent.name == "checkpoints" else [])
    return next((f for f in candidates if (f / "config.json").is_file() and (f / "model.zip").is_file()), None)


def policy_env(args: argparse.Namespace) -> dict[str, Any] | None:
    """The env of SB3 .zip policies (--env-id, --env-kwargs) as JSON data, checked; None if neither is given."""
    if args.env_id is None and args.env_kwargs is None:
        return None
    try:
        env = PolicyEnv(args.env_id or PolicyEnv.env_id, parse_env_kwargs(args.env_kwargs or "{}")).strict()
    except ValueError as exc:
        raise InputError(str(exc)) from None
    return {"env_id": env.env_id, "kwargs": env.kwargs}


def _bare_zip(path: str | Path) -> bool:
    """Whether ``path`` is an SB3 .zip that does not say its env (not a model file of an RL Zoo run)."""
    return Path(path).is_file() and needs_pickle(path) and not is_zoo_run(path)


def check_policy(path: str, trust_pickle: bool = False, env: dict[str, Any] | None = None) -> None:
    """InputError unless ``path`` is a loadable policy: a policy folder (policy.json), or with ``trust_pickle`` an
    SB3 .zip (trained in ``env``, the --env-id/--env-kwargs), an RL Zoo run folder or a training run folder (not a
    model in it); a pickle is refused unread without it, and loaded with a warning with it. The env the policy
    runs in is built once, so that a bad period or kwarg is refused here."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"--policy {path!r} does not exist")
    bare_zip = _bare_zip(p)
    if env is not None and not bare_zip:
        raise InputError(f"--env-id / --env-kwargs are for SB3 .zip policies; {path} records its own env")
    run = _run_folder_of(p) if p.is_file() else None
    if run is not None:
        raise InputError(f"--policy {path} is a model inside the training run folder {run}: pass the folder "
                         f"(--policy {run}), whose config.json sets the env the model was trained in")
    if needs_pickle(p):
        _check_pickle(p, trust_pickle)
    if bare_zip and env is None:
        raise InputError(f"--policy {path}: an SB3 .zip does not record the env, period or normalisation it was "
                         "trained with: pass --env-id (Scara-Track-v0 or Scara-Residual-v0) and --env-kwargs, e.g. "
                         "--env-id Scara-Track-v0 --env-kwargs '{\"control_dt\": 0.01}'")
    from scara_evals.learned import datasheet_of

    try:  # (a learned base is checked on the datasheet alone: its identification runs with the scenario's robot)
        _, kwargs = load_policy(path, trust_pickle, env, lambda name: {"datasheet": datasheet_of(None)})
        gym.make(scara_gym.ENV_ID, **kwargs).close()
    except ValueError as exc:
        raise InputError(f"--policy {path}: {exc}") from None


def _check_pickle(p: Path, trust_pickle: bool) -> None:
    """InputError for a policy that is a pickle (not a policy folder) unless ``trust_pickle``; with it, a warning."""
    if p.is_dir() and not (p / "model.zip").is_file() and not is_zoo_run(p):
        raise InputError(f"--policy {p} is neither a policy folder (policy.json + policy.safetensors), a "
                         "training run folder (model.zip) nor an RL Zoo run folder (<env>/args.yml)")
    if not trust_pickle:
        raise InputError(f"--policy {p}: " + PICKLE_REFUSED.format(what=pickle_clause(p)))
    print(f"scara-eval: warning: --trust-pickle: loading {p}, a pickle that can run any code; do this only for "
          "files you trust", file=sys.stderr)


def policy_labels(paths: list[str], taken: set[str]) -> dict[str, str]:
    """A distinct row label per policy: its file or folder name, with as many parent folders as tell it apart."""
    parts = {p: Path(p).resolve().parts[1:] for p in paths}
    depth = dict.fromkeys(paths, 1)

    def label(p: str) -> str:
        tail = list(parts[p][-depth[p]:])
        tail[-1] = tail[-1].removesuffix(".zip")
        return "/".join(tail)

    while True:
        labels = {p: label(p) for p in paths}
        count = Counter(labels.values())
        clash = [p for p in paths if (count[labels[p]] > 1 or labels[p] in taken) and depth[p] < len(parts[p])]
        if not clash:
            break
        for p in clash:
            depth[p] += 1
    seen: Counter[str] = Counter()
    for p in paths:  # the same name at every depth (a.zip beside a folder a), or a controller's name: number it
        seen[labels[p]] += 1
        k = seen[labels[p]] + (labels[p] in taken)
        if k > 1:
            labels[p] = f"{labels[p]} ({k})"
    return labels


def _once_each(paths: list[str]) -> list[str]:
    """The paths in order, each file or folder once (however it is spelled)."""
    seen, out = set(), []
    for p in paths:
        if Path(p).resolve() not in seen:
            seen.add(Path(p).resolve())
            out.append(p)
    return out


@dataclass
class Plan:
    """What a run does, every part checked: the jobs, the policies' row labels, the output folder."""

    jobs: list[Job]
    labels: dict[str, str]
    folder: ResultFolder
    video: list[str] = field(default_factory=list)
    methods: dict[str, list[str]] = field(default_factory=dict)  #: --method: name → its runs' policy paths


def build_jobs(controllers: list[str], iks: list[str], scenarios: list[str], paths: list[str],
               seeds: int | None, trust_pickle: bool = False, env: dict[str, Any] | None = None,
               drive: str | None = None, path: str | None = None, commission: bool = False) -> list[Job]:
    jobs = [Job("ik", name, keep_log=True) for name in iks]
    for scenario in scenarios:
        for run in jobs_for(scenario, seeds, drive, path):
            keep = scenario == "report"
            for name in controllers:
                jobs.append(Job("controller", name, scenario, run["seed"], run["env"], run["mode"], keep_log=keep))
            for p in paths:
                jobs.append(Job("policy", p, scenario, run["seed"], run["env"], "policy", keep_log=keep,
                                trust_pickle=trust_pickle, policy_env=env, commission=commission))
    return jobs


def prepare(args: argparse.Namespace) -> Plan:
    """Check every argument (names, output folder, policies: loaded once here) before any job runs."""
    if args.out is not None and not args.out.strip():
        raise InputError("--out must name a folder, got an empty name (leave --out out for results/eval-<time>)")
    out = Path(args.out) if args.out else Path("results") / time.strftime("eval-%Y%m%d-%H%M%S")
    if args.figures and importlib.util.find_spec("matplotlib") is None:  # a core install: evaluate without
        args.figures = False
        print("scara-eval: note: figures skipped: matplotlib is not installed (pip install 'scara-gym[plots]')",
              file=sys.stderr)
    if args.video:
        require_extra(("imageio", "imageio_ffmpeg"), "plots", "--video")
    folder = ResultFolder(out, force=args.force, fresh=args.out is None)
    shipped = shipped_policies()
    imported = [_name(c) for c in args.controllers.split(",") if ":" in c]
    for path in imported:
        try:
            scara_baselines.make(path)
        except ValueError as exc:
            raise InputError(f"--controllers: {exc}") from None
    controllers = _select(args.controllers, scara_baselines.names() + list(shipped) + imported, "controller",
                          "--controllers", also=list(scara_baselines.LEARNED))
    iks = _select(args.ik, list(ALGORITHMS), "IK algorithm", "--ik")
    scenarios = _select(args.scenarios, list(SCENARIOS), "scenario", "--scenarios")
    folder.check()
    user = user_path(args.path, scenarios, args.drive) if args.path is not None else None
    paths = _once_each([str(shipped[c]) for c in controllers if c in shipped] + list(args.policy))
    # a method may take the name of a shipped policy that does not run on its own (its seeds are the method's runs)
    methods = parse_methods(args.method, paths, set(scara_baselines.names()) | {c for c in controllers if c in shipped})
    runs = [p for method in methods.values() for p in method]
    env = policy_env(args)
    for p in paths + runs:
        check_policy(p, args.trust_pickle, env if _bare_zip(p) else None)
    if env is not None and not any(_bare_zip(p) for p in paths + runs):
        raise InputError("--env-id / --env-kwargs are for SB3 .zip policies, and no --policy is one (a policy or run "
                         "folder records its own env)")
    controllers = [c for c in controllers if c not in shipped]
    jobs = build_jobs(controllers, iks, scenarios, paths + runs, args.seeds, args.trust_pickle, env, args.drive,
                      user, args.commission)
    if not jobs:
        raise InputError("nothing to run (no controller, IK algorithm or policy selected)")
    labels = policy_labels(paths, set(scara_baselines.names()) | set(methods))
    labels.update(method_labels(methods))
    return Plan(jobs, labels, folder, list(controllers) if args.video else [],
                methods)


def user_path(file: str, scenarios: list[str], drive: str | None = None) -> str:
    """The --path file as an absolute path, checked: read as data by :func:`scara_gym.load_path` (its errors name
    the file and the bad entry), and each scenario's env built once on it (a scenario that draws its own paths, or
    whose pick and place points the path lacks, is refused); InputError otherwise."""
    if not file.strip():
        raise InputError("--path must name a TOML path file, got an empty name")
    resolved = str(Path(file).resolve())
    try:
        scara_gym.load_path(resolved)
    except ValueError as exc:
        raise InputError(f"--path: {exc}") from None
    for scenario in scenarios:
        try:
            run = jobs_for(scenario, 1, drive, resolved)[0]
            gym.make(scara_gym.ENV_ID, **run["env"]).close()
        except ValueError as exc:
            raise InputError(f"--path {file}: {exc}" if str(exc).startswith("scenario") else
                             f"--path {file}: scenario {scenario}: {exc}") from None
    return resolved


def parse_methods(specs: list[str], policies: list[str], taken: set[str]) -> dict[str, list[str]]:
    """``--method NAME=PATH,PATH,...`` options as {name: [path, ...]}, checked: a name of letters, digits and
    ``_.+-``, not a controller's or another method's; at least one path; no policy given twice (in one method, two
    methods or a method and --policy: a run belongs to one method). InputError otherwise; rliable must be installed."""
    methods: dict[str, list[str]] = {}
    given = {Path(p).resolve(): "a --policy or a shipped policy in --controllers" for p in policies}
    for spec in specs:
        name, sep, rest = spec.partition("=")
        name = name.strip()
        paths = [p.strip() for p in rest.split(",") if p.strip()]
        if not sep or not re.fullmatch(r"[\w.+-]+", name) or not paths:
            raise InputError(f"--method {spec!r}: expected NAME=PATH[,PATH...] (NAME of letters, digits, _.+-)")
        if name in taken or name in methods:
            raise InputError(f"--method {name}: the name is taken (a controller or another --method)")
        for p in paths:
            if Path(p).resolve() in given:
                raise InputError(f"--method {name}: {p} is already {given[Path(p).resolve()]}; a run belongs to "
                                 "one method")
            given[Path(p).resolve()] = f"a run of --method {name}"
        methods[name] = paths
    if methods and not statistics.available():
        raise InputError(f"--method needs rliable for its statistics: {statistics.INSTALL}")
    return methods


def method_labels(methods: dict[str, list[str]]) -> dict[str, str]:
    """The row label of each run of a method: ``NAME[k]``, k = 0, 1, ... in the order given."""
    return {p: f"{name}[{k}]" for name, paths in methods.items() for k, p in enumerate(paths)}


def method_of_run(methods: dict[str, list[str]], path: str) -> dict[str, Any]:
    """{"method", "run"} of a --method run's policy path (added to its metric rows), {} for any other job."""
    return next(({"method": name, "run": paths.index(path)} for name, paths in methods.items() if path in paths), {})


def write_results(folder: Path, summary: dict, logs: dict, args: argparse.Namespace, elapsed: float,
                  videos: Sequence[Recording] = ()) -> None:
    """metrics.json and metrics.csv (a row per run), report.md (the tables, the videos, the figures) into folder."""
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "metrics.json", "w") as f:
        json.dump({"scenarios": summary["scenarios"], "ik": summary["ik"],
                   "statistics": summary.get("statistics", {}), "elapsed_s": elapsed, "args": vars(args)}, f,
                  indent=1, default=float)
    write_csv(folder / "metrics.csv", summary)
    (folder / "report.md").write_text("\n".join(report_lines(folder, summary, args, elapsed, videos)) + "\n")


def write_csv(path: Path, summary: dict) -> None:
    """One row per run (controllers and policies of every scenario, then the IK algorithms); lists left out, a
    condition as ``payload_mass=2.0``."""
    rows = [dict(m, kind="controller", condition=condition_label(m.get("condition", {})))
            for ms in summary["scenarios"].values() for m in ms]
    rows += [dict(m, kind="ik", scenario="report") for m in summary["ik"]]
    keys = sorted({k for r in rows for k in r if not isinstance(r[k], list | dict)})
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


def report_lines(folder: Path, summary: dict, args: argparse.Namespace, elapsed: float,
                 videos: Sequence[Recording]) -> list[str]:
    """report.md: a table per scenario, the IK table, the videos (relative links) and the figures in ``folder``."""
    where = "on Ray" if getattr(args, "ray", None) is not None else f"{args.workers} worker(s)"
    md = ["# scara-eval report", "", f"Wall time {elapsed:.1f} s, {where}.", ""]
    md += statistics_lines(summary.get("statistics", {}), folder)
    for scenario, ms in summary["scenarios"].items():
        md += [f"## Scenario `{scenario}`", "", describe(scenario, getattr(args, "path", None)) + ".", "",
               scenario_table(ms), ""]
    if summary["ik"]:
        md += ["## IK algorithms (report's path, 50 s)", "", table(summary["ik"], IK_COLUMNS), ""]
    if videos:
        md += ["## Videos", ""] + [f"- [{v.path.name}]({v.path.name}): {v.timing()}"
                                   for v in videos] + [""]
    if args.figures:
        md += ["## Figures", ""] + [f"![{p.stem}]({p.name})" for p in sorted(folder.glob("*.png"))
                                    if not p.name.startswith(STATISTICS_PREFIX)]
    return md


#: The interval figure of a scenario's statistics (shown in its section of report.md, not under Figures).
STATISTICS_PREFIX = "statistics_"
STATISTICS_FIGURE = STATISTICS_PREFIX + "{scenario}.png"


def statistics_lines(by_scenario: dict[str, dict], folder: Path) -> list[str]:
    """report.md's first section, the statistics over runs × tasks: per scenario that has them what they aggregate,
    the method table, the probability of improvement and the interval figure (if it was drawn); nothing without."""
    md = ["## Statistics over seeds", ""] if by_scenario else []
    for scenario, stats in by_scenario.items():
        figure = STATISTICS_FIGURE.format(scenario=scenario)
        md += [f"### `{scenario}`: runs × tasks", "", statistics.describe(stats), "", statistics.method_table(stats),
               ""]
        if stats["probability_of_improvement"]:
            md += [statistics.improvement_table(stats), ""]
        md += [f"![{Path(figure).stem}]({figure})", ""] if (folder / figure).is_file() else []
    return md


def add_statistics(summary: dict, plan: Plan) -> None:
    """summary["statistics"]: per scenario of several tasks its statistics over runs × tasks (scara_evals.statistics;
    the --method methods first). Without rliable (and without --method, which needs it) they are left out, with a
    note."""
    rows = summary["scenarios"]
    wanted = [s for s, ms in rows.items() if len({statistics.task_key(m) for m in ms}) > 1]
    if wanted and not statistics.available():
        print(f"scara-eval: note: no statistics over seeds for {', '.join(wanted)} without rliable "
              f"({statistics.INSTALL})", file=sys.stderr)
        wanted = []
    if plan.methods and not wanted:
        print("scara-eval: note: --method: no scenario of several tasks, so no statistics over seeds (use "
              "--scenarios random, sweep or --seeds N)", file=sys.stderr)
    found = {s: statistics.scenario_statistics(rows[s], list(plan.methods)) for s in wanted}
    summary["statistics"] = {s: v for s, v in found.items() if v is not None}


def statistics_figures(folder: Path, summary: dict) -> list[tuple[str, tuple]]:
    """The interval figure of each scenario with statistics into ``folder``, as :func:`draw` tasks."""
    return [("interval_estimates", (stats, f"{scenario}: {SCENARIOS[scenario].description}",
                                    folder / STATISTICS_FIGURE.format(scenario=scenario)))
            for scenario, stats in summary.get("statistics", {}).items()]


#: The longest stem a label gives a file name (a file name may hold 255 bytes; prefixes and suffixes come on top).
MAX_STEM = 80


def _file_name(label: str) -> str:
    """A row label as part of a file name: its word characters, and where that changed or shortened it, a hash of
    the whole label (a policy's label may hold "/" or spaces, and "p x" and "p_x" must not share a file)."""
    stem = re.sub(r"[^\w.-]+", "_", label)
    if stem == label and len(stem.encode()) <= MAX_STEM:
        return stem
    digest = hashlib.sha256(label.encode()).hexdigest()[:8]
    return f"{stem.encode()[:MAX_STEM].decode(errors='ignore')}-{digest}"


def make_figures(folder: Path, summary: dict, logs: dict, workers: int = 1) -> None:
    """Every figure the kept logs allow, into ``folder`` (the list: docs/evals.md), drawn by ``workers``
    processes (the figures are independent; each is written by the process that draws it)."""
    with _pool(workers) as pool:
        figures = Figures(folder, pool)
        for key, log in logs.items():
            figures.add(key, log)
        figures.finish(summary, logs)


@contextmanager
def _pool(workers: int) -> Iterator[ProcessPoolExecutor | None]:
    """A pool of ``workers`` processes for the runs and the figures (None for one: everything here); what is still
    queued when the block ends by an exception is cancelled."""
    if workers <= 1:
        yield None
        return
    pool = worker_pool(workers)
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


class Figures:
    """The figures of a run into ``folder``: each run's own as its log arrives — queued on ``pool`` behind the runs
    not yet started, so they fill the workers' idle tail — and the comparisons after the last (:meth:`finish`).
    Without a pool they are drawn here."""

    def __init__(self, folder: Path, pool: ProcessPoolExecutor | None) -> None:
        self.folder, self.pool = folder, pool
        self.pending: list[Future] = []

    def add(self, key: tuple[str, str], log: dict) -> None:
        """The figures of one run's log (``key``: (scenario or "ik", row label))."""
        for task in own_figures(self.folder, key, log):
            self._draw(task)

    def finish(self, summary: dict, logs: dict) -> None:
        """The comparison figures; then wait for every figure (raises the first failure)."""
        for task in comparison_figures(self.folder, summary, logs) + statistics_figures(self.folder, summary):
            self._draw(task)
        for fut in self.pending:
            fut.result()

    def _draw(self, task: tuple[str, tuple]) -> None:
        if self.pool is None:
            draw(task)
        else:
            self.pending.append(self.pool.submit(draw, task))


def draw(task: tuple[str, tuple]) -> None:
    """Draw one figure: (the name of a :mod:`scara_evals.plots` function, its arguments)."""
    from scara_evals import plots

    name, args = task
    getattr(plots, name)(*args)


def own_figures(folder: Path, key: tuple[str, str], log: dict) -> list[tuple[str, tuple]]:
    """The figures of one run, as :func:`draw` tasks: a controller or policy on the report path (its figure, the
    robust controllers' phase plane, the adaptive π̂), an IK algorithm's figure; none for other scenarios."""
    kind, name = key
    if kind == "ik":
        return [("ik_figure", (name, log, folder / f"ik_{name}.png"))]
    if kind != "report":
        return []
    stem = _file_name(name)
    tasks: list[tuple[str, tuple]] = [("controller_figure", (name, log, folder / f"controller_{stem}.png"))]
    if "phase_plane" in log:
        tasks.append(("phase_plane", (name, log["phase_plane"], folder / f"robust_phase_{stem}.png")))
    if "pi_hat" in log["internal"]:
        tasks.append(("parameter_estimates", (name, log, folder / f"pi_hat_{stem}.png")))
    return tasks


def comparison_figures(folder: Path, summary: dict, logs: dict) -> list[tuple[str, tuple]]:
    """The figures over several runs, as :func:`draw` tasks: the J† paths and the manipulability along the path,
    the report path's errors side by side, the payload sweep, and the manipulability ellipsoids."""
    keys = sorted(logs)  # by name: the same colours and order in every run
    report_logs = {name: logs[(scenario, name)] for scenario, name in keys if scenario == "report"}
    tasks = ik_comparisons(folder, {name: logs[(kind, name)] for kind, name in keys if kind == "ik"})
    if report_logs:
        tasks.append(("error_comparison", (report_logs, folder / "compare_error.png")))
    if "sweep" in summary["scenarios"]:
        tasks.append(("payload_sweep", (mean_over_seeds(summary["scenarios"]["sweep"]),
                                        folder / "compare_payload_sweep.png")))
    tasks.append(("manipulability_ellipsoids", (folder / "manipulability.png",)))
    return tasks


def ik_comparisons(folder: Path, ik_logs: dict[str, dict]) -> list[tuple[str, tuple]]:
    """The J† paths and the manipulability along the path, if those IK algorithms ran."""
    pinvs = {name: ik_logs[name] for name in ("clik_pinv", "clik_pinv_k0") if name in ik_logs}
    tasks: list[tuple[str, tuple]] = []
    if pinvs:
        tasks.append(("pinv_path_planes", (pinvs, folder / "ik_pinv_path.png")))
    if pinvs and "clik_inverse" in ik_logs:
        tasks.append(("manipulability_along_path", (ik_logs["clik_inverse"], pinvs, folder / "ik_manipulability.png")))
    return tasks


#: The env and file settings of ``--video``: 25 fps at a 40 ms control period, a frame per step (real time).
VIDEO: dict[str, Any] = {"env": {"control_dt": 0.04, "width": 640, "height": 480}, "fps": 25, "max_frames": 2000}


def make_videos(folder: Path, controllers: list[str]) -> list[Recording]:
    """An MP4 of each controller on the report path into ``folder``; prints how long each plays and what simulated
    time it shows."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import gymnasium as gym
    import numpy as np

    from scara_gym.rendering import record

    zero = np.zeros(4, dtype=np.float32)
    recordings = []
    for name in controllers:
        ctrl = scara_baselines.make(name)
        env = gym.make("Scara-Track-v0", inner_controller=ctrl, render_mode="rgb_array", **VIDEO["env"])
        try:
            recordings.append(record(env, lambda obs, info: zero, folder / f"video_{_file_name(name)}.mp4",
                                     fps=VIDEO["fps"], max_frames=VIDEO["max_frames"]))
        finally:
            env.close()
        print(f"scara-eval: video {recordings[-1].describe()}")
    return recordings


def _progress_bar(total: int, quiet: bool):
    if quiet:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(total=total, desc="scara-eval", unit="run", file=sys.stderr)


def collect(plan: Plan, workers: int, quiet: bool, ray: str | None = None, pool: ProcessPoolExecutor | None = None,
            on_log: Callable[[tuple[str, str], dict], None] | None = None) -> tuple[list[dict], dict]:
    """Run the jobs (``ray``: on the Ray cluster of that address, "" for ray.init()'s; None: ``workers``
    processes, ``pool``'s if given); their results (policies under their row labels) and the logs kept for the
    figures, each also handed to ``on_log`` as it arrives."""
    if ray is not None:
        from scara_evals.on_ray import run_jobs_on_ray

        with connected(ray):
            return _collected(plan, quiet, lambda progress: run_jobs_on_ray(plan.jobs, progress), on_log)
    return _collected(plan, quiet, lambda progress: run_jobs(plan.jobs, workers, progress=progress, pool=pool),
                      on_log)


def _collected(plan: Plan, quiet: bool, results_of, on_log=None) -> tuple[list[dict], dict]:
    results, logs = [], {}
    bar = _progress_bar(len(plan.jobs), quiet)
    try:
        for r in results_of(bar.update if bar else None):
            label = plan.labels[r["job"].name] if r["job"].kind == "policy" else r["job"].label
            if r["job"].kind == "policy":
                r["metrics"]["name"] = label
                r["metrics"].update(method_of_run(plan.methods, r["job"].name))
            results.append(r)
            if r["log"] is not None:  # IK logs apart: a policy's label may be an IK algorithm's name
                key = ("ik" if r["job"].kind == "ik" else r["job"].scenario, label)
                logs[key] = r["log"]
                if on_log:
                    on_log(key, r["log"])
    finally:
        if bar:
            bar.close()
    return results, logs


class Workers:
    """The worker processes started after this object (the pool's), not those of a program that calls main()."""

    def __init__(self) -> None:
        self.before = set(multiprocessing.active_children())

    def end(self, wait: float = 0.0) -> None:
        """Terminate them; with ``wait``, give them that long, then kill what is left."""
        children = [p for p in multiprocessing.active_children() if p not in self.before]
        for p in children:
            p.terminate()
        for p in children if wait else []:
            p.join(wait)
            if p.is_alive():
                p.kill()
                p.join(1.0)


def execute(plan: Plan, args: argparse.Namespace, stop: StopSignals) -> tuple[dict, float]:
    """Claim the output folder, run the jobs, write the results aside and commit them; (summary, the runs' wall
    time [s]: with a pool the figures drawn beside them included, without one (1 worker, Ray) none; the figures
    after the last run and the videos never)."""
    t0 = time.perf_counter()
    plan.folder.claim()
    for line in plan.folder.recovered:
        print(f"scara-eval: note: {line}", file=sys.stderr)
    for p in plan.folder.stale:
        print(f"scara-eval: note: {p} was left by a run that was killed (SIGKILL, power loss); no run uses it, "
              "remove it", file=sys.stderr)
    tmp = plan.folder.tmp
    assert tmp is not None, "made by claim()"
    with _pool(args.workers if args.ray is None else 1) as pool:
        # with a pool, each run's figures are drawn as its log arrives, beside the runs still going
        figures = Figures(tmp, pool) if args.figures and pool else None
        results, logs = collect(plan, args.workers, args.quiet, args.ray, pool, figures.add if figures else None)
        summary = summarise(results, [j.scenario for j in plan.jobs if j.kind != "ik"])
        add_statistics(summary, plan)
        elapsed = time.perf_counter() - t0
        if figures:
            figures.finish(summary, logs)
        elif args.figures:
            make_figures(tmp, summary, logs, args.workers)
    videos = make_videos(tmp, plan.video) if plan.video else []
    write_results(tmp, summary, logs, args, elapsed, videos)
    stop.set_mode("hold")  # from here a signal waits: the rename below is the last step
    plan.folder.commit({"tool": "scara-eval", "pid": os.getpid(), "host": socket.gethostname(),
                        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "elapsed_s": elapsed, "argv": sys.argv,
                        "args": vars(args)})
    return summary, elapsed


def describe(scenario: str, path: str | None = None) -> str:
    """A scenario's description; with a --path file, which path its runs took."""
    text = SCENARIOS[scenario].description
    return text if path is None else f"{text} -- on the path of {path} instead of the report's"


def print_tables(summary: dict, path: str | None = None) -> None:
    for scenario, ms in summary["scenarios"].items():
        print(f"\n== {scenario}: {describe(scenario, path)}")
        print(scenario_table(ms, markdown=False))
        if scenario in summary.get("statistics", {}):
            print(f"\n{scenario}: {statistics.describe(summary['statistics'][scenario])}")
            print(statistics.method_table(summary["statistics"][scenario], markdown=False))
    if summary["ik"]:
        print("\n== IK algorithms on the report's path (50 s)")
        print(table(summary["ik"], IK_COLUMNS, markdown=False))


def _discard(plan: Plan | None) -> None:
    if plan is not None:
        plan.folder.discard()


def main(argv: list[str] | None = None) -> int:
    """Exit codes: 0 done; 1 bad input, a refused output folder or a failed run; 2 a malformed option (argparse);
    130 interrupted by Ctrl-C (SIGINT), 143 by SIGTERM, 129 by SIGHUP -- each time with nothing left behind."""
    args = parse_args(argv)
    plan, workers, t0 = None, Workers(), time.perf_counter()
    with StopSignals(on_raise=workers.end) as stop:
        try:
            plan = prepare(args)
            summary, elapsed = execute(plan, args, stop)
        except KeyboardInterrupt as caught:
            exc = stop.as_interrupted(caught)  # (under --ray: Ray's own KeyboardInterrupt for our signal)
            stop.set_mode("hold")
            _discard(plan)
            workers.end(wait=3.0)
            print(f"scara-eval: interrupted ({exc}); no results written", file=sys.stderr)
            return exc.exit_code
        except (ValueError, OSError) as exc:  # InputError: bad input or a refused folder; or a job that failed
            _discard(plan)
            print(f"scara-eval: {exc}", file=sys.stderr)
            return 1
        except BaseException:
            _discard(plan)
            raise
    print_tables(summary, args.path)
    print(f"\nresults in {plan.folder.out}/ ({time.perf_counter() - t0:.1f} s wall; the runs {elapsed:.1f} s)")
    if stop.signum:
        print(f"scara-eval: interrupted (signal {stop.signum}) after the results were written", file=sys.stderr)
    return stop.exit_code


if __name__ == "__main__":
    sys.exit(main())
