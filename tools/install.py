"""Install requirements into this Python's environment with uv, on pip's settings; pip itself where uv cannot.

``python tools/install.py REQUIREMENT ...`` (the Makefile's install step, run by the venv's Python): uv resolves and
links the same set pip would, from the indexes, find-links folders and constraint files pip is configured with
(``pip config list``: files and ``PIP_*`` variables), with pip's rule over several indexes (the best version of any
of them). It takes ≈ 6 s where pip takes ≈ 40 s on this 2-core machine (docs/measurements/test_time.md), most of it
pip's one-core unpacking. Neither byte-compiles: Python writes each module's ``.pyc`` when it is first imported.

If uv cannot be installed or fails, pip installs the same requirements (``--no-compile``), and says why.
"""

from __future__ import annotations

import shlex
import subprocess
import sys

#: pip setting → uv option; each value of a setting may hold several, space-separated
_OPTIONS = {"index-url": "--index-url", "extra-index-url": "--extra-index-url", "find-links": "--find-links",
            "constraint": "--constraint"}


def pip_settings() -> dict[str, list[str]]:
    """pip's configured values per setting name (``global.find-links`` and ``:env:.find-links`` both count)."""
    out = subprocess.run([sys.executable, "-m", "pip", "config", "list"], capture_output=True, text=True,
                         check=False).stdout
    settings: dict[str, list[str]] = {}
    for line in out.splitlines():
        key, sep, value = line.partition("=")
        if not sep:
            continue
        name = key.rsplit(".", 1)[-1]
        for item in " ".join(shlex.split(value)).split():  # (the quotes off, then each value)
            values = settings.setdefault(name, [])
            if item not in values:
                values.append(item)
    return settings


def uv_options(settings: dict[str, list[str]]) -> list[str]:
    """The uv options of pip's ``settings``."""
    options = ["--index-strategy", "unsafe-best-match"]  # pip's rule: every index is searched alike
    for name, option in _OPTIONS.items():
        for value in settings.get(name, []):
            options += [option, value]
    if "cert" in settings:  # a certificate pip is told to trust: uv trusts the system's store, as pip does then
        options.append("--native-tls")
    return options


def main(requirements: list[str]) -> int:
    pip = [sys.executable, "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
    if subprocess.run([*pip, "uv"], check=False).returncode == 0:
        uv = [sys.executable, "-m", "uv", "pip", "install", "--quiet", "--python", sys.executable]
        if subprocess.run([*uv, *uv_options(pip_settings()), *requirements], check=False).returncode == 0:
            return 0
        print("tools/install.py: uv failed (above); installing with pip", file=sys.stderr)
    else:
        print("tools/install.py: uv could not be installed; installing with pip", file=sys.stderr)
    return subprocess.run([*pip, "--no-compile", *requirements], check=False).returncode


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
