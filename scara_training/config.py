"""The settings of a training run: one frozen, typed :class:`TrainConfig`, each field with its default, its docstring
and its bound.

``scara-train`` builds it in three layers, each over the one before: the defaults here, a ``--config FILE`` (TOML or
YAML, the field names as keys), then the command-line options: one per field, named after it (``--learning-rate 1e-4``,
``--net 64,64``, ``--payload-range 0,6``, ``--quick-eval`` / ``--no-quick-eval``). A run writes its config whole to
``config.json`` (:meth:`TrainConfig.to_dict`); ``--resume`` reads it back (:meth:`TrainConfig.from_run`).
``scara-train --print-config`` writes it as a TOML file to start from (:meth:`TrainConfig.to_toml`).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import os
import re
import textwrap
import types
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, get_args, get_origin, get_type_hints

import scara_baselines
from scara_gym import files
from scara_gym.bounds import BOUNDS as ENV_BOUNDS
from scara_gym.bounds import Bound as EnvBound
from scara_gym.disturbances import MAX_TORQUE_DELAY
from scara_gym.drive import PRESETS, RANGE_PRESETS, RANGES
from scara_gym.env import substeps
from scara_gym.mjcf import PHYSICS_DT
from scara_policies.features import CONTROL_DT, MAX_HISTORY
from scara_policies.loading import ALGORITHMS
from scara_policies.policy import MAX_LAYER_SIZE, MAX_LAYERS
from scara_policies.residual_env import (
    BASE_CONTROLLER,
    NO_BASE,
    POSITION_SCALE,
    RESIDUAL_SCALE,
    TRAINING_POOL,
    TRAINING_TASK,
)

ALGOS = tuple(ALGORITHMS)
BASES = (*scara_baselines.known(), NO_BASE)
DRIVES = tuple(PRESETS)


@dataclass(frozen=True)
class Range:
    """[low, high] of a number (``low_open``: low itself excluded), its unit and why: a row of the table of bounds
    (docs/reliability.md#bounds). High is finite, so NaN, inf and an int beyond a float all fall outside."""

    low: float
    high: float
    unit: str
    why: str
    low_open: bool = False

    def holds(self, x: float) -> bool:
        """Whether the number ``x`` lies in the range (comparisons only: no float() of a huge int)."""
        return bool((x > self.low if self.low_open else x >= self.low) and x <= self.high)

    def text(self) -> str:
        return f"{'(' if self.low_open else '['}{number_text(self.low)}, {number_text(self.high)}]"

    def words(self, whole: bool = False) -> str:
        """The range as the messages say it: ``a whole number in [1, 10**4]``, ``a number in (0, 1024]``."""
        return f"{'a whole number' if whole else 'a number'} in {self.text()}"

    def checked(self, value: Any, name: str, whole: bool = False) -> int | float:
        """``value`` as an int (``whole``) or a float inside the range; ValueError naming ``name``, the range, its
        unit and why otherwise (a bool, a string, NaN, ±inf, an int beyond a float, a fraction for ``whole``)."""
        try:
            x = as_type(int if whole else float, value)
            ok = self.holds(x)
        except (TypeError, OverflowError):  # (not of the type; an int beyond a float)
            ok = False
        if not ok:
            raise ValueError(f"{name} must be {self.words(whole)} ({self.unit}: {self.why}), got {value!r}")
        return x

    @classmethod
    def of(cls, bound: EnvBound) -> Range:
        """The range of a row of the env's table (scara_gym.bounds): a setting that is that kwarg."""
        return cls(bound.low, bound.high, bound.unit, bound.why, bound.low_open)


def number_text(x: float) -> str:
    """A bound as the docs and messages write it: ``2**32 - 1``, ``10**9``, ``0.05``."""
    if isinstance(x, int) and x > 2**16 and (x + 1) & x == 0:
        return f"2**{x.bit_length()} - 1"
    if isinstance(x, int) and x >= 10**4 and str(x).rstrip("0") == "1":
        return f"10**{len(str(x)) - 1}"
    return f"{x:g}"


@dataclass(frozen=True)
class Bound:
    """What a setting's value must satisfy: a test, the words the messages say it in and, for a number (or a list
    of numbers), the :class:`Range` it (each of them) lies in."""

    test: Callable[[Any], bool]
    words: str
    range: Range | None = None
    only_range: bool = False  #: every number of ``range`` passes ``test`` (no other rule): an interval of numbers


def within(r: Range, also: Callable[[Any], bool] | None = None, words: str | None = None) -> Bound:
    """The bound of a number in ``r`` (and passing ``also``), said as ``words`` (default: in [low, high])."""
    return Bound(lambda v: r.holds(v) and (also is None or also(v)), words or f"in {r.text()}", r,
                 only_range=also is None)


def each_within(r: Range, what: str, also: Callable[[Any], bool] | None = None) -> Bound:
    """The bound of a list whose every number lies in ``r`` (and which passes ``also``): ``what`` says the list."""
    return Bound(lambda v: all(r.holds(x) for x in v) and (also is None or also(v)), f"{what} each in {r.text()}", r)


MAX_STEPS = 10**9  #: the most env steps a setting may count (steps, learning_starts, the every-N): 116 days at 10 ms
MAX_SEED = 2**32 - 1  #: seeds: numpy's and torch's 32-bit seed
MAX_ENVS = 64  #: training envs (worker processes, or the arms of one vector env)
MAX_PATHS = 10_000  #: seeded random paths of the training pool or of an evaluation
MAX_BUFFER = 10**7  #: replay buffer [transitions]: SB3 allocates it whole (2.9 GB at 10**7, 58 MB at the default)
MAX_GRADIENT_STEPS = 10_000  #: gradient steps of an update
MAX_THREADS = 1024  #: torch's intra-op threads
MAX_LEARNING_RATE = 1.0  #: Adam's step size: beyond 1 no training converges

STEPS = Range(1, MAX_STEPS, "env steps", "a billion control periods: 116 days of robot time at 10 ms")
SEEDS = Range(0, MAX_SEED, "1", "a 32-bit seed (numpy, torch)")
PATHS = Range(1, MAX_PATHS, "paths", "each path is built when the run starts")
AT_LEAST_0_STEPS = dataclasses.replace(STEPS, low=0)
BUFFER = Range(1, MAX_BUFFER, "transitions", "SB3 allocates the buffer whole: 2.9 GB at 10**7")
LAYER_SIZES = Range(1, MAX_LAYER_SIZE, "units", "a hidden layer's width (a policy file's bound)")
FRACTION_RANGE = Range(0, 1, "1", "a fraction")
WHOLE_STEPS = within(dataclasses.replace(Range.of(ENV_BOUNDS["control_dt"]), unit="s"), lambda v: _whole_steps(v),
                     f"in {Range.of(ENV_BOUNDS['control_dt']).text()} and a whole multiple of the physics step "
                     f"{PHYSICS_DT} s")
DELAY_RANGE = Range(0, MAX_TORQUE_DELAY, "s", "the disturbance's longest transport delay (50 physics steps)")
DELAY = within(DELAY_RANGE, lambda v: v == 0 or _whole_steps(v),
               f"in {DELAY_RANGE.text()} and a whole multiple of the physics step {PHYSICS_DT} s (0: none)")


def _whole_steps(value: float) -> bool:
    try:
        substeps(value)
    except ValueError:
        return False
    return True


def setting(default: Any, doc: str, bound: Bound | None = None, metavar: str | None = None) -> Any:
    """A field of :class:`TrainConfig`: its default, its docstring (its option's help, the docs' table), its bound
    (None: any value of its type) and the name of its option's value (None: its type's)."""
    return field(default=default, metadata={"doc": doc, "bound": bound, "metavar": metavar})


@dataclass(frozen=True)
class TrainConfig:
    """Every setting of a training run (config.json holds them all, in this order). The defaults are the shipped
    method's settings (configs/residual_adaptive.toml restates them). Checked when it is made: a ValueError names
    the first bad field, its option and its bound. An int is taken for a float, a list for a tuple."""

    algo: str = setting("sac", "the stable-baselines3 algorithm",
                        Bound(lambda v: v in ALGOS, "one of " + ", ".join(ALGOS)), metavar="|".join(ALGOS))
    steps: int = setting(20_000, "total env steps of the run (control_dt each); with --resume the new total "
                         "(default there: the run's own target)", within(STEPS))
    seed: int = setting(0, "seed of the model and of the training envs (env r is reset with seed·1000 + r)",
                        within(SEEDS))
    n_envs: int = setting(1, "parallel training envs (worker processes when more than one; with vector_env the "
                          "arms of one vector env)",
                          within(Range(1, MAX_ENVS, "envs", "a process (or an arm of one vector env) each")))
    vector_env: bool = setting(False, "step the n_envs training envs as the arms of one native vector env in this "
                               "process (scara_training.vec_env) instead of worker processes")
    window: float = setting(TRAINING_TASK["window"],
                            "length of a training episode [s]: a window of a path from a random time",
                            within(Range.of(ENV_BOUNDS["window"])))
    payload_range: tuple[float, float] = setting(
        TRAINING_POOL["payload_range"], "payload of a training episode that has one [kg]: uniform in [lo, hi]",
        each_within(Range.of(ENV_BOUNDS["payload_range"]), "[lo, hi] with lo <= hi,", lambda v: v[0] <= v[1]),
        metavar="LO,HI")
    n_train_paths: int = setting(TRAINING_POOL["n_paths"],
                                 "seeded random paths in the training pool (the report's path is drawn in a "
                                 "quarter of the episodes besides)", within(PATHS))
    zero_payload_fraction: float = setting(TRAINING_POOL["zero_payload_fraction"],
                                           "fraction of the training episodes without payload",
                                           within(FRACTION_RANGE))
    train_path_seed: int = setting(TRAINING_POOL["path_seed"], "seed of the training pool's random paths",
                                   within(SEEDS))
    eval_every: int = setting(5_000, "env steps between evaluations (each one is checkpointed)",
                             within(STEPS))
    eval_paths: int = setting(3, "held-out random paths of an evaluation besides the report scenario (whole paths, "
                              "payloads uniform in [1, 5] kg)",
                              within(dataclasses.replace(PATHS, low=0)))
    eval_path_seed: int = setting(5000, "seed of the held-out paths and their payloads",
                                  within(SEEDS))
    checkpoint_every: int = setting(5_000, "env steps between checkpoints", within(STEPS))
    net: tuple[int, ...] = setting((64, 64), "hidden layer sizes of the actor and critic MLPs",
                                   each_within(LAYER_SIZES, f"a list of 1 to {MAX_LAYERS} layer sizes",
                                               lambda v: 1 <= len(v) <= MAX_LAYERS), metavar="N,N,...")
    learning_rate: float = setting(3e-4, "learning rate of the Adam optimisers",
                                   within(Range(0, MAX_LEARNING_RATE, "1", "Adam's step size: beyond 1 no "
                                                "training converges", low_open=True)))
    batch_size: int = setting(256, "minibatch of a gradient step [transitions] (SAC, TD3; PPO uses 64)",
                         within(dataclasses.replace(BUFFER, why="at most a replay buffer")))
    gamma: float = setting(0.95, "discount per env step (0.95 at 10 ms: a 0.2 s horizon)",
                           within(dataclasses.replace(FRACTION_RANGE, why="a discount")))
    learning_starts: int = setting(2_000, "env steps of random actions before the first update (SAC, TD3); with "
                                   "init set on the command line or in a config file the default is 0",
                                   within(AT_LEAST_0_STEPS))
    buffer_size: int = setting(200_000, "replay buffer [transitions] (SAC, TD3)", within(BUFFER))
    control_dt: float = setting(CONTROL_DT, "the policy's period [s] (a whole multiple of the 1 ms physics step)",
                                WHOLE_STEPS)
    position_scale: float = setting(TRAINING_TASK["position_scale"],
                                    "σ_p of the training reward's position term exp(-‖e_p‖/σ_p) [m]",
                                    within(Range.of(ENV_BOUNDS["position_scale"])))
    init: str | None = setting(None, "start from this run folder's best model (fine-tuning; fresh replay buffer), "
                               "or from an SB3 .zip with --trust-pickle; unset: a new model (the zero residual)",
                               metavar="RUN")
    eval_at_start: bool = setting(True, "evaluate the new model at step 0 too (for a residual: the base controller "
                                  "itself), so that the best model is never worse than it on the evaluation paths")
    keep_evaluated: bool = setting(False, "also keep each evaluated model's safe files (policy.json, "
                                   "policy.safetensors) in evaluated/step-N/: its learning curve on other robots "
                                   "(tools/seed_curves.py --drives)")
    train_torque_delay: float = setting(TRAINING_TASK["torque_delay"],
                                        "transport delay on the torque in the training envs [s] (the "
                                        "policy file does not record it: it is the training's, not the task's)",
                                        DELAY)
    eval_torque_delay: float = setting(0.003, "if > 0, every evaluation also runs the report scenario with this "
                                       "transport delay on the torque [s] (`latency`), in the mean that keeps the "
                                       "best model: a model that breaks under the delay is not kept", DELAY)
    quick_eval: bool = setting(False, "evaluate on a 1 s window of the report scenario only (smoke tests)")
    residual_scale: tuple[float, float, float, float] = setting(
        RESIDUAL_SCALE, "ρ: the torque a unit action adds, as a fraction of each joint's effort limit (the residual "
        "env's residual_scale; residual bases only)",
        each_within(Range.of(ENV_BOUNDS["residual_scale"]), "four numbers"), metavar="R1,R2,R3,R4")
    history: int = setting(TRAINING_TASK["history"],
                           "past control periods the residual features hold (12 numbers each: the error, joint "
                           "error and joint velocity error of that period); 0: none, as the first version",
                           within(Range(0, MAX_HISTORY, "control periods", "the features hold 12 numbers a period")))
    train_freq: int = setting(1, "env steps (of each env) between two updates (SAC, TD3)",
                           within(STEPS))
    gradient_steps: int = setting(1, "gradient steps of an update (SAC, TD3): with train_freq and n_envs the "
                                  "update-to-data ratio, gradient_steps / (train_freq · n_envs)",
                                  within(Range(1, MAX_GRADIENT_STEPS, "updates",
                                               "each a gradient step on a minibatch")))
    torch_threads: int = setting(1, "torch's intra-op threads (1 measured fastest here for these small nets: "
                                 "docs/training.md#speed); 0: torch's own default",
                                 within(Range(0, MAX_THREADS, "threads", "0: torch's own default")))
    base: str = setting(TRAINING_TASK["base"], "the controller the policy's residual is added to (Scara-Residual-v0's "
                        "base), or none: plain RL, torques directly (Scara-Track-v0 at control_dt)",
                        Bound(lambda v: v in BASES, "one of " + ", ".join(BASES)), metavar="NAME|none")
    drive: str = setting("ideal", "the robot's drive preset (scara_gym.drive.PRESETS): the training episodes' drive "
                         "unless drive_range is set, the evaluations' robot, and where a learned base's model is "
                         "identified", Bound(lambda v: v in DRIVES, "one of " + ", ".join(DRIVES)), metavar="PRESET")
    drive_range: str | None = setting(None, "a named range of drives (scara_gym.drive.RANGES) each training "
                                      "episode's drive is drawn from; none: the drive preset's own draws",
                                      Bound(lambda v: v is None or v in RANGES, "none or one of " + ", ".join(RANGES)),
                                      metavar="RANGE|none")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value, problem = conform(f, getattr(self, f.name))
            if problem:
                raise ValueError(f"{f.name} ({option(f.name)}) {problem}, got {getattr(self, f.name)!r}"
                                 f"{_type_note(f, getattr(self, f.name))}")
            object.__setattr__(self, f.name, value)
        if self.base == NO_BASE and self.residual_scale != RESIDUAL_SCALE:
            raise ValueError(f"residual_scale ({option('residual_scale')}) belongs to a residual base; with base none "
                             f"the policy's action is the torque itself, got {self.residual_scale!r}")
        if self.base == NO_BASE and self.history:
            raise ValueError(f"history ({option('history')}) belongs to the residual features; with base none the "
                             f"policy observes the track env's observation, got {self.history!r}")
        if self.drive_range is not None and RANGE_PRESETS[self.drive_range] != self.drive:
            raise ValueError(f"drive ({option('drive')}) must be the preset the drive range is drawn about "
                             f"({RANGE_PRESETS[self.drive_range]!r} for {self.drive_range}; the evaluations' robot "
                             f"and a learned base's identification), got {self.drive!r}")
        if int(round(self.window / self.control_dt)) < 1:  # scara_gym.episode.check_settings' rule, up front
            raise ValueError(f"window ({option('window')}) must hold at least one control period "
                             f"({self.control_dt} s), got {self.window!r}")

    @classmethod
    def from_dict(cls, values: Mapping[str, Any], source: str = "the config") -> TrainConfig:
        """The config of ``values`` (field names as keys, the defaults for the others); ValueError for a key that is
        not a field (with the known ones) or a bad value, the message starting with ``source``."""
        unknown = sorted(set(values) - set(NAMES))
        if unknown:
            raise ValueError(f"{source}: unknown settings {', '.join(unknown)}; known: {', '.join(NAMES)}")
        try:
            return cls(**values)
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from None

    @classmethod
    def from_run(cls, path: str | Path) -> TrainConfig:
        """The config of a run's ``config.json`` (a run of an older scara-train may lack the settings of
        :data:`LEGACY`: it trained with their values there); ValueError if it is not one."""
        path = Path(path)
        data = files.load_json(path, str(path))
        if not isinstance(data, dict):
            raise ValueError(f"{path} is damaged: not a JSON object")
        missing = [n for n in NAMES if n not in data and n not in LEGACY]
        if missing:
            raise ValueError(f"{path} is damaged: it lacks {', '.join(missing)}")
        return cls.from_dict({**{k: v for k, v in LEGACY.items() if k not in data}, **data}, source=str(path))

    def to_dict(self) -> dict[str, Any]:
        """Every field, as JSON data (tuples as lists): what config.json holds."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()}

    def to_toml(self) -> str:
        """The config as a TOML file ``--config`` reads back, each setting under its docstring (a setting that is
        None, which TOML cannot write, as a comment)."""
        lines = ["# scara-train --config FILE (TOML): every setting, each with its bound; an option given on the",
                 "# command line overrides the file. docs/training.md#configuration", ""]
        for f in dataclasses.fields(self):
            bound: Bound | None = f.metadata["bound"]
            doc = f.metadata["doc"] + (f"; must be {bound.words}" if bound else "")
            lines += textwrap.wrap(doc, 117, initial_indent="# ", subsequent_indent="# ")
            value = getattr(self, f.name)
            lines += [f"# {f.name} = ..." if value is None else f"{f.name} = {toml_value(value)}", ""]
        return "\n".join(lines).rstrip("\n") + "\n"


NAMES = tuple(f.name for f in dataclasses.fields(TrainConfig))
#: the settings a config.json of an older scara-train may lack, with the value its run trained with
LEGACY: Mapping[str, Any] = {"quick_eval": False, "init": None, "zero_payload_fraction": 0.0,
                             "position_scale": POSITION_SCALE, "control_dt": CONTROL_DT, "base": BASE_CONTROLLER,
                             "history": 0, "residual_scale": RESIDUAL_SCALE, "eval_at_start": False, "train_freq": 1,
                             "gradient_steps": 1, "torch_threads": 0, "eval_torque_delay": 0.0,
                             "train_torque_delay": 0.0, "drive": "ideal", "drive_range": None,
                             "vector_env": False, "keep_evaluated": False}


def option(name: str) -> str:
    """The command-line option of the setting ``name``."""
    return "--" + name.replace("_", "-")


@functools.cache
def hints() -> dict[str, Any]:
    """The type of every field of TrainConfig."""
    return get_type_hints(TrainConfig)


def _optional(hint: Any) -> Any | None:
    """X for a hint ``X | None``, else None."""
    if get_origin(hint) is types.UnionType and type(None) in get_args(hint):
        return next(a for a in get_args(hint) if a is not type(None))
    return None


def as_type(hint: Any, value: Any) -> Any:
    """``value`` as the type ``hint`` (an int as a float, a list as a tuple, a path as a str); TypeError if it is
    not of that type (a bool is no number)."""
    if hint is bool and isinstance(value, bool):
        return value
    if hint in (int, float) and isinstance(value, int | float) and not isinstance(value, bool):
        if hint is float or isinstance(value, int):
            return hint(value)
    if hint is str and isinstance(value, str | os.PathLike):
        return str(os.fspath(value))
    if (inner := _optional(hint)) is not None:
        return None if value is None else as_type(inner, value)
    if get_origin(hint) is tuple and isinstance(value, list | tuple):
        args = get_args(hint)
        kinds = [args[0]] * len(value) if args[-1] is Ellipsis else list(args)
        if len(kinds) == len(value):
            return tuple(as_type(k, v) for k, v in zip(kinds, value, strict=True))
    raise TypeError(type_words(hint))


def type_words(hint: Any) -> str:
    """The type ``hint`` in words."""
    if (inner := _optional(hint)) is not None:
        return f"{type_words(inner)} or none"
    if get_origin(hint) is tuple:
        args = get_args(hint)
        of = f"{type_words(args[0]).removeprefix('a ').removeprefix('an ')}s"
        return f"a list of {of}" if args[-1] is Ellipsis else f"a list of {len(args)} {of}"
    return {bool: "true or false", int: "an integer", float: "a number", str: "a string"}[hint]


def conform(f: dataclasses.Field, value: Any) -> tuple[Any, str]:
    """(``value`` as the type of field ``f``, "") if it is one and within the field's bound, else (``value``,
    "must be <the bound, or the type, in words>")."""
    hint, bound = hints()[f.name], f.metadata["bound"]
    try:
        value = as_type(hint, value)
        ok = bound is None or bool(bound.test(value))
    except (TypeError, OverflowError):  # (an int beyond a float for a float)
        ok = False
    return (value, "") if ok else (value, f"must be {bound.words if bound else type_words(hint)}")


def _type_note(f: dataclasses.Field, value: Any) -> str:
    """`` (not an integer)`` when ``value`` is not of the type of ``f`` but its bound was named."""
    try:
        as_type(hints()[f.name], value)
        return ""
    except OverflowError:  # an int beyond a float: a number, out of its bound
        return ""
    except TypeError:
        return f" (not {type_words(hints()[f.name])})" if f.metadata["bound"] is not None else ""


def toml_value(value: Any) -> str:
    """``value`` (a bool, number, string or tuple of them) in TOML."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # JSON's escapes are TOML basic-string escapes
    return "[" + ", ".join(toml_value(v) for v in value) + "]"


