"""A test hook: a Ray task that dies once, as a worker killed mid-run would, to show that Ray retries it.

Not an option of any command. Only when the environment variable :data:`FAULTS` names a folder (the tests set it
before Ray starts, so that every worker inherits it) does :func:`die_if_armed` look in it for the file
``<key>.die``: it removes the file and ends the process at once (``os._exit``, no clean-up), so that the task dies
once. The file's text, if any, is a step: the task dies at the first evaluation of that step or later.
"""

from __future__ import annotations

import os
from pathlib import Path

FAULTS = "SCARA_TEST_RAY_FAULTS"  #: the environment variable of the folder of armed faults (tests only)


def armed(key: str) -> int | None:
    """The step at which the task ``key`` is to die (0: at once), disarming it; None if it is not armed."""
    folder = os.environ.get(FAULTS)
    if not folder:
        return None
    marker = Path(folder) / f"{key}.die"
    try:
        text = marker.read_text().strip()
        marker.unlink()
    except FileNotFoundError:
        return None
    return int(text) if text else 0


def die_if_armed(key: str) -> None:
    """End this process now if the task ``key`` is armed (whatever its step)."""
    if armed(key) is not None:
        os._exit(1)
