"""The README's "Use it" section runs: its Python block as written, each of its shell lines with small step counts
added (and the RL Zoo line by tests/test_zoo.py, which builds its run from that line)."""

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SECTION = (ROOT / "README.md").read_text().split("## Use it", 1)[1].split("\n## ", 1)[0]
PYTHON_BLOCK = re.search(r"```python\n(.*?)```", SECTION, re.S).group(1)
SHELL_LINES = [line.split("#", 1)[0].strip() for line in re.search(r"```sh\n(.*?)```", SECTION, re.S).group(1)
               .splitlines() if line.split("#", 1)[0].strip()]
#: what each kind of line gets added so that it runs in seconds
TINY_TRAIN = ["--steps", "60", "--learning-starts", "20", "--eval-every", "60", "--checkpoint-every", "60",
              "--quick-eval", "--no-progress"]
QUICK_EVAL = ["--controllers", "none", "--ik", "none", "--no-figures", "--quiet", "--workers", "1", "--out", "ev"]
ZOO = "python -m rl_zoo3.train"


def _run(line: str, cwd: Path, extra: list[str]) -> subprocess.CompletedProcess:
    argv = shlex.split(line.split(">", 1)[0])
    if argv[0] == "python":
        argv[0] = sys.executable
    else:  # a console script of this venv
        argv[0] = str(Path(sys.executable).parent / argv[0])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
               MUJOCO_GL="egl")
    res = subprocess.run(argv + extra, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    if ">" in line:
        (cwd / line.split(">", 1)[1].strip()).write_text(res.stdout)
    return res


def test_the_python_block_runs_as_written():
    exec(compile(PYTHON_BLOCK, "README.md", "exec"), {})


def test_the_zoo_line_is_the_one_the_zoo_test_runs():
    from tests.test_zoo import README_ZOO

    assert [line for line in SHELL_LINES if line.startswith(ZOO)] == [README_ZOO]


@pytest.mark.slow  # real training
def test_every_shell_line_runs_in_order(tmp_path):
    """The lines share a folder, as a user's terminal does (the zoo's two lines: tests/test_zoo.py)."""
    for line in SHELL_LINES:
        if line.startswith(ZOO):
            continue
        if "--policy logs/" in line:
            assert line.startswith("scara-eval --policy logs/sac/Scara-Residual-v0_1 --trust-pickle")
            continue  # the zoo's own run folder: evaluated so in tests/test_zoo.py, from the README's zoo line
        extra = TINY_TRAIN if line.startswith("scara-train --") and "--print-config" not in line else []
        if line.startswith("scara-eval"):
            extra = [*QUICK_EVAL[:-1], str(tmp_path / f"ev{len(list(tmp_path.glob('ev*')))}"), "--force"]
        res = _run(line, tmp_path, extra)
        assert res.returncode == 0, f"{line}\n{res.stderr[-2000:]}"
    assert (tmp_path / "runs" / "mine" / "policy.json").is_file()
    config = json.loads((tmp_path / "runs" / "mine-config" / "config.json").read_text())
    assert config["steps"] == 60  # the command line over the file
    assert list(tmp_path.glob("ev*/metrics.json"))
