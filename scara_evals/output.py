"""Safe outputs for the command-line tools: nothing half-written, nothing removed that the tool did not create.

- :func:`atomic_write_text`: written beside its name, flushed to disk, renamed over it.
- :class:`FileLock`: an exclusive ``flock`` that the kernel releases when its process ends, even by SIGKILL.
- :class:`ResultFolder`: a ``scara-eval`` result folder, claimed by a lock beside its name from the start, assembled
  in a hidden sibling (same filesystem), marked with :data:`MARKER` and renamed into place at the end.
  ``--force`` replaces only a folder that carries the marker, and never the working directory, a parent of it or
  the home folder.
- :class:`StopSignals`: SIGINT, SIGTERM and SIGHUP as one :class:`Interrupted` exception (exit code 128 + signal).

What each tool guarantees after an interruption is in ``docs/reliability.md``.
"""

from __future__ import annotations

import glob
import json
import os
import secrets
import shutil
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

from scara_gym import files

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: an O_EXCL lock file instead
    fcntl = None  # type: ignore[assignment]  # no fcntl module here: FileLock checks for None

#: The file that makes a folder a scara-eval result (JSON: tool, pid, time, arguments); --force needs it.
MARKER = ".scara-eval-result"


class InputError(ValueError):
    """Bad input or a refused output folder: one line naming the argument, reported before any work starts."""


def require_extra(modules: tuple[str, ...], extra: str, needed_for: str) -> None:
    """InputError naming the extra to install if any of ``modules`` is not installed (what a core install lacks)."""
    import importlib.util

    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise InputError(f"{needed_for} needs {', '.join(missing)}, which this install lacks: "
                         f"pip install 'scara-gym[{extra}]'")


def fsync_dir(folder: Path) -> None:
    """Make the entries of ``folder`` (new names, renames) durable."""
    with suppress(OSError):  # not every platform or filesystem can fsync a directory
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def fsync_tree(folder: Path) -> None:
    """fsync every file below ``folder``, then the folders themselves."""
    for path in sorted(folder.rglob("*")):
        if path.is_file() and not path.is_symlink():
            with open(path, "rb") as f:
                os.fsync(f.fileno())
    for path in [*sorted(p for p in folder.rglob("*") if p.is_dir()), folder]:
        fsync_dir(path)


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path``: a reader sees the old file or the whole new one, never a part."""
    atomic_write_bytes(path, text.encode())


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path``: a reader sees the old file or the whole new one, never a part."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    fsync_dir(path.parent)


def link_or_copy(src: Path, dst: Path) -> None:
    """``dst`` becomes ``src``'s content atomically (a hard link when the filesystem allows one)."""
    if os.path.exists(dst) and os.path.samefile(src, dst):
        return  # (renaming a second link of the same file over it would do nothing and leave the link)
    tmp = dst.with_name(f".{dst.name}.{os.getpid()}.partial")
    with suppress(FileNotFoundError):
        os.unlink(tmp)
    try:
        try:
            os.link(src, tmp)
        except OSError:
            shutil.copyfile(src, tmp)
        os.replace(tmp, dst)
    finally:
        with suppress(FileNotFoundError):
            os.unlink(tmp)


def make_parents(path: Path) -> list[Path]:
    """Create the missing parent folders of ``path``; returns those this call created, outermost first."""
    created = []
    for parent in reversed(Path(os.path.abspath(path)).parents):
        if parent.is_dir():
            continue
        try:
            parent.mkdir()
            created.append(parent)
        except FileExistsError:  # made meanwhile by someone else: not ours
            pass
    return created


def remove_if_empty(folders: list[Path]) -> None:
    """Remove the folders (innermost first) that are still empty; a folder with anything in it stays."""
    for folder in reversed(folders):
        try:
            folder.rmdir()
        except OSError:
            return


def partial_dir(final: Path) -> Path:
    """A new hidden folder beside ``final`` (so that renaming it to ``final`` stays on one filesystem)."""
    tmp = final.parent / f".{final.name}.partial-{os.getpid()}-{secrets.token_hex(3)}"
    tmp.mkdir()
    return tmp


