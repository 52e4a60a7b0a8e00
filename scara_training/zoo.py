"""What RL Zoo's hyper-parameter files (``scara_training/hyperparams/*.yml``) name besides the env wrapper.

:class:`OneTorchThread` is their ``callback``: it puts torch on one thread when the zoo's training starts. The
zoo runs torch with its default thread count (every core), which on this small MLP and a single env mostly makes
the threads wait on each other: the README's SAC line took 7 min 16 s against 34 s with ``OMP_NUM_THREADS=1`` on a
2-core machine.
``scara-train`` sets its own count (``torch_threads``, default 1). For more threads in the zoo, give the
callback ``threads`` in the file (``- scara_training.zoo.OneTorchThread: {threads: 2}``) or drop it.
"""

from __future__ import annotations

from stable_baselines3.common.callbacks import BaseCallback


class OneTorchThread(BaseCallback):
    """An SB3 callback that sets ``torch.set_num_threads(threads)`` (default 1) when training starts."""

    def __init__(self, threads: int = 1, verbose: int = 0):
        super().__init__(verbose)
        if not isinstance(threads, int) or isinstance(threads, bool) or threads < 1:
            raise ValueError(f"threads must be a whole number >= 1, got {threads!r}")
        self.threads = threads

    def _init_callback(self) -> None:
        import torch

        torch.set_num_threads(self.threads)

    def _on_step(self) -> bool:
        return True
