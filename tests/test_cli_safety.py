"""Data safety of scara-eval and scara-train, run as real processes with real signals (docs/reliability.md).

Each test starts ``python -m scara_evals`` / ``python -m scara_training`` in a temporary folder and checks what is left
on disk, the exit code and the processes afterwards.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # real processes, real signals, timed

ROOT = Path(__file__).resolve().parents[1]
#: one short baseline run (~4 s) and nothing else: enough for a run to be in progress when a test acts on it
ONE_JOB = ["--controllers", "pd_gravity", "--ik", "none", "--no-figures", "--quiet", "--workers", "1"]
#: a tiny training run that never evaluates on its own
TINY_TRAIN = ["--no-eval-at-start", "--eval-every", "100000", "--checkpoint-every", "100000", "--learning-starts",
              "100", "--no-progress", "--quick-eval"]


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    env.update(extra)
    return env


def run_cli(module: str, *args: str, cwd: Path, timeout: float = 120, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, env=_env(**env), capture_output=True,
                          text=True, timeout=timeout)


_STARTED: list[subprocess.Popen] = []


@pytest.fixture(autouse=True)
def _end_what_a_test_started():
    """A failed test does not leave its CLI running: its process group is killed at teardown."""
    yield
    while _STARTED:
        proc = _STARTED.pop()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()


def start_cli(module: str, *args: str, cwd: Path, argv: list[str] | None = None, **env: str) -> subprocess.Popen:
    """The CLI in its own session (so that a signal to its process group reaches it and its workers only)."""
    cmd = argv or [sys.executable, "-m", module, *args]
    proc = subprocess.Popen(cmd, cwd=cwd, env=_env(**env), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    _STARTED.append(proc)
    return proc


def wait_for(condition: Callable[[], object], timeout: float, what: str, proc: subprocess.Popen | None = None):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        value = condition()
        if value:
            return value
        if proc is not None and proc.poll() is not None:
            out, err = proc.communicate()
            raise AssertionError(f"the process ended (code {proc.returncode}) before {what}:\n{err[-3000:]}")
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _children() -> dict[int, list[int]]:
    tree: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if fields[0] != "Z":  # a zombie has ended
                tree.setdefault(int(fields[1]), []).append(int(entry.name))
    return tree


def descendants(pid: int) -> set[int]:
    """The live processes below ``pid`` (workers, the forkserver, the resource tracker)."""
    tree, out, todo = _children(), set(), [pid]
    while todo:
        for child in tree.get(todo.pop(), []):
            out.add(child)
            todo.append(child)
    return out


def alive(pids: set[int]) -> set[int]:
    tree = _children()
    live = {p for kids in tree.values() for p in kids}
    return pids & live


def listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


# ---------------------------------------------------------------------------------------------------- scara-eval


@pytest.fixture()
def places(tmp_path: Path) -> dict[str, Path]:
    """A home folder, a working directory two levels down elsewhere, a plain folder: each with a file to keep."""
    home = tmp_path / "home"
    work = tmp_path / "projects" / "work"
    home.mkdir()
    work.mkdir(parents=True)
    (home / "keep-home.txt").write_text("mine")
    (work / "keep-work.txt").write_text("mine")
    plain = tmp_path / "plain"
    plain.mkdir()
    (plain / "keep-plain.txt").write_text("mine")
    return {"home": home, "work": work, "plain": plain}


@pytest.mark.parametrize("target, reason", [
    (".", "current directory"), ("..", "current directory"), ("HOME", "home folder"),
    ("PLAIN", "no .scara-eval-result marker"),
])
def test_force_never_removes_the_working_directory_its_parents_home_or_a_folder_it_did_not_create(
        places, target, reason):
    out = {"HOME": str(places["home"]), "PLAIN": str(places["plain"])}.get(target, target)
    res = run_cli("scara_evals", *ONE_JOB, "--out", out, "--force", cwd=places["work"], HOME=str(places["home"]))
    assert res.returncode == 1, res.stderr
    assert reason in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    for name, folder in places.items():
        assert (folder / f"keep-{name}.txt").read_text() == "mine"


def test_force_replaces_a_previous_result_and_every_result_carries_its_marker(tmp_path):
    first = run_cli("scara_evals", *ONE_JOB, "--out", "ev", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    marker = json.loads((tmp_path / "ev" / ".scara-eval-result").read_text())
    assert marker["tool"] == "scara-eval"
    second = run_cli("scara_evals", *ONE_JOB, "--out", "ev", "--force", cwd=tmp_path)
    assert second.returncode == 0, second.stderr
    again = json.loads((tmp_path / "ev" / ".scara-eval-result").read_text())
    assert again["pid"] != marker["pid"] and (tmp_path / "ev" / "metrics.json").is_file()
    assert listing(tmp_path) == sorted(["ev", *(f"ev/{n}" for n in ("metrics.json", "metrics.csv", "report.md",
                                                                     ".scara-eval-result"))])


def _other_filesystem(than: Path) -> Path:
    for candidate in (Path("/dev/shm"), Path("/run/user") / str(os.getuid())):
        if candidate.is_dir() and os.access(candidate, os.W_OK) and \
                candidate.stat().st_dev != than.stat().st_dev:
            return candidate
    pytest.skip("no writable folder on another filesystem than the test's temporary folder")


def test_tmpdir_on_another_filesystem_and_missing_parents(tmp_path):
    tmpdir = _other_filesystem(tmp_path) / f"scara-eval-test-{os.getpid()}"
    tmpdir.mkdir()
    try:
        res = run_cli("scara_evals", *ONE_JOB, "--out", "new/sub/dir", cwd=tmp_path, TMPDIR=str(tmpdir))
        assert res.returncode == 0, res.stderr
        assert (tmp_path / "new/sub/dir/metrics.json").is_file()
        assert listing(tmpdir) == [] and listing(tmp_path / "new/sub") == sorted(
            ["dir", *(f"dir/{n}" for n in ("metrics.json", "metrics.csv", "report.md", ".scara-eval-result"))])
    finally:
        for p in sorted(tmpdir.rglob("*"), reverse=True):
            p.rmdir() if p.is_dir() else p.unlink()
        tmpdir.rmdir()


def test_a_second_run_into_the_same_out_refuses_and_the_first_keeps_its_results(tmp_path):
    # (a first run long enough to outlast two more CLIs' start-up: six random paths, each its own reference)
    first = start_cli("scara_evals", *ONE_JOB, "--scenarios", "random", "--seeds", "6", "--out", "ev", cwd=tmp_path)
    # the first run has claimed "ev" once something of it appears beside the name
    wait_for(lambda: [p for p in tmp_path.iterdir() if p.name.startswith(".ev")], 30, "the first run's claim", first)
    for extra in ([], ["--force"]):
        second = run_cli("scara_evals", *ONE_JOB, "--out", "ev", *extra, cwd=tmp_path)
        assert second.returncode == 1 and "another scara-eval run" in second.stderr, second.stderr
    out, err = first.communicate(timeout=120)
    assert first.returncode == 0, err
    assert json.loads((tmp_path / "ev" / ".scara-eval-result").read_text())["pid"] == first.pid
    late = run_cli("scara_evals", *ONE_JOB, "--out", "ev", cwd=tmp_path)
    assert late.returncode == 1 and "exists" in late.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["ev"]


def test_after_sigkill_the_next_run_into_the_same_out_works_and_names_the_leftover(tmp_path):
    killed = start_cli("scara_evals", *ONE_JOB, "--out", "ev", cwd=tmp_path)
    partial = wait_for(lambda: list(tmp_path.glob(".ev.partial-*")), 30, "the partial folder", killed)
    killed.kill()  # nothing can run on SIGKILL: the partial folder stays, the lock dies with the process
    killed.communicate()
    res = run_cli("scara_evals", *ONE_JOB, "--out", "ev", cwd=tmp_path)
    assert res.returncode == 0 and f"note: {partial[0]} was left by a run that was killed" in res.stderr
    assert (tmp_path / "ev" / "metrics.json").is_file() and partial[0].is_dir()  # not removed: not this run's
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["ev", partial[0].name])


def test_two_default_runs_started_in_the_same_second_get_two_folders(tmp_path):
    # both runs see the same clock: the default name is the same for both
    code = ("import sys, time; real = time.strftime; "
            "time.strftime = lambda f, *a: 'eval-20000101-000000' if f.startswith('eval-') else real(f, *a); "
            "from scara_evals.cli import main; sys.exit(main(sys.argv[1:]))")
    procs = [start_cli("", cwd=tmp_path, argv=[sys.executable, "-c", code, *ONE_JOB]) for _ in range(2)]
    for p in procs:
        out, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
    folders = sorted(p.name for p in (tmp_path / "results").iterdir())
    assert folders == ["eval-20000101-000000", "eval-20000101-000000-2"]
    pids = {json.loads((tmp_path / "results" / f / ".scara-eval-result").read_text())["pid"] for f in folders}
    assert pids == {p.pid for p in procs}


@pytest.mark.parametrize("sig, to_group, code", [(signal.SIGTERM, False, 143), (signal.SIGINT, True, 130)],
                         ids=["SIGTERM-to-the-process", "Ctrl-C-to-the-group"])
def test_a_signal_ends_the_workers_and_leaves_nothing(tmp_path, sig, to_group, code):
    args = ["--controllers", "pd_gravity,inverse_dynamics", "--ik", "none", "--scenarios", "sweep", "--workers", "2",
            "--no-figures", "--quiet", "--out", "ev"]
    proc = start_cli("scara_evals", *args, cwd=tmp_path)
    # its forkserver, resource tracker and two workers are up; let the workers get into their first jobs
    workers = wait_for(lambda: d if len(d := descendants(proc.pid)) >= 4 else None, 60, "the workers", proc)
    time.sleep(1.5)
    workers = descendants(proc.pid) | workers
    t0 = time.monotonic()
    os.killpg(proc.pid, sig) if to_group else proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    t_exit = time.monotonic() - t0
    wait_for(lambda: not alive(workers), 30, "the workers to end")  # a hang guard, not a speed figure
    t_workers = time.monotonic() - t0
    print(f"\n{sig.name}: main exited after {t_exit:.2f} s, every worker ended after {t_workers:.2f} s")
    assert proc.returncode == code, err
    assert "interrupted" in err and "Traceback" not in err, err
    assert listing(tmp_path) == []


def _ray_tasks_running() -> set[int]:
    """The processes running a task of scara-eval --ray (Ray names a worker ``ray::unit_task`` while it runs one)."""
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if b"ray::unit_task" in (entry / "cmdline").read_bytes():
                    found.add(int(entry.name))
            except OSError:
                continue
    return found


def test_sigterm_under_ray_exits_143_with_the_interrupted_line_and_leaves_no_process(tmp_path):
    """ray.init replaces the SIGTERM handler (Python's sys.exit, then its C++ handler's stack dump and exit 1):
    the command's own is put back, so --ray ends as a local run does. A local Ray of this machine's CPUs (2 here)."""
    args = ["--ray", "--controllers", "pd_gravity,inverse_dynamics", "--ik", "none", "--scenarios", "sweep",
            "--no-figures", "--quiet", "--out", "ev"]
    proc = start_cli("scara_evals", *args, cwd=tmp_path)
    # Ray's processes (GCS, raylet, its workers) are the command's descendants; wait until a task runs
    tasks = wait_for(lambda: _ray_tasks_running() & descendants(proc.pid), 120, "a Ray task to run", proc)
    time.sleep(1.0)
    started = descendants(proc.pid) | tasks
    direct = set(map(int, subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True,
                                         text=True).stdout.split()))
    assert direct and direct <= started
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    wait_for(lambda: not alive(started), 30, "Ray's processes to end")  # a hang guard
    assert proc.returncode == 143, err
    assert "scara-eval: interrupted (SIGTERM); no results written" in err, err
    assert "Traceback" not in err and "SIGTERM received" not in err, err  # (Ray's C++ dump)
    assert listing(tmp_path) == []


#: an evaluation on a local Ray (ray.init() of this machine's CPUs: 2 here) that lasts long enough to be stopped
RAY_EVAL = ["--ray", "--controllers", "pd_gravity,inverse_dynamics", "--ik", "none", "--scenarios", "sweep",
            "--no-figures", "--quiet", "--out", "ev"]


def group(pgid: int) -> set[int]:
    """The live processes of the process group ``pgid`` (Ray's processes stay in the group of the command that
    starts them, whichever parent they end up with)."""
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z" and int(fields[2]) == pgid:
                found.add(int(entry.name))
    return found


def _ray_started(proc: subprocess.Popen, task: str, timeout: float = 120) -> set[int]:
    """Once a Ray task named ``task`` runs below ``proc`` (and a second more): the processes below ``proc``."""
    def running() -> set[int]:
        return {p for p in descendants(proc.pid) if task.encode() in _cmdline(p)}
    tasks = wait_for(running, timeout, f"a Ray task {task} to run", proc)
    time.sleep(1.0)
    return descendants(proc.pid) | tasks


def _cmdline(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""


def test_ctrl_c_under_ray_exits_130_with_the_interrupted_line_and_leaves_no_process(tmp_path):
    """Ctrl-C (SIGINT to the process group: Ray's processes get it too) under --ray ends as without it."""
    proc = start_cli("scara_evals", *RAY_EVAL, cwd=tmp_path)
    started = _ray_started(proc, "ray::unit_task")
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    wait_for(lambda: not alive(started) and group(proc.pid) == set(), 30, "Ray's processes to end")
    assert proc.returncode == 130, err
    assert "scara-eval: interrupted (SIGINT); no results written" in err, err
    assert "Traceback" not in err, err
    assert listing(tmp_path) == []


def _terminated(proc: subprocess.Popen, started: set[int]) -> str:
    """SIGTERM to ``proc``; its stderr, once it, the processes of ``started`` and its group have ended; exit 143."""
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    wait_for(lambda: not alive(started) and not group(proc.pid), 30, "Ray's processes to end")
    assert proc.returncode == 143, err
    return err


def test_sigterm_while_ray_starts_exits_143_with_the_interrupted_line_and_leaves_no_process(tmp_path):
    """A SIGTERM while ray.init runs (its raylet is up, no task yet) meets Ray's own handler, a sys.exit(15): the
    command exited 15 without a word; the signal is handed to the command's handler (scara_evals.ray_cluster)."""
    proc = start_cli("scara_evals", *RAY_EVAL, cwd=tmp_path)
    wait_for(lambda: any(b"raylet" in _cmdline(p) for p in descendants(proc.pid)), 120, "Ray's raylet", proc)
    started = descendants(proc.pid)
    err = _terminated(proc, started)
    assert "scara-eval: interrupted (SIGTERM); no results written" in err, err
    assert "Traceback" not in err and "SIGTERM received" not in err, err
    assert listing(tmp_path) == []


@pytest.mark.parametrize("leads", [True, False], ids=["leading-its-process-group", "in-its-callers-group"])
def test_sigkill_under_ray_leaves_no_process_no_open_pipe_and_the_previous_result(tmp_path, leads):
    """A SIGKILL of scara-eval --ray --force (nothing runs in it): the local Ray it started ends within 30 s --
    Ray's agents outlived it by more than 40 s before (scara_evals.lifeline.swept) --, nothing holds its pipes
    open (communicate() returns), and the result it was replacing is as it was. Either as a shell's job (its own
    process group) or inside its caller's group (then the group's other process, here a `sleep`, is not touched)."""
    first = run_cli("scara_evals", *ONE_JOB, "--out", "ev", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    before = {p: (tmp_path / p).read_bytes() for p in listing(tmp_path) if (tmp_path / p).is_file()}
    holder = None if leads else subprocess.Popen(["sleep", "300"], process_group=0)
    try:
        if leads:
            proc = start_cli("scara_evals", *RAY_EVAL, "--force", cwd=tmp_path)
        else:
            proc = subprocess.Popen([sys.executable, "-m", "scara_evals", *RAY_EVAL, "--force"], cwd=tmp_path,
                                    env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                    process_group=holder.pid)
        pgid, spare = (proc.pid, set()) if leads else (holder.pid, {holder.pid})
        started = _ray_started(proc, "ray::unit_task")
        assert any(b"raylet" in _cmdline(p) for p in started), "a local Ray of the command's own"
        t0 = time.monotonic()
        proc.kill()
        out, err = proc.communicate(timeout=30)  # every holder of its stdout and stderr has ended
        wait_for(lambda: not alive(started) and not group(pgid) - spare, 30, "Ray's processes to end")
        print(f"\nSIGKILL: every process of the command's Ray ended within {time.monotonic() - t0:.2f} s")
        assert holder is None or holder.poll() is None, "a process of the caller's group was killed"
        after = {p: (tmp_path / p).read_bytes() for p in listing(tmp_path) if (tmp_path / p).is_file()
                 and not p.startswith(".ev.")}
        assert after == before  # the previous result, intact (its partial folder and free lock stay beside it)
    finally:
        if holder is not None:
            os.killpg(holder.pid, signal.SIGKILL)
            holder.wait()


# --------------------------------------------------------------------------------------------------- scara-train


#: a tiny scara-train run that would last: small nets, a short window, one training path
TINY_LONG = ["--steps", "100000", "--learning-starts", "50", "--eval-every", "100000", "--checkpoint-every", "80",
             "--no-eval-at-start", "--quick-eval", "--n-train-paths", "1", "--window", "0.5", "--buffer-size", "1000",
             "--batch-size", "16", "--net", "8", "--no-progress"]


def test_sigterm_of_seeds_on_ray_exits_143_with_the_interrupted_line_and_leaves_no_process(tmp_path):
    """scara-train --seeds --ray under SIGTERM: 143 and the interrupted line, as without Ray (Ray's SIGTERM
    handler, a sys.exit, is replaced by the command's); each seed's folder keeps a checkpoint to resume."""
    proc = start_cli("scara_training", "--out", "x", "--seeds", "0-1", "--ray", *TINY_LONG, cwd=tmp_path)
    started = _ray_started(proc, "ray::seed_task", timeout=180)
    wait_for(lambda: list(tmp_path.glob("x/seed-*/state.json")), 120, "a seed's first checkpoint", proc)
    err = _terminated(proc, started)
    assert "interrupted (SIGTERM); the run folder keeps its last checkpoint" in err, err
    assert "Traceback" not in err, err
    assert list(tmp_path.glob("x/seed-*/state.json"))


def test_sigterm_of_scara_tune_exits_143_with_the_interrupted_line_and_leaves_no_process(tmp_path):
    """scara-tune under SIGTERM: 143 and one line, not Ray's sys.exit; no process of its local Ray left."""
    (tmp_path / "space.toml").write_text(
        "[train]\nsteps = 100000\nlearning_starts = 50\neval_every = 100000\ncheckpoint_every = 80\n"
        "quick_eval = true\nn_train_paths = 1\nwindow = 0.5\nbuffer_size = 1000\nbatch_size = 16\nnet = [8]\n"
        "[search]\nlearning_rate = { choice = [1e-3, 3e-4] }\n[tune]\nsamples = 1\n")
    tune = "import sys; from scara_training.entry import scara_tune; sys.exit(scara_tune())"  # (the command)
    proc = start_cli("", cwd=tmp_path, argv=[sys.executable, "-c", tune, "--space", "space.toml", "--out", "tune"])
    wait_for(lambda: list(tmp_path.glob("tune/trials/*/state.json")), 240, "a trial's first checkpoint", proc)
    time.sleep(1.0)
    started = descendants(proc.pid)
    err = _terminated(proc, started)
    assert "scara-tune: interrupted (SIGTERM)" in err, err
    assert "Traceback" not in err, err
    assert not (tmp_path / "tune" / "best.toml").exists()


def _read(run: Path) -> dict:
    """state.json, and the step of every part of the checkpoint it names."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.save_util import load_from_pkl

    state = json.loads((run / "state.json").read_text())
    ckpt = run / state["checkpoint"]
    steps = {"model": SAC.load(ckpt / "model.zip", device="cpu").num_timesteps,
             "final.zip": SAC.load(run / "final.zip", device="cpu").num_timesteps}
    if (ckpt / "replay_buffer.pkl").is_file():
        buf = load_from_pkl(ckpt / "replay_buffer.pkl")
        steps["buffer"] = (buf.buffer_size if buf.full else buf.pos) * buf.n_envs
    history = json.loads((ckpt / "eval.json").read_text())
    assert history == json.loads((run / "eval.json").read_text())
    assert all(h["steps"] <= state["step"] for h in history)
    return {"state": state, "steps": steps, "history": history}


def _past_step(run: Path, step: int, proc: subprocess.Popen) -> None:
    """Wait until the run has committed a checkpoint at ``step`` or later, then a little more (mid-training)."""

    def committed() -> int:
        try:
            return json.loads((run / "state.json").read_text())["step"]
        except (OSError, ValueError):
            return -1

    wait_for(lambda: committed() >= step, 120, f"a checkpoint at step {step}", proc)
    time.sleep(0.5)


def test_ctrl_c_with_two_envs_keeps_model_buffer_and_history_at_one_step(tmp_path):
    run = tmp_path / "run"
    proc = start_cli("scara_training", "--out", "run", "--steps", "100000", "--n-envs", "2", *TINY_TRAIN,
                     "--eval-every", "120", cwd=tmp_path)  # (the last --eval-every counts)
    _past_step(run, 120, proc)
    time.sleep(2.0)  # steps past the checkpoint, on a loaded machine too: the stop must fall between two checkpoints
    workers, t0 = descendants(proc.pid), time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the workers get it too
    out, err = proc.communicate(timeout=60)
    print(f"\nCtrl-C: scara-train exited after {time.monotonic() - t0:.2f} s")
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "BrokenPipeError" not in err, err
    summary = json.loads(out[out.index("{"):])
    assert summary["interrupted"] and summary["signal"] == "SIGINT"
    wait_for(lambda: not alive(workers), 30, "the env workers to end")
    got = _read(run)
    step = got["state"]["step"]
    assert step > 120 and summary["steps"] == step and got["history"][0]["steps"] == 120
    assert got["steps"] == {"model": step, "final.zip": step, "buffer": step}
    assert not [p for p in listing(run) if "partial" in p or ".tmp" in p]


def test_sigterm_during_set_up_leaves_nothing_and_during_training_a_resumable_run(tmp_path):
    run = tmp_path / "run"
    args = ("--out", "run", "--steps", "100000", *TINY_TRAIN)
    proc = start_cli("scara_training", *args, cwd=tmp_path)
    wait_for(lambda: list(tmp_path.iterdir()), 60, "the run to start writing", proc)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert listing(tmp_path) == [], "an interrupted set-up leaves nothing: the next run starts clean"
    # the same --out again: a new run, stopped by SIGTERM while it trains
    proc = start_cli("scara_training", *args, "--checkpoint-every", "100", cwd=tmp_path)
    _past_step(run, 100, proc)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    print(f"\nSIGTERM: scara-train exited after {time.monotonic() - t0:.2f} s")
    assert proc.returncode == 143, err
    got = _read(run)
    step = got["state"]["step"]
    assert got["steps"] == {"model": step, "final.zip": step, "buffer": step} and step > 0
    config, state = (run / "config.json").read_bytes(), (run / "state.json").read_bytes()
    # a resume that cannot run changes nothing
    res = run_cli("scara_training", "--out", "run", "--resume", "--steps", str(step), "--no-progress", cwd=tmp_path)
    assert res.returncode == 1 and f"must be > {step}" in res.stderr, res.stderr
    assert (run / "config.json").read_bytes() == config and (run / "state.json").read_bytes() == state
    res = run_cli("scara_training", "--out", "run", "--resume", "--steps", str(step + 30), "--no-progress",
                  cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert _read(run)["state"]["step"] == step + 30 and (run / "config.json").read_bytes() == config
