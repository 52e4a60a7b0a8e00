"""Residual RL on top of inverse dynamics (stable-baselines3, torch: the ``train`` extra)."""
