"""Residual RL on the SCARA (stable-baselines3, torch: the ``train`` extra). The shipped method is a SAC residual on
the adaptive controller (TrainConfig's defaults, ``configs/residual_adaptive.toml``); ``scara-train`` (:mod:`.cli`)
trains it or a variant into a run folder (:mod:`.train`), several seeds (:mod:`.seeds`), ``scara-tune`` searches."""