def text_form(value: Any) -> str:
    """``value`` as its command-line option takes it (``64,64``)."""
    if isinstance(value, tuple):
        return ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
    return "none" if value is None else str(value).lower() if isinstance(value, bool) else str(value)


def _yaml_loader() -> Any:
    """yaml.safe_load's loader without aliases or duplicate keys (:func:`scara_gym.files.strict_yaml_loader`),
    reading ``1e-4`` as a number as YAML 1.2 does (PyYAML's YAML 1.1 takes a float only with a dot: ``1.0e-4``)."""
    Loader = files.strict_yaml_loader()
    Loader.add_implicit_resolver("tag:yaml.org,2002:float",
                                 re.compile(r"^[-+]?[0-9][0-9_]*(\.[0-9_]*)?[eE][-+]?[0-9]+$"), list("-+0123456789"))
    return Loader


def read_file(path: str | Path) -> dict[str, Any]:
    """The settings of a config file, TOML (``.toml``) or YAML (``.yaml``, ``.yml``): one table of field names;
    ValueError naming ``--config FILE`` if it cannot be read, is malformed or is not a table."""
    path = Path(path)
    where = f"--config {path}"
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".yaml", ".yml"):
        raise ValueError(f"{where}: a config file is .toml, .yaml or .yml")
    text = files.read_text(path, where)
    data = files.parse_toml(text, where) if suffix == ".toml" else files.parse_yaml(text, where, _yaml_loader())
    if data is None:  # an empty YAML file
        data = {}
    if not isinstance(data, dict):
        raise ValueError(f"{where}: must be a table of settings (name = value), not a {type(data).__name__}")
    return {str(k): v for k, v in data.items()}


