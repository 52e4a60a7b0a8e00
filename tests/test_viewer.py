"""render_mode="human": real-time pacing (a fake clock), closing, the headless error, and the real viewer under Xvfb."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import scara_gym  # noqa: E402, F401
from scara_gym.viewer import MAX_LAG, HumanViewer, RealTime, check_display  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DT = 0.01  # s, the control period of these tests


class FakeClock:
    """Wall time [s] that moves only when slept on (plus ``oversleep`` [s] per sleep) or advanced by hand."""

    def __init__(self, oversleep: float = 0.0) -> None:
        self.t, self.oversleep, self.slept = 100.0, oversleep, []

    def __call__(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        assert seconds > 0
        self.slept.append(seconds)
        self.t += seconds + self.oversleep


class FakeHandle:
    """What ``mujoco.viewer.launch_passive`` returns, without a window."""

    def __init__(self, clock: FakeClock | None = None) -> None:
        self.clock, self.syncs, self.closes, self.sync_times = clock, 0, 0, []

    def is_running(self) -> bool:
        return self.closes == 0

    def sync(self) -> None:
        self.syncs += 1
        self.sync_times.append(self.clock() if self.clock else None)

    def close(self) -> None:
        self.closes += 1


def human_env(clock: FakeClock, handles: list):
    """A human-mode env whose viewer is a :class:`FakeHandle` paced by ``clock``."""
    env = gym.make("Scara-Track-v0", render_mode="human", control_dt=DT)
    u = env.unwrapped

    def launch(model, data):
        handles.append(FakeHandle(clock))
        return handles[-1]

    u.viewer = HumanViewer(u.model, u.data, clock=clock, sleep=clock.sleep, launch=launch)
    return env


# ---- the schedule ----
def test_the_schedule_waits_until_wall_time_has_caught_up_with_sim_time():
    clock = FakeClock()
    rt = RealTime(clock, clock.sleep)
    start = clock()
    for k in range(200):
        rt.wait(k * DT)
        assert clock() - start == pytest.approx(k * DT, abs=1e-9)
        clock.t += 0.3 * DT  # the step's own work
    assert sum(clock.slept) == pytest.approx(199 * 0.7 * DT)


def test_oversleeping_does_not_accumulate_the_schedule_is_drift_free():
    clock = FakeClock(oversleep=0.4 * DT)  # every sleep lasts 40 % of a step too long
    rt = RealTime(clock, clock.sleep)
    start = clock()
    for k in range(200):
        rt.wait(k * DT)
    assert clock() - start == pytest.approx(199 * DT + 0.4 * DT)  # sleep(dt) per step would give 199 · 1.4 · dt


def test_a_lag_longer_than_max_lag_restarts_the_schedule_instead_of_racing_to_catch_up():
    clock = FakeClock()
    rt = RealTime(clock, clock.sleep)
    rt.wait(0.0)
    rt.wait(DT)
    clock.t += 10 * MAX_LAG  # a debugger pause
    assert rt.wait(2 * DT) == 0.0  # late: shown at once, and the schedule restarts from it
    assert rt.wait(3 * DT) == pytest.approx(DT)  # the next frames are paced again, one dt apart


def test_a_small_lag_is_made_up_on_the_same_schedule():
    clock = FakeClock()
    rt = RealTime(clock, clock.sleep)
    rt.wait(0.0)
    clock.t += 3 * DT  # one slow step, well under MAX_LAG
    assert rt.wait(DT) == 0.0 and rt.wait(2 * DT) == 0.0
    assert rt.wait(4 * DT) == pytest.approx(DT)


# ---- the env in human mode ----
def test_human_mode_plays_steps_in_real_time_from_the_episode_start():
    clock, handles = FakeClock(), []
    env = human_env(clock, handles)
    env.reset(seed=0)
    start = clock()
    n = 30
    for _ in range(n):
        _, _, terminated, truncated, _ = env.step(np.zeros(4, dtype=np.float32))
        assert not (terminated or truncated)
    assert clock() - start == pytest.approx(n * DT)  # n steps of dt took n·dt of (fake) wall time
    (handle,) = handles
    assert handle.syncs == n + 1  # the reset frame and one per step
    assert np.diff(handle.sync_times) == pytest.approx(np.full(n, DT))
    env.close()


def test_a_reset_restarts_the_schedule():
    clock, handles = FakeClock(), []
    env = human_env(clock, handles)
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.zeros(4, dtype=np.float32))
    clock.t += 0.05  # time between episodes (under MAX_LAG): not owed to the next episode
    env.reset(seed=1)
    before = clock()
    env.step(np.zeros(4, dtype=np.float32))
    assert clock() - before == pytest.approx(DT)
    assert len(handles) == 1  # one window for both episodes
    env.close()


def test_close_closes_the_viewer_once_and_is_idempotent():
    clock, handles = FakeClock(), []
    env = human_env(clock, handles)
    env.close()  # before any render: nothing to close
    env.reset(seed=0)
    env.step(np.zeros(4, dtype=np.float32))
    env.close()
    env.close()
    assert [h.closes for h in handles] == [1]


def test_a_window_the_user_closed_is_not_reopened_and_no_longer_paces():
    clock, handles = FakeClock(), []
    env = human_env(clock, handles)
    env.reset(seed=0)
    handles[0].closes = 1  # the user closed the window
    before = clock()
    for _ in range(5):
        env.step(np.zeros(4, dtype=np.float32))
    assert clock() == before and len(handles) == 1
    env.close()


# ---- headless ----
@pytest.mark.parametrize("environ", [{}, {"MUJOCO_GL": "egl"}, {"MUJOCO_GL": "osmesa", "DISPLAY": ""}])
def test_check_display_without_a_display_raises_naming_mujoco_gl_and_display(environ):
    with pytest.raises(RuntimeError, match="DISPLAY") as err:
        check_display(environ, platform="linux")
    message = str(err.value)
    assert "MUJOCO_GL" in message and "rgb_array" in message and "xvfb-run" in message


@pytest.mark.parametrize("environ, platform", [({"DISPLAY": ":0"}, "linux"),
                                               ({"WAYLAND_DISPLAY": "wayland-0"}, "linux"), ({}, "darwin"),
                                               ({}, "win32")])
def test_check_display_passes_with_a_display_or_off_linux(environ, platform):
    check_display(environ, platform=platform)


HUMAN_SCRIPT = """
import time, gymnasium as gym, numpy as np, scara_gym
env = gym.make("Scara-Track-v0", render_mode="human", control_dt={dt})
env.reset(seed=0)  # opens the window (seconds under Xvfb): the schedule starts at its first frame
t0, sim = time.perf_counter(), 0.0
for _ in range({steps}):
    _, _, terminated, truncated, _ = env.step(np.zeros(4, dtype=np.float32))
    sim += env.unwrapped.dt
    if terminated or truncated:
        env.reset()
