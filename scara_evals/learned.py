"""What the baselines that learn from the robot are given in an evaluation (scara_baselines.identified): the drive's
datasheet and a model identified on it, from the scenario's drive preset.

The datasheet is the catalogue's, not the simulator's: the elastic joints' stiffness is the harmonic drives'
catalogue value (the industrial preset's, research note §2) on every preset — the worn drive is softer than its
catalogue says — and the loop delay is what the servo's cycle times give: the observation and action delays, half
the 1 ms hold, and the current loop's time constant. The identified model comes from :func:`identify` run once per
preset and process on the robot without payload, with its own draw of the drive (seed :data:`SEED`): the runs it
is used on draw theirs (friction drift, gain errors), as a robot drifts after its identification.
"""

from __future__ import annotations

import functools
import math
from typing import Any

from scara_baselines import LEARNED
from scara_baselines.datasheet import RIGID, Datasheet
from scara_baselines.identification import Identification, identify
from scara_gym import drive as drives
from scara_gym.mjcf import PHYSICS_DT

SEED = 0  #: the identification run's seed (its excitation's design and its drive's draw)


def datasheet_of(drive: str | drives.Drive | None) -> Datasheet:
    """The datasheet of a drive preset or :class:`~scara_gym.drive.Drive` (None: the ideal drive)."""
    preset = drives.resolve(None if drive == "ideal" else drive)
    catalogue = drives.INDUSTRIAL.stiffness
    stiffness = tuple(catalogue[j] if j in preset.elastic else RIGID for j in range(4))
    delay = (preset.observation_delay + preset.action_delay + 0.5) * PHYSICS_DT + max(preset.current_lag)
    return Datasheet(stiffness, delay)  # type: ignore[arg-type]


def identify_kwargs(drive: str | None, position_noise: float = 0.0) -> dict[str, Any]:
    """The env kwargs of an identification run on a drive preset: the robot without payload."""
    kwargs: dict[str, Any] = {"payload_mass": 0.0}
    if position_noise:
        kwargs["position_noise"] = position_noise
    if drive not in (None, "ideal"):
        kwargs["drive"] = drive
    return kwargs


@functools.lru_cache(maxsize=8)
def identified_on(drive: str | None) -> Identification:
    """The identification of the robot on a drive preset (cached per process)."""
    return identify(identify_kwargs(drive), seed=SEED, datasheet=datasheet_of(drive if drive != "ideal" else None))


def preset_of(env: dict[str, Any]) -> Any:
    """The drive preset a run's robot is of: its ``drive``, or the preset its named ``drive_range`` is drawn about
    (a decision: a robot type is identified once, on the preset, whatever unit of the range a run draws)."""
    named = env.get("drive_range")
    if isinstance(named, str) and named in drives.RANGE_PRESETS:
        return drives.RANGE_PRESETS[named]
    return env.get("drive")


def gains_for(name: str, env: dict[str, Any]) -> dict[str, Any]:
    """The keywords a learned baseline ``name`` is made with in a run of ``env`` (``{}`` for the others)."""
    if name not in LEARNED:
        return {}
    drive = preset_of(env)
    if drive is not None and not isinstance(drive, str):
        raise ValueError(f"{name} runs on a drive preset's name (scara_gym.drive.PRESETS), got {drive!r}")
    gains: dict[str, Any] = {"datasheet": datasheet_of(drive)}
    if name.endswith("_identified"):
        gains["identified"] = identified_on(drive).model
    return gains


def policy_loader(env: dict[str, Any]):
    """``base_kwargs`` for :func:`scara_policies.loading.load_policy`: a learned base made for a run of ``env``."""
    return lambda name: gains_for(name, env)


def robot_seconds(name: str, env: dict[str, Any]) -> float:
    """Robot time [s] a baseline used to learn before the run: the identification's, or 0."""
    if not name.endswith("_identified") or name not in LEARNED:
        return 0.0
    seconds = identified_on(preset_of(env)).robot_seconds
    return seconds if math.isfinite(seconds) else 0.0
