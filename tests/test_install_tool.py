"""tools/install.py: uv on pip's settings, and pip where uv fails (the Makefile's install step)."""

import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

import install  # noqa: E402

CONFIG = """:env:.cert='/etc/ssl/certs/ca.crt'
:env:.find-links='/opt/wheels'
global.constraint='/etc/xdg/pip/constraints.txt'
global.extra-index-url='file:///a/simple file:///b/simple'
global.find-links='/opt/wheels'
"""


class _Runs:
    """subprocess.run stand-in: records each command, answers `pip config list` with CONFIG and fails the
    commands that contain ``failing``."""

    def __init__(self, failing: str | None = None) -> None:
        self.commands: list[list[str]] = []
        self.failing = failing

    def __call__(self, command, **kwargs):
        self.commands.append(command)
        out = CONFIG if command[-2:] == ["config", "list"] else ""
        rc = 1 if self.failing is not None and self.failing in command else 0
        return subprocess.CompletedProcess(command, rc, stdout=out, stderr="")


def test_pip_settings_become_the_same_uv_options(monkeypatch):
    monkeypatch.setattr(subprocess, "run", _Runs())
    options = install.uv_options(install.pip_settings())
    pairs = list(zip(options[::2], options[1::2], strict=False))
    assert ("--index-strategy", "unsafe-best-match") in pairs
    assert ("--extra-index-url", "file:///a/simple") in pairs and ("--extra-index-url", "file:///b/simple") in pairs
    assert options.count("--find-links") == 1 and ("--find-links", "/opt/wheels") in pairs  # set twice, passed once
    assert ("--constraint", "/etc/xdg/pip/constraints.txt") in pairs and options[-1] == "--native-tls"


def test_uv_installs_and_pip_is_not_asked(monkeypatch):
    runs = _Runs()
    monkeypatch.setattr(subprocess, "run", runs)
    assert install.main(["torch==2.13.0", "-e", ".[test]"]) == 0
    installs = [c for c in runs.commands if "install" in c]
    assert installs[0][-1] == "uv" and installs[1][:4] == [sys.executable, "-m", "uv", "pip"]
    assert installs[1][-3:] == ["torch==2.13.0", "-e", ".[test]"] and len(installs) == 2


def test_where_uv_fails_pip_installs_the_same_requirements(monkeypatch, capsys):
    runs = _Runs(failing="uv")
    monkeypatch.setattr(subprocess, "run", runs)
    assert install.main(["-e", ".[test]"]) == 0
    last = runs.commands[-1]
    assert last[:4] == [sys.executable, "-m", "pip", "install"] and last[-3:] == ["--no-compile", "-e", ".[test]"]
    assert "installing with pip" in capsys.readouterr().err