wall = time.perf_counter() - t0
env.close()
print(f"wall={{wall:.4f}} sim={{sim:.4f}}")
"""


def run_script(code: str, command: tuple[str, ...] = (), **environ: str | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.update({"PYTHONPATH": str(ROOT)})
    env.update({k: v for k, v in environ.items() if v is not None})
    return subprocess.run([*command, sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          env=env, cwd=ROOT)


@pytest.mark.parametrize("gl, display", [("egl", None), ("osmesa", None), ("egl", ":7919")],
                         ids=["egl-no-display", "osmesa-no-display", "egl-display-without-server"])
def test_headless_human_mode_raises_a_python_error_not_a_native_abort(gl, display):
    res = run_script(HUMAN_SCRIPT.format(dt=DT, steps=5), MUJOCO_GL=gl, DISPLAY=display)
    assert res.returncode == 1, (res.returncode, res.stderr)  # an uncaught Python exception, not a signal
    last = res.stderr.strip().splitlines()[-1]
    assert last.startswith("RuntimeError:") and "MUJOCO_GL" in last and "DISPLAY" in last, res.stderr


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="xvfb-run not installed (.ci/run installs xvfb)")
def test_the_viewer_under_xvfb_plays_in_real_time_and_exits_cleanly():
    steps, dt = 300, 0.005
    res = run_script(HUMAN_SCRIPT.format(dt=dt, steps=steps), ("xvfb-run", "-a", "-s", "-screen 0 800x600x24"),
                     MUJOCO_GL="glfw")
    assert res.returncode == 0, (res.returncode, res.stderr[-2000:])  # was 139 (segfault at exit)
    fields = dict(kv.split("=") for kv in res.stdout.split())
    assert float(fields["sim"]) == pytest.approx(steps * dt)
    assert float(fields["wall"]) >= steps * dt  # was 0.04 s for 2 s of sim


def test_a_pickled_human_env_leaves_its_window_behind_and_shares_its_model():
    import pickle

    env = gym.make("Scara-Track-v0", render_mode="human", control_dt=DT).unwrapped
    env.viewer.handle = FakeHandle()
    clone = pickle.loads(pickle.dumps(env))
    assert clone.viewer.handle is None and env.viewer.handle is not None
    assert clone.viewer.model is clone.model and clone.viewer.data is clone.data
