"""Imported by the evaluation pool's forkserver as it starts, and only there: ties it to the command
(:func:`scara_evals.lifeline.die_with_parent`)."""

from scara_evals.lifeline import die_with_parent

die_with_parent()