def layered(file_settings: Mapping[str, Any], options: Mapping[str, Any], source: str = "--config") -> TrainConfig:
    """The defaults, a config file's settings over them, the command-line options over those. With ``init`` set by
    either and ``learning_starts`` by neither, ``learning_starts`` is 0 (fine-tuning: no random warm-up); with
    ``base`` none and ``history`` set by neither, ``history`` is 0 (plain RL has no residual features).
    ValueError for a bad file setting (the message starting with ``source``), before anything else is looked at."""
    TrainConfig.from_dict(file_settings, source)  # the file alone: its errors name it
    merged = {**file_settings, **options}
    if merged.get("init") and "learning_starts" not in merged:
        merged["learning_starts"] = 0
    if merged.get("base") == NO_BASE and "history" not in merged:
        merged["history"] = 0
    return TrainConfig.from_dict(merged, source="the command line")


#: The algorithms that act at random for ``learning_starts`` steps before their first update (SB3's off-policy ones).
WARM_UP_ALGOS = ("sac", "td3")


def run_warnings(config: TrainConfig, done: int = 0) -> list[str]:
    """What a run of ``config`` from step ``done`` to ``config.steps`` will not do that one may expect of it, one
    sentence each: no update (``steps`` ≤ ``learning_starts``, SAC and TD3: SB3 updates once past it), no evaluation
    after step ``done`` (no multiple of ``eval_every`` in (done, steps]: the kept model is then the step-0 model, the
    best so far, or, never evaluated, the last one). ``scara-train`` prints them and runs (a smoke test may want it)."""
    out = []
    if config.algo in WARM_UP_ALGOS and config.steps <= config.learning_starts:
        out.append(f"--steps {config.steps} <= --learning-starts {config.learning_starts}: {config.algo} acts at "
                   "random throughout and makes no update, so the model stays the one it starts from")
    if config.steps // config.eval_every == done // config.eval_every:
        if done:
            kept = "the run's best so far"
        elif config.init or config.eval_at_start:
            kept = "the step-0 model (evaluated at the start), untrained"
        else:
            kept = "the last one, never evaluated"
        out.append(f"--steps {config.steps} < the next multiple of --eval-every {config.eval_every}: no evaluation "
                   f"{'in the new steps' if done else 'after step 0'}, so the kept model (model.zip, policy.*) is "
                   f"{kept}")
    return out


