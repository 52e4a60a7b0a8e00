"""MuJoCo's ``mj_step`` called from a compiled kernel, so that one arm's whole env step is one call from Python.

A kernel takes the address of ``mj_step`` (:data:`MJ_STEP`, found once per process in the ``libmujoco`` that the
``mujoco`` module loaded) and the addresses of an ``MjModel`` and an ``MjData`` (their ``_address``) as integers,
and :func:`mj_step` calls it through a C function pointer. The addresses are arguments, never constants of the
compiled code, so the kernels cache on disk like every other (:mod:`scara_gym.compiled`). The call is the C
function the Python binding ``mujoco.mj_step`` calls: the same state to the bit (tests/test_compiled.py).

The caller keeps the model and the data alive for the call (the plant holds them). A MuJoCo error inside
``mj_step`` (``mju_error``: its arena exhausted, which this model's size never reaches, or a model option made
invalid by hand, e.g. ``model.opt.integrator = 99``) ends the process with MuJoCo's message instead of raising
``mujoco.FatalError`` as the binding does. Setting :data:`MJ_STEP` to 0 before an env is made (or unpickled) makes
it step through the binding. This module is the one place of the project that
takes MuJoCo's addresses (tests/test_packaging.py); if the library file is not found, :data:`MJ_STEP` is 0 and the
envs step through the binding (the same bits, slower).
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any

import mujoco
from llvmlite import ir  # type: ignore[import-untyped]
from numba import types
from numba.extending import intrinsic


def _address() -> int:
    """The address of ``mj_step`` in the ``libmujoco`` beside the ``mujoco`` module (already loaded by it: dlopen
    returns that copy), or 0 if this install has no such file (then the envs step through the binding)."""
    folder = Path(mujoco.__file__).parent
    found = sorted(folder.glob("libmujoco.so*")) + sorted(folder.glob("libmujoco*.dylib")) + \
        sorted(folder.glob("mujoco*.dll"))
    try:
        return ctypes.cast(ctypes.CDLL(str(found[0])).mj_step, ctypes.c_void_p).value or 0
    except (IndexError, OSError, AttributeError):
        return 0


#: The address of ``void mj_step(const mjModel*, mjData*)`` in this process (0: not found).
MJ_STEP: int = _address()


def addresses(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[int, int, int] | None:
    """(mj_step, ``model``, ``data``) as the kernels take them; None without :data:`MJ_STEP`."""
    return (MJ_STEP, model._address, data._address) if MJ_STEP else None


def _mj_step(typingctx, function, model, data):
    """``mj_step(model, data)`` of the C function at ``function``, the three given as int64 addresses (kernels
    only)."""
    if not all(isinstance(a, types.Integer) for a in (function, model, data)):
        return None

    def codegen(context, builder, signature, args):
        pointer = ir.IntType(8).as_pointer()
        callee = builder.inttoptr(args[0], ir.FunctionType(ir.VoidType(), [pointer, pointer]).as_pointer())
        builder.call(callee, [builder.inttoptr(args[1], pointer), builder.inttoptr(args[2], pointer)])
        return context.get_dummy_value()

    return types.void(function, model, data), codegen


#: ``mj_step(function, model, data)`` in a kernel: :func:`_mj_step`'s call
mj_step: Any = intrinsic(_mj_step)
