"""The console commands' first code: stop signals are handled from the first instant, then the command's module is
imported (numpy, MuJoCo, torch: seconds) and run.

Before this, a SIGTERM in the first second, while the imports ran, killed the command with no word (exit −15). Now it
ends it with 128 + the signal and one line saying that nothing was written; once the command's own handlers are in
place (its ``main``), they take over.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
from collections.abc import Callable

SIGNALS = ("SIGINT", "SIGTERM", "SIGHUP")


def run(module: str, prog: str) -> int:
    """Run ``module.main()`` with the stop signals handled while it is imported."""

    def early(signum: int, frame: object) -> None:
        sys.stderr.write(f"{prog}: stopped by {signal.Signals(signum).name} while starting; nothing was written\n")
        sys.stderr.flush()
        os._exit(128 + signum)  # (nothing to clean up: the command had not begun)

    for name in SIGNALS:
        sig = getattr(signal, name, None)
        if sig is not None and signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, early)
    main: Callable[[], int] = importlib.import_module(module).main
    return main()


def scara_eval() -> int:
    return run("scara_evals.cli", "scara-eval")


def scara_identify() -> int:
    return run("scara_evals.identify", "scara-identify")


def scara_ilc() -> int:
    return run("scara_evals.trials", "scara-ilc")
