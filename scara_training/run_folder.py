"""A scara-train run folder on disk: its manifest ``state.json`` (written last at every checkpoint: the commit), the
checkpoint it names, and the SHA-256 checks that let a run load only the pickles it wrote (``--resume``, ``--init``).
The layout and its guarantees: :mod:`scara_training.train`, ``docs/reliability.md``."""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import secrets
from pathlib import Path

from scara_gym import files
from scara_policies.policy import JSON_FILE, WEIGHTS_FILE
from scara_policies.sidecar import is_zoo_run, read_zoo_run
from scara_training import config as settings
from scara_training.config import TrainConfig

STATE, CHECKPOINTS, LOCK = "state.json", "checkpoints", ".scara-train.lock"
EVALUATED = "evaluated"  #: the folder of each evaluated model's safe files (TrainConfig.keep_evaluated)
#: 3: state.json records the SHA-256 of every file of the checkpoint (2: of its pickles; 1: none)
STATE_VERSION = 3
#: (file of the checkpoint, its published copy in the run folder); policy.*: the best model in the safe format
PUBLISHED = (("best.zip", "model.zip"), ("eval.json", "eval.json"), ("model.zip", "final.zip"),
             (JSON_FILE, JSON_FILE), (WEIGHTS_FILE, WEIGHTS_FILE))
#: the checkpoint's files that are pickles: loaded only when state.json holds their SHA-256 (or with --trust-pickle)
PICKLES = ("model.zip", "best.zip", "replay_buffer.pkl")


#: The file of this user's key that signs the checksums a run records (created at the first run, mode 0600); the
#: environment variable names another file (tests use one of their own).
KEY_ENV = "SCARA_GYM_RUN_KEY"
DEFAULT_KEY = Path("~/.config/scara-gym/run-key")


def _key() -> bytes:
    """This user's signing key (32 random bytes), made on first use."""
    path = Path(os.environ.get(KEY_ENV) or DEFAULT_KEY).expanduser()
    try:
        return bytes.fromhex(path.read_text().strip())
    except (OSError, ValueError):
        pass
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(secrets.token_hex(32))
    try:
        os.link(tmp, path)  # (another process may have made it meanwhile: its key wins)
    except FileExistsError:
        pass
    finally:
        tmp.unlink()
    return bytes.fromhex(path.read_text().strip())


def sign(sums: dict[str, str]) -> str:
    """The HMAC-SHA-256, under this user's key, of a run's checksums: proof that this user's scara-train recorded
    them (a checksum alone says the files are the ones a folder names, not who made the folder)."""
    return hmac.new(_key(), json.dumps(sums, sort_keys=True).encode(), hashlib.sha256).hexdigest()


def trusted_sums(state: dict) -> dict[str, str]:
    """The checksums of a state.json if this user's scara-train signed them, else none (its pickles then load only
    with --trust-pickle)."""
    sums = state.get("sha256", {})
    signature = state.get("signature")
    if not isinstance(signature, str) or not hmac.compare_digest(signature, sign(sums)):
        return {}
    return sums


