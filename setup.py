"""Build of the optional compiled step (scara_gym/_step.c); everything else is in pyproject.toml.

The extension is optional: where it does not compile, the install goes on and the env runs its Python step, which
gives bit-identical episodes (tests/test_step_kernel.py).
"""

import sys

import numpy
from setuptools import Extension, setup

# No FMA contraction and no builtin/fast-math rewrites: the C step must round exactly like the Python one.
FLAGS = [] if sys.platform == "win32" else ["-O2", "-ffp-contract=off", "-fno-fast-math", "-fno-builtin"]

setup(
    ext_modules=[
        Extension(
            "scara_gym._step",
            sources=["scara_gym/_step.c"],
            include_dirs=[numpy.get_include()],
            extra_compile_args=FLAGS,
            libraries=[] if sys.platform == "win32" else ["m"],
            optional=True,
        )
    ]
)