class FileLock:
    """An exclusive, non-blocking lock on ``path``, held until :meth:`release` or the end of the process.

    A lock file left by a killed process is not stale: its lock died with it, and the next claimant takes it.
    ``persistent`` lock files stay on disk (a run folder's); others are removed on release.
    """

    def __init__(self, path: Path, persistent: bool = False) -> None:
        self.path, self.persistent = Path(path), persistent
        self.fd: int | None = None

    def acquire(self) -> bool:
        """True if this process now holds the lock, False if another one does."""
        if fcntl is None:  # pragma: no cover
            try:
                self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                return False
            return self._note_owner()
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                return False
            if self._same_file(fd):
                self.fd = fd
                return self._note_owner()
            os.close(fd)  # its previous owner removed the file meanwhile: lock the new one

    def _same_file(self, fd: int) -> bool:
        try:
            now = os.stat(self.path)
        except FileNotFoundError:
            return False
        held = os.fstat(fd)
        return (held.st_dev, held.st_ino) == (now.st_dev, now.st_ino)

    def _note_owner(self) -> bool:
        assert self.fd is not None, "called once the lock file is open"
        try:
            os.ftruncate(self.fd, 0)
            os.write(self.fd, f"{os.getpid()}\n".encode())
        except OSError:  # a full disk: the lock file goes with the failed claim, not left behind
            self.release()
            raise
        return True

    def holder(self) -> str:
        """The pid written by the process that holds the lock (or '?')."""
        try:
            return self.path.read_text().strip() or "?"
        except OSError:
            return "?"

    def release(self) -> None:
        if self.fd is None:
            return
        if not self.persistent or fcntl is None:
            with suppress(FileNotFoundError):
                os.unlink(self.path)  # while still holding it: a waiting claimant re-checks the name
        os.close(self.fd)
        self.fd = None


def refusal_to_replace(folder: Path) -> str | None:
    """Why ``--force`` may not replace ``folder``, or None if it is a scara-eval result folder it may replace."""
    real = folder.resolve()
    if folder.is_symlink():
        return f"--out {folder} is a symbolic link"
    if real == Path.cwd().resolve() or real in Path.cwd().resolve().parents:
        return f"--out {folder} is the current directory or one of its parents"
    home = Path.home().resolve()
    if real == home or real in home.parents:
        return f"--out {folder} is the home folder or one of its parents"
    if not folder.is_dir():
        return f"--out {folder} is not a folder"
    if os.path.ismount(folder):
        return f"--out {folder} is a mount point"
    marker_path = folder / MARKER
    try:
        marker = None if marker_path.is_symlink() or not marker_path.is_file() else \
            files.load_json(marker_path, str(marker_path))
    except (OSError, ValueError):
        marker = None
    if not isinstance(marker, dict) or marker.get("tool") != "scara-eval":
        return (f"--out {folder} has no {MARKER} marker (a regular file): scara-eval did not create it, and "
                "--force replaces only the result folders scara-eval created")
    if marker.get("folder") != str(Path(os.path.abspath(folder))):
        return (f"--out {folder}: its {MARKER} marker was written for {marker.get('folder') or 'another folder'} "
                "(a copied marker): --force replaces only the folder a run wrote")
    written = marker.get("files")
    if not isinstance(written, list):
        return f"--out {folder} was written by an older scara-eval (its marker lists no files): remove it yourself"
    extra = sorted(set(own_files(folder)) - set(written) - {MARKER})
    if extra:
        shown = ", ".join(extra[:5]) + (f" and {len(extra) - 5} more" if len(extra) > 5 else "")
        return f"--out {folder} holds files scara-eval did not write ({shown}): --force removes only a run's files"
    return None