def _type_name(hint: Any) -> str:
    """The name argparse gives the type in "invalid <name> value: 'x'"."""
    return "list" if get_origin(hint) is tuple else (_optional(hint) or hint).__name__


def from_text(hint: Any, text: str) -> Any:
    """An option's ``text`` as the type ``hint`` (a tuple from ``a,b``); ValueError if it is not one."""
    if get_origin(hint) is tuple:
        return [from_text(get_args(hint)[0], part) for part in text.split(",")] if text.strip() else []
    return hint(text) if hint in (int, float) else text


def option_type(f: dataclasses.Field) -> Callable[[str], Any]:
    """The argparse type of the field ``f``'s option: the text as its type, then its bound (argparse's message
    names the option and the bound: "argument --steps: must be >= 1, got 0")."""
    hint = hints()[f.name]

    def parse(text: str) -> Any:
        value, problem = conform(f, from_text(hint, text))
        if problem:
            raise argparse.ArgumentTypeError(f"{problem}, got {text}")
        return value

    parse.__name__ = _type_name(hint)  # argparse: "invalid int value: 'x'"
    return parse


def add_options(parser: argparse.ArgumentParser) -> None:
    """One option per field of TrainConfig (not given: None), its help the field's docstring and default."""
    group = parser.add_argument_group("settings (defaults < --config FILE < these options; docs/training.md)")
    for f in dataclasses.fields(TrainConfig):
        hint = hints()[f.name]
        bound = f"; must be {f.metadata['bound'].words}" if f.metadata["bound"] else ""
        text = f"{f.metadata['doc']} (default {text_form(f.default)}{bound})".replace("%", "%%")
        if hint is bool:
            group.add_argument(option(f.name), action=argparse.BooleanOptionalAction, default=None, help=text)
        else:
            metavar = f.metadata["metavar"] or _type_name(hint).upper()
            group.add_argument(option(f.name), type=option_type(f), default=None, metavar=metavar, help=text)


def given_options(args: argparse.Namespace) -> dict[str, Any]:
    """The settings given on the command line (the options of :func:`add_options` that are not None)."""
    return {n: getattr(args, n) for n in NAMES if getattr(args, n) is not None}
