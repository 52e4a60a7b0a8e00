"""Ray, the optional engine of the commands' ``--ray [ADDRESS]``: the check that it is installed, and a connection to
a cluster for the length of a command (docs/scale.md).

``--ray`` with no address is ``ray.init()``: the cluster of ``RAY_ADDRESS`` or of a ``ray start --head`` on this
machine if there is one, else a new local Ray that ends with the command. ``--ray ADDRESS`` joins that cluster
(``HOST:6379``, ``auto``, ``ray://HOST:10001``).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from scara_evals.output import require_extra

EXTRA = "ray"  #: the extra that brings Ray (pip install 'scara-gym[ray]')
#: Ray's retries of a task whose worker died (killed, out of memory, its node lost); an exception is not retried
RETRIES = 3


def require_ray(needed_for: str) -> None:
    """InputError naming the ``ray`` extra unless Ray is installed."""
    require_extra(("ray",), EXTRA, needed_for)


@contextmanager
def connected(address: str | None) -> Iterator[None]:
    """Ray connected for the block: to ``address`` (None or "": ``ray.init()``'s own choice). A Ray this process
    had connected before is used as it is, and left connected."""
    import ray

    if ray.is_initialized():
        yield
        return
    ray.init(address=address or None)
    try:
        yield
    finally:
        ray.shutdown()


def cluster_cpus() -> int:
    """The CPUs of the connected cluster (at least 1)."""
    import ray

    return max(1, int(ray.cluster_resources().get("CPU", 1)))