def _marked_for(folder: Path, out: Path) -> bool:
    """Does ``folder`` hold a scara-eval marker (a regular file) written for the result folder ``out``?"""
    marker_path = folder / MARKER
    if marker_path.is_symlink() or not marker_path.is_file():
        return False
    try:
        marker = files.load_json(marker_path, str(marker_path))
    except ValueError:
        return False
    return isinstance(marker, dict) and marker.get("tool") == "scara-eval" and \
        marker.get("folder") == str(Path(os.path.abspath(out)))


def own_files(folder: Path) -> list[str]:
    """Every file and link under ``folder``, as paths relative to it (folders themselves aside)."""
    out = []
    for root, dirs, names in os.walk(folder, followlinks=False):
        base = Path(root).relative_to(folder)
        out += [str(base / n) for n in names]
        out += [str(base / d) for d in dirs if (Path(root) / d).is_symlink()]
    return sorted(out)


class ResultFolder:
    """The output folder of one scara-eval run: checked, claimed, assembled aside, committed or discarded.

    ``fresh``: the name is a default one, and a taken name becomes ``<name>-2``, ``<name>-3``… instead of an error.
    """

    def __init__(self, out: Path, force: bool = False, fresh: bool = False) -> None:
        self.out = Path(os.path.abspath(out))
        self.force, self.fresh = force, fresh
        self.tmp: Path | None = None
        self.lock: FileLock | None = None
        self.created: list[Path] = []
        self.stale: list[Path] = []  #: partial folders of this name left by runs that were killed
        self.recovered: list[str] = []  #: what claim() put right of a replace that was killed
        self.keep_tmp = False

    def check(self) -> None:
        """InputError if the folder exists and may not be replaced (called before any work, and again under lock)."""
        if self.fresh or not os.path.lexists(self.out):
            return
        if not self.force:
            raise InputError(f"--out {self.out} exists (use --force to replace a scara-eval result folder, "
                             "or choose another --out)")
        reason = refusal_to_replace(self.out)
        if reason:
            raise InputError(reason)

    def claim(self) -> None:
        """Create missing parents, lock the name (or the first free default name) and make the partial folder."""
        self.created = make_parents(self.out)
        base = self.out
        for i in range(1, 1000 if self.fresh else 2):
            self.out = base if i == 1 else base.with_name(f"{base.name}-{i}")
            lock = FileLock(self.out.with_name(f".{self.out.name}.scara-eval-lock"))
            if not lock.acquire():
                if self.fresh:
                    continue
                self.discard()
                raise InputError(f"--out {self.out} is being written by another scara-eval run (pid "
                                 f"{lock.holder()}); wait for it or choose another --out")
            self.lock = lock
            if self.fresh and os.path.lexists(self.out):
                self._release()
                continue
            break
        else:
            raise InputError(f"no free name {base}-N for the results")
        try:
            self.recovered = self._recover()
            self.check()
            # under the lock no live run writes this name: these were left by a killed one
            self.stale = sorted(self.out.parent.glob(f".{glob.escape(self.out.name)}.partial-*"))
            self.tmp = partial_dir(self.out)
        except BaseException:
            self.discard()
            raise

    def _recover(self) -> list[str]:
        """Under the lock: what a run killed inside :meth:`commit`'s replace left. The previous result parked as
        ``.NAME.replaced-PID`` goes back to NAME if NAME is missing (killed between the two renames), or is removed
        if NAME is there (killed before the removal) — each only if its marker says scara-eval wrote it for NAME.
        Returns what was done, one line each."""
        done = []
        for parked in sorted(self.out.parent.glob(f".{glob.escape(self.out.name)}.replaced-*")):
            if not (parked.is_dir() and not parked.is_symlink() and _marked_for(parked, self.out)):
                continue
            if not os.path.lexists(self.out):
                os.rename(parked, self.out)
                done.append(f"restored the previous result {self.out} from {parked.name} (a replace was killed)")
            else:
                shutil.rmtree(parked)
                done.append(f"removed {parked}, the previous result a killed replace had left")
        return done

    def commit(self, marker: dict[str, Any]) -> Path:
        """Mark the partial folder and rename it to the final name; returns that name."""
        assert self.tmp is not None, "commit() after claim()"
        marker = {**marker, "folder": str(self.out), "files": own_files(self.tmp)}  # what a later --force may remove
        atomic_write_text(self.tmp / MARKER, json.dumps(marker, indent=1, default=str))
        fsync_tree(self.tmp)
        old = None
        if os.path.lexists(self.out):
            reason = refusal_to_replace(self.out) if self.force else f"{self.out} appeared during the run"
            if reason:
                self.keep_tmp = True
                raise InputError(f"{reason}; the results are kept in {self.tmp}")
            old = self.out.with_name(f".{self.out.name}.replaced-{os.getpid()}")
            os.rename(self.out, old)
        try:
            os.rename(self.tmp, self.out)
        except BaseException:
            if old is not None:
                os.rename(old, self.out)
            raise
        self.tmp = None
        fsync_dir(self.out.parent)
        if old is not None:
            shutil.rmtree(old)  # the previous result, checked for the marker just above
        self._release()
        return self.out

    def discard(self) -> None:
        """Remove what this run made (the partial folder, its lock, the parents it created) and nothing else."""
        if self.tmp is not None and not self.keep_tmp:
            shutil.rmtree(self.tmp, ignore_errors=True)
            self.tmp = None
        self._release()
        remove_if_empty(self.created)
        self.created = []

    def _release(self) -> None:
        if self.lock is not None:
            self.lock.release()
            self.lock = None