def sha256_file(path: Path) -> str:
    """The SHA-256 of a file, in hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def verified_bytes(path: Path, expected: str | None, trust_pickle: bool, option: str) -> bytes:
    """The bytes of the pickle ``path`` if their SHA-256 is ``expected`` (what state.json recorded when this
    project wrote it); with ``trust_pickle`` any bytes. ValueError otherwise, before anything is unpickled."""
    data = path.read_bytes()
    if trust_pickle:
        return data
    if expected is None:
        raise ValueError(f"{option}: {path} has no SHA-256 in its run's {STATE} that your scara-train signed (a "
                         "file it did not write, a run someone else made, or a run of an older one): it is a pickle, "
                         "which can run any code when loaded; pass --trust-pickle to load it anyway (only a file you "
                         "trust)")
    if hashlib.sha256(data).hexdigest() != expected:
        raise ValueError(f"{option}: {path} is not the file this run wrote (its SHA-256 differs from the one in "
                         f"{STATE}); it is a pickle and is not loaded (--trust-pickle loads it anyway)")
    return data


def init_source(init: str | Path, trust_pickle: bool = False) -> tuple[Path, str | None]:
    """(the model file to start from, its SHA-256 as recorded by this project or None) for ``--init``: a run folder
    written by scara-train (its best model, checked against its state.json), or with ``trust_pickle`` any SB3
    .zip or a folder with model.zip. ValueError naming --init otherwise (nothing is read but state.json)."""
    path = Path(init)
    if path.is_dir() and (path / STATE).is_file():
        state = read_state(path, "--init")
        ckpt = path / state["checkpoint"]
        expected = trusted_sums(state).get("best.zip")
        if expected is None and not trust_pickle:
            raise ValueError(f"--init {init}: its {STATE} holds no SHA-256 that your scara-train signed (a run "
                             "someone else made, or of an older scara-train); its model is a pickle, which can run "
                             "any code when loaded: pass --trust-pickle to start from it anyway (only a run you "
                             "trust)")
        return ckpt / "best.zip", expected
    if path.exists() and is_zoo_run(path):  # its YAML is read as data: no pickle
        model, what = read_zoo_run(path).model, "an RL Zoo run"
    else:
        model = path / "model.zip" if path.is_dir() else path
        what = "a folder that is not a scara-train run (no state.json)" if path.is_dir() else "an SB3 .zip"
    if not model.is_file():
        raise ValueError(f"--init {init} is neither a model .zip nor a run folder with model.zip")
    if not trust_pickle:
        raise ValueError(f"--init {init} is {what}: its model {model} is a pickle, which can run any code when "
                         "loaded; pass --trust-pickle to start from it anyway (only a file you trust), or --init a "
                         "run folder scara-train wrote")
    return model, None


def _inside(path: Path, folder: Path) -> bool:
    """Whether ``path`` (its links followed) lies inside ``folder``."""
    return path.resolve().is_relative_to(folder.resolve())


def read_state(out: Path, option: str = "--resume") -> dict:
    """The run folder's state.json, checked against the checkpoint it names (inside the folder's checkpoints/,
    with every file it records); ValueError if it is not a run."""
    path = Path(out) / STATE
    if not path.is_file():
        hint = " (it has a config.json: a run of an older scara-train, or one that never got to its first " \
               "checkpoint; it cannot be resumed)" if (Path(out) / "config.json").is_file() else ""
        raise ValueError(f"{out} is not a resumable run folder: no {STATE}{hint}")
    try:
        state = files.load_json(path, str(path))
        ckpt = Path(out) / state["checkpoint"]
        sums = state.setdefault("sha256", {})
        if not isinstance(sums, dict) or not all(isinstance(k, str) and "/" not in k and isinstance(v, str)
                                                 for k, v in sums.items()):
            raise ValueError(f"sha256 must map the checkpoint's file names to hex digests, got {sums!r}")
        if not isinstance(state["step"], int):
            raise ValueError(f"step must be an integer, got {state['step']!r}")
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f"{path} is damaged ({type(exc).__name__}: {exc})") from None
    _check_files(out, ckpt, state, option)
    _verify(ckpt, state)
    return state


def _verify(ckpt: Path, state: dict) -> None:
    """ValueError naming the first file of the checkpoint whose SHA-256 is not the one state.json recorded when
    the run wrote it (a bit flipped, an edited eval.json), and the files a version-3 state does not record. The
    pickles are checked again as they are read (:func:`verified_bytes`: ``--trust-pickle`` lifts that check)."""
    sums = state["sha256"]
    for name, digest in sorted(sums.items()):
        if name not in PICKLES and sha256_file(ckpt / name) != digest:
            raise ValueError(f"{ckpt / name} has changed since the run wrote it (its SHA-256 is not the one "
                             f"{STATE} records): a damaged or edited checkpoint is not resumed")
    if state.get("version", 1) >= 3:
        unrecorded = sorted(p.name for p in ckpt.iterdir() if p.name not in sums)
        if unrecorded:
            raise ValueError(f"{ckpt} holds files its run did not write ({', '.join(unrecorded)}): not resumed")


def _check_files(out: Path, ckpt: Path, state: dict, option: str) -> None:
    """ValueError unless ``ckpt`` is a folder of ``out/checkpoints`` holding every file it needs, none of them a
    link leading out of it."""
    if ckpt.resolve().parent != (Path(out) / CHECKPOINTS).resolve():
        raise ValueError(f"{option}: {Path(out) / STATE} names a checkpoint outside {Path(out) / CHECKPOINTS} "
                         f"({state['checkpoint']!r}); nothing is loaded from it")
    needed = list(dict.fromkeys(("model.zip", "eval.json", "best.zip", *state["sha256"])))
    missing = [n for n in needed if not (ckpt / n).is_file()]
    if missing:
        raise ValueError(f"{Path(out) / STATE} is damaged (ValueError: {ckpt} lacks {', '.join(missing)})")
    outside = [n for n in needed + ["replay_buffer.pkl"] if (ckpt / n).exists() and not _inside(ckpt / n, ckpt)]
    if outside:
        raise ValueError(f"{option}: {', '.join(outside)} of {ckpt} lead outside the run folder; nothing is loaded "
                         "from it")


def check_checkpoint(out: Path, state: dict, trust_pickle: bool = False) -> None:
    """ValueError unless the checkpoint's pickles (model, best model, replay buffer) are the files this run wrote
    (their SHA-256 in state.json), or ``trust_pickle``; a replay buffer is never read from outside the run
    folder. Its other files are checked by :func:`read_state`, whatever ``trust_pickle`` says."""
    ckpt, sums = Path(out) / state["checkpoint"], trusted_sums(state)
    for name in PICKLES:  # (best.zip too: it is read later, when a later checkpoint keeps it)
        if (ckpt / name).is_file():
            verified_bytes(ckpt / name, sums.get(name), trust_pickle, "--resume")


def check_new_out(out: Path) -> None:
    """ValueError unless ``out`` is free for a new run (missing, or an empty folder)."""
    if not os.path.lexists(out):
        return
    if not out.is_dir():
        raise ValueError(f"--out {out} exists and is not a folder")
    if (out / STATE).is_file():
        raise ValueError(f"{out} already holds a run (use --resume to continue it, or another --out)")
    if any(out.iterdir()):
        hint = " (it has a config.json but no state.json: nothing to resume)" if (out / "config.json").exists() else ""
        raise ValueError(f"--out {out} exists and is not empty{hint}; a new run needs a new or empty folder")


def check_resume(out: Path, config: TrainConfig, state: dict) -> None:
    """ValueError unless ``config`` is the run's config.json (but for steps) and its steps exceed the run's."""
    saved = TrainConfig.from_run(Path(out) / "config.json")
    differ = [k for k in settings.NAMES if k != "steps" and getattr(saved, k) != getattr(config, k)]
    if differ:
        raise ValueError(f"--resume: the settings differ from {out}/config.json in {', '.join(differ)}; a run keeps "
                         "the settings it was created with")
    if config.steps <= state["step"]:
        raise ValueError(f"--steps {config.steps} must be > {state['step']}, the steps the run has done "
                         "(--steps is the total)")


def where_it_stands(out: Path) -> str:
    """After a failure: the checkpoint the run folder holds, if it is one."""
    try:
        return f" ({out} holds its checkpoint of step {read_state(out)['step']}; --resume continues it)"
    except (ValueError, OSError):
        return ""
