"""Importing this module loads every compiled kernel an evaluation calls (:func:`scara_evals.warm.warm`: from the
cache when it exists, ≈ 1 s, else by compiling them).

``scara-eval``'s worker pool names it as its forkserver's preload (:func:`scara_evals.runner.worker_pool`): the
forkserver loads the kernels once and every worker forked from it starts with them, instead of each worker loading
them again (a second or more each, on the critical path of a short evaluation).
"""

from scara_evals.warm import warm

warm()