class Interrupted(KeyboardInterrupt):
    """A stop signal (SIGINT, SIGTERM, SIGHUP) raised as an exception; the process exits with 128 + the signal."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


class StopSignals:
    """SIGINT, SIGTERM and SIGHUP (each unless it is ignored, e.g. by nohup) as a stop request, while in a ``with``.

    Modes: ``"raise"`` raises :class:`Interrupted` at once (work that may be dropped); ``"flag"`` remembers the first
    signal and raises on the second; ``"hold"`` only remembers. Entering a mode that would raise for a signal already
    received raises. Interrupted is raised once at most; ``on_raise`` runs just before.
    """

    NAMES = ("SIGINT", "SIGTERM", "SIGHUP")

    def __init__(self, mode: str = "raise", on_raise: Callable[[], None] | None = None) -> None:
        self.mode, self.on_raise = mode, on_raise
        self.signum: int | None = None
        self.count, self.raised = 0, False
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            for name in self.NAMES:
                sig = getattr(signal, name, None)
                if sig is not None and signal.getsignal(sig) is not signal.SIG_IGN:
                    self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
        self._previous = {}

    @property
    def exit_code(self) -> int:
        """128 + the first signal received, 0 if none was."""
        return 128 + self.signum if self.signum else 0

    def set_mode(self, mode: str) -> None:
        self.mode = mode
        self._maybe_raise()

    def as_interrupted(self, exc: KeyboardInterrupt) -> Interrupted:
        """``exc`` as an :class:`Interrupted`: itself, or for a plain KeyboardInterrupt the signal this caught (Ray's
        ``ray.get`` runs the handler while it waits, catches the Interrupted it raises and raises a
        KeyboardInterrupt of its own in its place, the signal's number lost), else SIGINT's (exit code 130)."""
        if isinstance(exc, Interrupted):
            return exc
        return Interrupted(signal.SIGINT if self.signum is None else self.signum)

    @contextmanager
    def mode_as(self, mode: str) -> Iterator[StopSignals]:
        previous = self.mode
        self.set_mode(mode)
        try:
            yield self
        finally:
            self.set_mode(previous)

    def _handle(self, signum: int, frame: object) -> None:
        self.count += 1
        self.signum = self.signum or signum
        self._maybe_raise()

    def _maybe_raise(self) -> None:
        if self.raised or self.signum is None:
            return
        if self.mode == "raise" or (self.mode == "flag" and self.count > 1):
            self.raised = True
            if self.on_raise is not None:
                self.on_raise()
            raise Interrupted(self.signum)
