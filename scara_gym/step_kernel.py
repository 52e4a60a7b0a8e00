"""The compiled 1 kHz step of ``Scara-Track-v0`` (``scara_gym/_step.c``), and when the env uses it.

The C step computes exactly what the env's Python step computes — bit for bit, checked by
``tests/test_step_kernel.py`` — in about a third of the time: at a 1 ms control period the Python around
``mj_step`` costs more than the physics. It covers every env without measurement noise or rendering; an inner
controller (a Python callable) is called from C at every physics step. Noise, a render mode, or an install where
the extension did not compile runs the Python step.

``SCARA_GYM_PYTHON_STEP=1`` in the environment turns it off.
"""

from __future__ import annotations

import ctypes
import glob
import os
from functools import cache
from typing import Any

import mujoco

from scara_gym import mjcf

try:
    from scara_gym import _step
except ImportError:  # not compiled (an install without a C compiler): the Python step is used
    _step = None


@cache
def mj_step_address() -> int | None:
    """Address of ``mj_step`` in the libmujoco the ``mujoco`` package has loaded (never a second copy)."""
    folder = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        for path in sorted(glob.glob(os.path.join(folder, pattern))):
            try:
                lib = ctypes.CDLL(path, mode=getattr(os, "RTLD_NOLOAD", 0) | getattr(os, "RTLD_LAZY", 0))
                return ctypes.cast(lib.mj_step, ctypes.c_void_p).value
            except (OSError, AttributeError):
                continue
    return None


def available() -> bool:
    """True when the compiled step can be used in this process."""
    return _step is not None and os.environ.get("SCARA_GYM_PYTHON_STEP", "") in ("", "0") and \
        mj_step_address() is not None


def make(env: Any, action_fn: Any) -> Any | None:
    """A compiled step bound to ``env``'s MjModel/MjData, or None when the env needs the Python step."""
    if not available() or env._noisy or env.render_mode is not None:
        return None
    model, data = env.model, env.data
    if not hasattr(model, "_address") or not hasattr(data, "_address"):  # a mujoco without raw addresses
        return None
    warning = data.warning.number
    bad_qacc = int(mujoco.mjtWarning.mjWARN_BADQACC)
    addresses = (mj_step_address(), model._address, data._address, data.qpos.ctypes.data, data.qvel.ctypes.data,
                 data.ctrl.ctypes.data, warning.ctypes.data + bad_qacc * warning.strides[0])
    return _step.Kernel((model, data), action_fn, addresses, env._substeps, env._effort, env._hot,
                        env._w_eff, env.control_dt, env._obs_low.tolist(), env._obs_high.tolist(),
                        inner=env.inner_controller, residual=env._residual, physics_dt=mjcf.TIMESTEP)
