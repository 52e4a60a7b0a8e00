"""Ray, the optional engine of the commands' ``--ray [ADDRESS]`` and of ``scara-tune``, the one module that starts
it and runs tasks on it: the check that it is installed, a connection to a cluster for the length of a command, and
the tasks (submitted, gathered, their failures said in words, cancelled) of ``scara-eval --ray``
(:mod:`scara_evals.on_ray`) and ``scara-train --seeds --ray`` (:mod:`scara_training.seeds`); docs/scale.md.

``--ray`` with no address is ``ray.init()``: the cluster of ``RAY_ADDRESS`` or of a ``ray start --head`` on this
machine if there is one, else a new local Ray that ends with the command. ``--ray ADDRESS`` joins that cluster
(``HOST:6379``, ``auto``, ``ray://HOST:10001``).
"""

from __future__ import annotations

import signal
import socket
import threading
from collections.abc import Callable, Generator, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from scara_evals.lifeline import swept
from scara_evals.output import InputError, Interrupted, StopSignals, require_extra

EXTRA = "ray"  #: the extra that brings Ray (pip install 'scara-gym[ray]')
#: Ray's retries of a task whose worker died (killed, out of memory, its node lost); an exception is not retried
RETRIES = 3


#: How long a cluster's address may take to answer before the command gives up [s] (Ray itself waits for minutes)
CONNECT_TIMEOUT = 10.0


def require_ray(needed_for: str, address: str | None = None) -> None:
    """InputError naming the ``ray`` extra unless Ray is installed, or naming ``address`` (``HOST:PORT`` or
    ``ray://HOST:PORT``) unless something accepts a connection there within :data:`CONNECT_TIMEOUT` — checked
    before any work (``auto`` and no address are Ray's own to find)."""
    require_extra(("ray",), EXTRA, needed_for)
    if not address or address == "auto":
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise InputError(f"{needed_for} {address!r}: an address is HOST:PORT, ray://HOST:PORT or auto")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT).close()
    except OSError as exc:
        raise InputError(f"{needed_for} {address}: nothing answers there within {CONNECT_TIMEOUT:g} s "
                         f"({exc.strerror or exc}); is the cluster up?") from None


#: The stop signals whose handlers ``ray.init`` may replace (SIGTERM: its Python ``sys.exit`` and then its C++
#: failure handler, which prints a stack dump and aborts), put back by :func:`connected` where the command's own
#: :class:`~scara_evals.output.StopSignals` handled them.
STOP_SIGNALS = ("SIGINT", "SIGTERM", "SIGHUP")


@contextmanager
def connected(address: str | None) -> Iterator[None]:
    """Ray connected for the block: to ``address`` (None or "": ``ray.init()``'s own choice). A Ray this process
    had connected before is used as it is, and left connected. The command's own handlers of the stop signals
    (a :class:`~scara_evals.output.StopSignals`: exit 143 and one line on SIGTERM) are put back once Ray is up,
    so that a signal under ``--ray`` ends the command as it does without; any other handler is left as Ray set
    it; a signal that Ray's handler took while ``ray.init`` ran (a ``SystemExit`` of its number) is handed to the
    command's and raised as an :class:`~scara_evals.output.Interrupted`. A local Ray that ``ray.init`` starts
    for the command ends with it however it ends, SIGKILL included (:func:`scara_evals.lifeline.swept`: its
    processes are killed when the block ends or the command dies)."""
    import ray

    if ray.is_initialized():
        yield
        return
    handlers = _stop_handlers()
    with swept():
        try:
            ray.init(address=address or None)
        except SystemExit as exc:  # Ray's SIGTERM handler, set early in ray.init, is sys.exit(signum)
            sig = next((s for s in handlers if exc.code == s), None)
            if sig is None:
                raise
            ray.shutdown()
            signal.signal(sig, handlers[sig])
            handlers[sig](sig, None)  # the command's handler, as if the signal came now (it raises Interrupted
            raise Interrupted(sig) from None  # in its "raise" mode)
        try:
            for sig, handler in handlers.items():
                signal.signal(sig, handler)
            yield
        finally:
            ray.shutdown()


def _stop_handlers() -> dict[signal.Signals, Any]:
    """The handlers of :data:`STOP_SIGNALS` that a StopSignals holds now (none off the main thread: only it may
    set them)."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    found: list[signal.Signals] = [getattr(signal, name) for name in STOP_SIGNALS if hasattr(signal, name)]
    return {sig: h for sig in found if isinstance(getattr(h := signal.getsignal(sig), "__self__", None), StopSignals)}


def cluster_cpus() -> int:
    """The CPUs of the connected cluster (at least 1)."""
    import ray

    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def submit(fn: Callable[..., Any], calls: Sequence[tuple], num_cpus: float = 1.0) -> list:
    """``fn(*args)`` for each ``args`` of ``calls`` as a Ray task that reserves ``num_cpus`` CPUs, submitted in that
    order and retried :data:`RETRIES` times if its worker dies; their object refs."""
    import ray

    task = ray.remote(num_cpus=num_cpus, max_retries=RETRIES)(fn)
    return [task.remote(*args) for args in calls]


def gather(refs: list) -> Generator[Any, None, None]:
    """The results of the tasks ``refs``, in their order (a task's exception raised as Ray raises it: an instance
    of its own class too). If the generator is left early (an error, Ctrl-C), the tasks not done are cancelled."""
    import ray

    done = 0
    try:
        for ref in refs:
            yield ray.get(ref)
            done += 1
    finally:
        for ref in refs[done:]:
            ray.cancel(ref, force=True)


def outcome(ref) -> tuple[Any, str | None]:
    """(the result of a task, None), or (None, what went wrong): its exception (a ValueError or OSError in its own
    words), or a worker that died past its retries."""
    import ray

    try:
        return ray.get(ref), None
    except ray.exceptions.RayTaskError as exc:
        cause = exc.cause if isinstance(exc.cause, BaseException) else exc
        return None, str(cause) if isinstance(cause, ValueError | OSError) else f"{type(cause).__name__}: {cause}"
    except ray.exceptions.RayError as exc:
        return None, f"its task failed after {RETRIES} retries: {type(exc).__name__}: {exc}"


def stop(refs: list, wait_s: float) -> None:
    """Ask the tasks ``refs`` to stop (a SIGINT in each: a task may end cleanly), and give them ``wait_s`` seconds."""
    import ray

    for ref in refs:
        ray.cancel(ref)
    ray.wait(refs, num_returns=len(refs), timeout=wait_s)
