"""Worker processes that end with the command that started them, however it ends (SIGKILL included; issue 28).

Linux's ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` asks the kernel to kill a process when its parent dies. The pool's
forkserver imports :mod:`scara_evals.lifeline_preload` when it starts (``set_forkserver_preload``), which calls
:func:`die_with_parent`, so it dies with the command; each
worker, forked by the forkserver, sets the same in its initializer, so it dies with the forkserver. No process of
the pool outlives the command, and none holds its output pipe open. Elsewhere (no prctl) nothing is set.

A local Ray that a command starts is not its pool: Ray's agents (the dashboard and runtime-env agents, children of
the raylet) outlived a SIGKILL of ``scara-eval --ray`` by more than 40 s. :func:`swept` ties such processes to the
command another way: a watcher process (this file run as a script, the standard library only, holding none of the
command's pipes) waits for the block to end or the command to die, SIGKILL included, and then kills every process
started in the block: those it saw below the command (it looks once a second), those of the command's process
group if the command leads it (a shell's job, a ``start_new_session``), those that carry the block's token in their
environment (:data:`TOKEN_ENV`), and the processes below them.
"""

from __future__ import annotations

import ctypes
import os
import secrets
import select
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager

PR_SET_PDEATHSIG = 1  #: <linux/prctl.h>
#: the environment variable that marks the processes started in a :func:`swept` block (its value: the block's token)
TOKEN_ENV = "SCARA_LIFELINE"
#: how long the watcher keeps killing the marked processes it finds (new ones may be forked meanwhile) [s]
SWEEP_S = 10.0
#: how long the end of a :func:`swept` block waits for its watcher's sweep [s]
WAIT_S = 15.0


def die_with_parent() -> bool:
    """Have the kernel SIGKILL this process when its parent dies; then, if the parent is already gone (it died
    before the call), exit. True where the kernel does it (Linux)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            return False
    except (OSError, AttributeError):
        return False
    if os.getppid() == 1:  # orphaned already: the parent died between the fork and the prctl
        os._exit(1)
    return True


@contextmanager
def swept() -> Iterator[None]:
    """Every process started in the block, and theirs, killed (SIGKILL) when the block ends or this process dies,
    SIGKILL included, by a watcher process (:func:`watch`); they also carry ``TOKEN_ENV=<a new token>`` in their
    environment. Where there is no ``/proc`` (not Linux) nothing is done."""
    if not sys.platform.startswith("linux") or not os.path.isdir("/proc/self"):
        yield
        return
    token = f"{os.getpid()}-{secrets.token_hex(8)}"
    env = {k: v for k, v in os.environ.items() if k != TOKEN_ENV}
    table = _table()  # the processes below this one before the block: never the watcher's (same clock tick)
    older = ",".join(f"{p}:{table[p][2]}" for p in sorted(_below({os.getpid()}, table) - {os.getpid()}))
    # stdin: a pipe only this process writes (its end is not inherited), so its EOF says the block ended or this
    # process died; no output of the watcher reaches the command's stdout or stderr
    watcher = subprocess.Popen([sys.executable, "-I", os.path.abspath(__file__), token, str(os.getpid()), older],
                               stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               close_fds=True, env=env)
    previous = os.environ.get(TOKEN_ENV)
    os.environ[TOKEN_ENV] = token
    try:
        yield
    finally:
        if previous is None:
            os.environ.pop(TOKEN_ENV, None)
        else:
            os.environ[TOKEN_ENV] = previous
        assert watcher.stdin is not None
        watcher.stdin.close()  # the block ended: the watcher sweeps what is left, and ends
        try:
            watcher.wait(WAIT_S)
        except subprocess.TimeoutExpired:
            watcher.kill()
            watcher.wait()


def _table() -> dict[int, tuple[int, int, int]]:
    """The live processes (zombies ended): pid -> (parent pid, process group, start time in clock ticks)."""
    table = {}
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:  # ended meanwhile
            continue
        if fields[0] not in ("Z", "X"):
            table[int(name)] = (int(fields[1]), int(fields[2]), int(fields[19]))
    return table


def _marked(pid: int, needle: bytes) -> bool:
    try:
        with open(f"/proc/{pid}/environ", "rb") as f:
            return needle in f.read().split(b"\0")
    except OSError:  # ended meanwhile, or another user's
        return False


def _below(roots: set[int], table: dict[int, tuple[int, int, int]]) -> set[int]:
    """``roots`` and their live descendants."""
    out, todo = set(roots), list(roots)
    children: dict[int, list[int]] = {}
    for pid, (ppid, _, _) in table.items():
        children.setdefault(ppid, []).append(pid)
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in out:
                out.add(child)
                todo.append(child)
    return out


def watch(token: str, parent: int, older: str = "") -> None:
    """The watcher: wait until ``parent`` closes this process's stdin or dies, then kill, for :data:`SWEEP_S`
    seconds and until two scans in a row find none, every process started after this one that is (or was, when
    last seen: a scan a second) below ``parent``, is in ``parent``'s process group if ``parent`` leads it, or is
    marked with ``token`` -- and the processes below those. (Several ways, because a process that sets its title,
    as Ray's do, may overwrite its environment, and one whose parent died is no longer below ``parent``.) The stop
    signals are ignored: a Ctrl-C to the process group ends the command, which then ends the block. ``older``
    ("PID:START,..."): the processes below ``parent`` before the block, never killed."""
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_IGN)
    me = os.getpid()
    born = _table().get(me, (0, 0, 0))[2]
    leader = os.getpgid(parent) == parent
    seen: dict[int, int] = {}  # pid -> start time: the processes seen below parent
    spared = {(int(p), int(t)) for p, t in (item.split(":") for item in older.split(",") if item)}

    def look() -> dict[int, tuple[int, int, int]]:
        table = _table()
        seen.update({p: table[p][2] for p in _below({parent}, table) - {parent, me} if table[p][2] >= born})
        return table

    while os.getppid() == parent:
        look()
        ready, _, _ = select.select([sys.stdin.fileno()], [], [], 1.0)
        if ready and not os.read(sys.stdin.fileno(), 4096):
            break
    needle = f"{TOKEN_ENV}={token}".encode()
    t_end, quiet = time.monotonic() + SWEEP_S, 0
    while time.monotonic() < t_end and quiet < 2:
        table = look() if os.getppid() == parent else _table()
        young = {p: row for p, row in table.items()
                 if row[2] >= born and p not in (me, parent) and (p, row[2]) not in spared}
        roots = {p for p, (_, pgid, start) in young.items()
                 if seen.get(p) == start or (leader and pgid == parent) or _marked(p, needle)}
        found = {p for p in _below(roots, table) if (p, table[p][2]) not in spared} - {me, parent}
        for pid in found:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        quiet = 0 if found else quiet + 1
        time.sleep(0.1)


if __name__ == "__main__":
    watch(sys.argv[1], int(sys.argv[2]), sys.argv[3] if len(sys.argv) > 3 else "")
