"""The physical range of every number an env kwarg sets (issue 28): one table, one check.

:func:`bounded` is the env's check of a number (a real, finite, inside its row's [low, high]); docs/env.md's table of
bounds is generated from :data:`BOUNDS`. Ranges are generous: what the robot, the 1 ms step or the task can mean,
not what is sensible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scara_gym.validation import real

MAX_SECONDS = 2000.0  #: the longest time an env kwarg may name [s]: an episode's bound (2 000 000 steps of 1 ms)


@dataclass(frozen=True)
class Bound:
    """[low, high] of a number (``low_open``: low itself excluded), its unit and why."""

    low: float
    high: float
    unit: str
    why: str
    low_open: bool = False

    def text(self) -> str:
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}]"


#: kwarg (or its element) → its bound
BOUNDS: dict[str, Bound] = {
    "control_dt": Bound(0.0, 1.0, "s", "a whole multiple of the 1 ms physics step; at most one control a second",
                        low_open=True),
    "payload_mass": Bound(0.0, 100.0, "kg", "thirty times the report's 3 kg (from about 28 kg the quill's 300 N no "
                          "longer holds the tip up: an episode that shows it)"),
    "hold_time": Bound(0.0, MAX_SECONDS, "s", "an episode's bound"),
    "window": Bound(0.0, MAX_SECONDS, "s", "an episode's bound", low_open=True),
    "init_noise": Bound(0.0, 0.5, "rad, m", "half a radian already leaves most joint ranges' margin"),
    "position_scale": Bound(1e-9, 10.0, "m", "σ_p of the reward: from a nanometre to five reaches"),
    "orientation_scale": Bound(1e-9, 2 * math.pi, "rad", "σ_φ of the reward"),
    "max_position_error": Bound(0.0, 1000.0, "m", "the termination bound (1000 m: none, the arm reaches 1 m)",
                                low_open=True),
    "max_orientation_error": Bound(0.0, 1000.0, "rad", "the termination bound (|e_φ| ≤ π: above π none)",
                                   low_open=True),
    "residual_scale": Bound(0.0, 2.0, "1", "ρ: the residual's share of τ_max (the sum is clipped to ±τ_max)",
                            low_open=True),
    "residual_headroom": Bound(0.0, 1.0, "1", "h: the share of τ_max the residual may take the command to",
                               low_open=True),
    "payload_range": Bound(0.0, 100.0, "kg", "as payload_mass"),
    "friction_range": Bound(0.0, 100.0, "1", "a factor on F_v", low_open=True),
    "force_pulse t_start": Bound(0.0, MAX_SECONDS, "s", "within an episode"),
    "force_pulse duration": Bound(0.0, MAX_SECONDS, "s", "within an episode", low_open=True),
}


def bounded(value: object, name: str, bound: str | None = None) -> float:
    """``value`` as a float inside ``BOUNDS[bound or name]``; ValueError naming ``name`` and the range otherwise."""
    row = BOUNDS[bound or name]
    x = real(value, name)
    low_ok = x > row.low if row.low_open else x >= row.low
    if not (math.isfinite(x) and low_ok and x <= row.high):
        raise ValueError(f"{name} must lie in {row.text()} {row.unit} ({row.why}), got {value!r}")
    return x


def table() -> str:
    """The bounds as a Markdown table (docs/env.md)."""
    rows = ["| kwarg | range | unit | why |", "| --- | --- | --- | --- |"]
    rows += [f"| `{name}` | {b.text()} | {b.unit} | {b.why} |" for name, b in BOUNDS.items()]
    return "\n".join(rows)
