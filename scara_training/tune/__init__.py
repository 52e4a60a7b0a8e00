"""``scara-tune``: a Ray Tune search over scara-train settings with the ASHA scheduler (docs/scale.md#scara-tune);
``residual.toml`` beside this file is an example of a search's file (:mod:`scara_training.tune.space`)."""
