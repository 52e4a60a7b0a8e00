"""``render_mode="human"``: MuJoCo's passive viewer, played in real time and closed cleanly.

The viewer runs in a thread of its own (``mujoco.viewer.launch_passive``); the env only syncs it. Three things the
bare viewer does not do, done here:

- **Real time.** A frame of sim time t [s] since the episode start is shown at wall time t0 + t: a drift-free
  schedule (oversleeping in one step is made up in the next ones). After a lag of more than
  :data:`MAX_LAG` (a pause in a debugger, a slow step) the schedule restarts from the current frame instead of
  playing the missed time at full speed (MuJoCo's own viewer re-syncs the same way, ``MAX_SYNC_MISALIGN``).
- **A clean exit.** ``close()`` asks the viewer to exit *and waits for its thread*; a viewer thread still rendering
  while the interpreter's ``atexit`` terminates GLFW is what made a process end with a segfault. A viewer never
  closed is closed at interpreter exit (before GLFW's own ``atexit`` hook, which was registered earlier).
- **A Python error headless.** Without a display GLFW cannot start, and MuJoCo's viewer then ends the process from
  native code; :func:`check_display` raises a ``RuntimeError`` first.
"""

from __future__ import annotations

import atexit
import os
import sys
import threading
import time
import warnings
from collections.abc import Callable, Mapping
from typing import Any

import mujoco

MAX_LAG = 0.1  #: s; a frame later than this behind its schedule restarts the schedule
CLOSE_TIMEOUT = 5.0  #: s; the longest close() waits for the viewer's thread

HEADLESS_HELP = ("render_mode='human' opens a window and needs a display (DISPLAY or WAYLAND_DISPLAY; xvfb-run gives "
                 "a virtual one). Without one, render with render_mode='rgb_array' and MUJOCO_GL=egl (MUJOCO_GL "
                 "chooses the off-screen backend of rgb_array only)")

Launch = Callable[[mujoco.MjModel, mujoco.MjData], Any]


def check_display(environ: Mapping[str, str] | None = None, platform: str = sys.platform) -> None:
    """Raise ``RuntimeError`` (naming MUJOCO_GL and DISPLAY) unless a window can open here.

    On Linux a window needs DISPLAY (X11) or WAYLAND_DISPLAY; macOS and Windows are left to MuJoCo's viewer
    (macOS's refusal without ``mjpython`` is already a Python error).
    """
    env = os.environ if environ is None else environ
    if not platform.startswith("linux"):
        return
    if not (env.get("DISPLAY") or env.get("WAYLAND_DISPLAY")):
        raise RuntimeError(f"no display: DISPLAY and WAYLAND_DISPLAY are unset (MUJOCO_GL={_gl(env)}). "
                           + HEADLESS_HELP)


def _check_glfw() -> None:
    """Raise ``RuntimeError`` if GLFW cannot start (a DISPLAY naming no server: MuJoCo's viewer would end the
    process); leaves GLFW initialised if it can (the viewer initialises it anyway, and terminates it at exit)."""
    import glfw

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            ok = bool(glfw.init())
        except glfw.GLFWError as err:  # glfw.ERROR_REPORTING = "raise"
            ok, caught = False, [err]  # type: ignore[list-item]  # the reason reads .message or str() of either
    if not ok:
        reason = "; ".join(str(getattr(w, "message", w)) for w in caught) or "glfw.init() failed"
        env = os.environ
        raise RuntimeError(f"the viewer cannot open a window (DISPLAY={env.get('DISPLAY', '')!r}, "
                           f"WAYLAND_DISPLAY={env.get('WAYLAND_DISPLAY', '')!r}, MUJOCO_GL={_gl(env)}: "
                           f"{reason}). " + HEADLESS_HELP)


def _gl(env: Mapping[str, str]) -> str:
    return repr(env["MUJOCO_GL"]) if "MUJOCO_GL" in env else "unset"


def launch_passive(model: mujoco.MjModel, data: mujoco.MjData):
    """MuJoCo's passive viewer of ``model``/``data`` after the display checks (a Python error instead of a native
    exit when no window can open)."""
    check_display()
    if sys.platform.startswith("linux"):  # on macOS GLFW belongs to mjpython's main thread: not probed from here
        _check_glfw()
    import mujoco.viewer

    return mujoco.viewer.launch_passive(model, data)


class RealTime:
    """A drift-free real-time schedule: ``wait(t)`` sleeps until wall time t [s] after the start.

    ``clock`` [s] and ``sleep`` (seconds) are injectable (a fake clock in tests).
    """

    def __init__(self, clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep, max_lag: float = MAX_LAG) -> None:
        self.clock, self.sleep, self.max_lag = clock, sleep, max_lag
        self._t0: float | None = None

    def start(self) -> None:
        """Restart the schedule: the next ``wait(t)`` anchors sim time t at the wall time of that call."""
        self._t0 = None

    def wait(self, sim_time: float) -> float:
        """Sleep until the wall clock reaches sim time ``sim_time`` [s] on the schedule; the time slept [s]."""
        now = self.clock()
        if self._t0 is None or now - (self._t0 + sim_time) > self.max_lag:
            self._t0 = now - sim_time  # first frame, or too late: restart the schedule here
        delay = self._t0 + sim_time - now
        if delay <= 0.0:
            return 0.0
        self.sleep(delay)
        return delay


class HumanViewer:
    """The passive viewer of one model/data, opened at the first frame, paced by :class:`RealTime`.

    ``launch(model, data)`` returns a viewer handle (``sync()``, ``close()``, ``is_running()``); it is
    :func:`launch_passive` unless a test gives a fake one. A window the user closed is not reopened and no longer
    paces the steps.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, *, clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep, launch: Launch | None = None) -> None:
        self.model, self.data = model, data
        self.real_time = RealTime(clock, sleep)
        self.launch = launch
        self.handle: Any = None  # the launcher's viewer handle (mujoco.viewer.Handle: untyped)
        self._threads: list[threading.Thread] = []

    def start(self) -> None:
        """A new episode: its first frame restarts the real-time schedule."""
        self.real_time.start()

    def show(self, sim_time: float) -> None:
        """Show the current state, ``sim_time`` [s] after the episode start, once its wall time has come."""
        if self.handle is None:
            self._open()
        if not self.handle.is_running():
            return
        self.real_time.wait(sim_time)
        self.handle.sync()

    def _open(self) -> None:
        before = set(threading.enumerate())
        self.handle = (self.launch or launch_passive)(self.model, self.data)
        self._threads = [t for t in threading.enumerate() if t not in before]  # the viewer's UI thread
        atexit.register(self.close)  # runs before GLFW's atexit terminate, registered while the viewer opened
        self.real_time.start()  # opening took wall time the schedule must not count

    def close(self) -> None:
        """Close the window and wait for the viewer's thread (at most :data:`CLOSE_TIMEOUT` s); idempotent."""
        if self.handle is None:
            return
        handle, self.handle = self.handle, None
        atexit.unregister(self.close)
        handle.close()
        for thread in self._threads:
            if thread is not threading.current_thread():
                thread.join(CLOSE_TIMEOUT)
        self._threads = []

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["handle"], state["_threads"] = None, []  # a window does not travel; reopened at the next frame
        return state
