"""Workers die with the command (scara_evals.lifeline, issue 28): the kernel's parent-death signal, then the whole
evaluation pool after a SIGKILL of scara-eval."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from scara_evals import lifeline

GRANDCHILD = """
import os, subprocess, sys, time
if sys.argv[1] == "child":
    p = subprocess.Popen([sys.executable, "-c", __import__("sys").argv[2], "grandchild", sys.argv[2], sys.argv[3]])
    print(p.pid, flush=True)
    time.sleep(60)
else:
    sys.path.insert(0, sys.argv[3])
    from scara_evals.lifeline import die_with_parent
    assert die_with_parent()
    time.sleep(60)
"""


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_a_process_tied_to_its_parent_dies_when_the_parent_is_killed():
    if not sys.platform.startswith("linux"):  # no prctl: the call says it could not, and nothing else is claimed
        assert lifeline.die_with_parent() is False
        return
    root = os.path.dirname(os.path.dirname(os.path.abspath(lifeline.__file__)))
    child = subprocess.Popen([sys.executable, "-c", GRANDCHILD, "child", GRANDCHILD, root], stdout=subprocess.PIPE,
                             text=True)
    grandchild = int(child.stdout.readline())
    time.sleep(1.0)  # (it has called die_with_parent)
    assert _alive(grandchild)
    child.send_signal(signal.SIGKILL)
    child.wait()
    assert _ends_within(grandchild, 5.0)


def _ends_within(pid: int, seconds: float) -> bool:
    """Whether process ``pid`` is gone within ``seconds`` (polled every 0.1 s)."""
    deadline = time.monotonic() + seconds
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    return not _alive(pid)


def _descendants(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout.split()
    return [d for c in map(int, out) for d in [c, *_descendants(c)]]


@pytest.mark.slow
def test_no_worker_outlives_a_sigkilled_scara_eval(tmp_path):
    cmd = [os.path.join(os.path.dirname(sys.executable), "scara-eval"), "--scenarios", "random", "--seeds", "5",
           "--controllers", "pd_gravity,inverse_dynamics,robust", "--ik", "none", "--no-figures", "--quiet",
           "--workers", "2", "--out", str(tmp_path / "r")]
    main = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    for _ in range(120):  # the forkserver, the resource tracker and two workers
        if len(_descendants(main.pid)) >= 3:
            break
        time.sleep(0.25)
    time.sleep(2.0)
    pool = _descendants(main.pid)
    assert len(pool) >= 3, pool
    main.send_signal(signal.SIGKILL)
    main.wait()
    for _ in range(50):
        if not any(_alive(p) for p in pool):
            break
        time.sleep(0.1)
    assert not [p for p in pool if _alive(p)]
    main.stdout.read()  # the pipe ends: no process holds it open


def test_a_stop_signal_while_a_command_imports_ends_it_with_a_word(tmp_path):
    """A SIGTERM during the command's imports (here: a module that sends it as it is imported) is 143 and one
    line, not a silent −15 (scara_evals.entry)."""
    (tmp_path / "slow_start.py").write_text("import os, signal\nos.kill(os.getpid(), signal.SIGTERM)\n"
                                            "import time\ntime.sleep(5)\ndef main():\n    return 0\n")
    code = f"import sys; sys.path.insert(0, {str(tmp_path)!r}); from scara_evals.entry import run; " \
           "sys.exit(run('slow_start', 'scara-x'))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 128 + signal.SIGTERM
    assert done.stderr == "scara-x: stopped by SIGTERM while starting; nothing was written\n"


def test_the_commands_start_through_the_entry():
    import tomllib
    from pathlib import Path

    scripts = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())["project"]["scripts"]
    assert all(v.split(":")[0] in ("scara_evals.entry", "scara_training.entry") for v in scripts.values()), scripts


SWEPT = """
import os, subprocess, sys, time
sys.path.insert(0, sys.argv[1])
from scara_evals.lifeline import swept
before = subprocess.Popen(["sleep", "60"])
with swept():
    # a process that leaves: its own session, its parent (sh) gone at once, so only its token ties it
    inside = subprocess.run(["sh", "-c", "setsid sleep 60 >/dev/null 2>&1 & echo $!"], capture_output=True,
                            text=True).stdout
    print(before.pid, inside.strip(), flush=True)
    time.sleep(60)
"""


def test_a_process_started_in_a_swept_block_dies_with_the_command_even_detached():
    """scara_evals.lifeline.swept (what a local Ray of a command is started in): a SIGKILL of the command ends a
    process started in the block that left its session and its parent; one started before is not touched."""
    if not sys.platform.startswith("linux"):
        return
    root = os.path.dirname(os.path.dirname(os.path.abspath(lifeline.__file__)))
    command = subprocess.Popen([sys.executable, "-c", SWEPT, root], stdout=subprocess.PIPE, text=True)
    before, inside = map(int, command.stdout.readline().split())
    try:
        time.sleep(1.5)
        assert _alive(inside) and _alive(before)
        command.send_signal(signal.SIGKILL)
        command.wait()
        assert _ends_within(inside, 10.0)
        assert _alive(before)
    finally:
        for pid in (before, inside):
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
