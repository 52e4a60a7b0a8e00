"""Scenarios are data: env kwargs, how many seeds, and how the policy is run.

``mode="inner"`` runs a baseline as the env's 1 kHz inner controller (it sees the true state; on a drive, the motor
encoders' reading);
``mode="policy"`` runs it as a Gymnasium policy on the measured state in ``info`` (needed for measurement noise).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

#: The tables' label of a condition's env kwarg: (column header, format); other kwargs show as ``name=value``.
CONDITION_COLUMNS: dict[str, tuple[str, str]] = {"payload_mass": ("payload kg", "{:g}"), "trajectory": ("path", "{}")}

#: The ``pick_place`` scenario's points (0-based indices into the report's 21): picked at point 4 (t = 6 s), put
#: down at point 14 (t = 26 s).
PICK_PLACE_REPORT = (3, 13)



@dataclass(frozen=True)
class Scenario:
    """A scenario as data: what it is, the ``Scara-Track-v0`` kwargs of its runs, how many seeds, how a baseline is
    run (``"inner"``: the env's 1 kHz inner controller; ``"policy"``: a Gymnasium policy on the measured state), and
    the payloads of a sweep (each a condition of its own)."""

    description: str
    env: Mapping[str, Any]
    seeds: int = 1
    mode: Literal["inner", "policy"] = "inner"
    payloads: tuple[float, ...] | None = None

    @property
    def runs(self) -> int:
        """Runs per controller: seeds × payloads."""
        return self.seeds * len(self.payloads or (None,))


#: name → its :class:`Scenario`.
SCENARIOS: dict[str, Scenario] = {
    "report": Scenario("the report's path, 3 kg payload unknown to the controllers",
               env={"payload_mass": 3.0}, seeds=1, mode="inner"),
    "nominal": Scenario("the report's path, 3 kg payload known to the controllers' model",
                env={"payload_mass": 3.0, "payload_known": True}, seeds=1, mode="inner"),
    "heavy": Scenario("the report's path, 6 kg payload unknown (twice the report's)",
              env={"payload_mass": 6.0}, seeds=1, mode="inner"),
    "noisy": Scenario("the report's path, 3 kg unknown, encoder noise 1e-5 rad/m and velocity noise "
                             "1e-3 rad/s on what the controllers measure",
              env={"payload_mass": 3.0, "position_noise": 1e-5, "velocity_noise": 1e-3}, seeds=1,
              mode="policy"),
    "random": Scenario("seeded random paths with payloads drawn in [1, 5] kg, unknown",
               env={"trajectory": "random", "payload_range": (1.0, 5.0)}, seeds=5, mode="inner"),
    "random_empty": Scenario("the random scenario's paths without payload: the nominal model is exact (a "
                                    "learned residual must stay out of the way)",
                     env={"trajectory": "random", "payload_mass": 0.0}, seeds=5, mode="inner"),
    "sweep": Scenario("the report's path with payloads 0..6 kg, unknown (RMS error against payload)",
              env={}, seeds=1, mode="inner", payloads=(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)),
    # robustness (scara_gym.disturbances; not in scara-eval's default list)
    "pick_place": Scenario("the report's path; a 3 kg payload, unknown, picked up at point 4 (0.7, -0.1, 0) m "
                                  "at t = 6 s (the first point marked stop after the start) and put down at point "
                                  "14 (0.05, -0.3, 0.45) m at t = 26 s: no payload before and after",
                   env={"payload_mass": 3.0, "pick_place": PICK_PLACE_REPORT}, seeds=1, mode="inner"),
    "pick_place_random": Scenario("seeded random paths; a 3 kg payload, unknown, picked up and put down at "
                                         "two interior stop points drawn per path",
                          env={"trajectory": "random", "payload_mass": 3.0, "pick_place": "random"}, seeds=5,
                          mode="inner"),
    "latency": Scenario("the report's path, 3 kg unknown, a 3 ms transport delay on the applied torque",
                env={"payload_mass": 3.0, "torque_delay": 0.003}, seeds=1, mode="inner"),
    "torque_noise": Scenario("the report's path, 3 kg unknown, Gaussian torque noise of 1 % of the effort "
                                    "limit per joint and physics step",
                     env={"payload_mass": 3.0, "torque_noise": 0.01}, seeds=1, mode="inner"),
    "randomized": Scenario("the report's path, 3 kg unknown, link masses and inertias, rotor inertias and "
                                  "motor friction each off by a uniform ±20 % per seed, unknown",
                   env={"payload_mass": 3.0, "param_randomization": 0.2}, seeds=5, mode="inner"),
    "force_pulse": Scenario("the report's path, 3 kg unknown, a push of (40, 0, -40) N on the tool for "
                                   "0.1 s from t = 11 s (mid-segment, between points 6 and 7)",
                    env={"payload_mass": 3.0, "force_pulse": (11.0, 0.1, (40.0, 0.0, -40.0))}, seeds=1,
                    mode="inner"),
    # real drives (scara_gym.drive; docs/model.md#drives): the controllers keep their rigid, viscous model; each seed
    # draws the drive's friction drift and gain errors, so even the report's path has several runs
    "industrial": Scenario("the report's path, 3 kg unknown, on the industrial drives (Stribeck friction, elastic "
                           "joints 1-2, 0.2 ms current lag, ±2 % gain error, cogging, 20-bit motor encoders, 1 ms "
                           "delays), unknown to the controllers, which are given the encoders' motor-side reading",
                   env={"payload_mass": 3.0, "drive": "industrial"}, seeds=5, mode="inner"),
    "worn": Scenario("the report's path, 3 kg unknown, on the worn drives (twice the friction, softer joints, 1 ms "
                     "lag, -5 % gain, 13-bit encoders, 2 ms delays), unknown to the controllers",
             env={"payload_mass": 3.0, "drive": "worn"}, seeds=5, mode="inner"),
    "random_industrial": Scenario("the random scenario's paths and payloads on the industrial drives",
                          env={"trajectory": "random", "payload_range": (1.0, 5.0), "drive": "industrial"},
                          seeds=5, mode="inner"),
    "random_worn": Scenario("the random scenario's paths and payloads on the worn drives",
                    env={"trajectory": "random", "payload_range": (1.0, 5.0), "drive": "worn"}, seeds=5,
                    mode="inner"),
    "random_industrial_wide": Scenario("the random scenario's paths and payloads on drives drawn from a range wider "
                                       "than training's about the industrial preset (friction x0.4-2.5, stiffness "
                                       "x0.6-1.4, lag 0.05-1 ms, 1-3 ms observation delay: scara_gym.drive.RANGES)",
                               env={"trajectory": "random", "payload_range": (1.0, 5.0),
                                    "drive_range": "industrial_wide"}, seeds=5, mode="inner"),
    "pick_place_industrial": Scenario("the pick_place scenario on the industrial drives",
                              env={"payload_mass": 3.0, "pick_place": PICK_PLACE_REPORT, "drive": "industrial"},
                              seeds=5, mode="inner"),
}
#: The robustness scenarios (kept out of scara-eval's default, ``report``).
ROBUSTNESS_SCENARIOS = ("pick_place", "pick_place_random", "latency", "torque_noise", "randomized", "force_pulse")
#: The scenarios on real drives (each a preset of scara_gym.drive.PRESETS or a range of scara_gym.drive.RANGES).
DRIVE_SCENARIOS = ("industrial", "worn", "random_industrial", "random_worn", "random_industrial_wide",
                   "pick_place_industrial")


def jobs_for(scenario: str, seeds: int | None = None, drive: str | None = None,
             path: str | None = None) -> list[dict[str, Any]]:
    """The runs of a scenario: one dict of env kwargs, seed and mode per run; ``seeds`` overrides the count of a
    multi-seed scenario (a single-seed one is deterministic: its seeds would repeat one run); ``drive`` (a preset
    name) replaces the scenario's drive ("ideal": the scenario's kwargs without one). A scenario on a drive is
    drawn per seed (the drive's friction drift and gain errors): ``seeds`` sets its count, one seed or many.
    ``path`` (a TOML path file) replaces the report's path; a scenario that draws its own paths refuses it."""
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; the scenarios are {', '.join(SCENARIOS)}")
    spec = SCENARIOS[scenario]
    base = dict(spec.env)
    if path is not None:
        if "trajectory" in base:
            raise ValueError(f"scenario {scenario} draws its own paths (trajectory={base['trajectory']!r}): a path "
                             "file replaces the report's path, in the scenarios that run on it")
        base["trajectory"] = path
    if drive is not None:
        base.pop("drive", None)
        base.pop("drive_range", None)
        if drive != "ideal":
            base["drive"] = drive
    drawn = spec.seeds > 1 or "drive" in base or "drive_range" in base
    n = spec.seeds if seeds is None and spec.seeds > 1 else (seeds or 1) if drawn else 1
    out = []
    for payload in spec.payloads or (None,):
        env = dict(base)
        if payload is not None:
            env["payload_mass"] = payload
        for seed in range(n):
            out.append({"scenario": scenario, "seed": seed, "env": env, "mode": spec.mode})
    return out


def condition(scenario: str, env: Mapping[str, Any]) -> dict[str, Any]:
    """What sets a run's condition apart from the other runs of its scenario, its seed aside: the env kwargs it sets
    beyond or unlike the scenario's common ``env`` (a sweep's ``payload_mass``); ``{}`` when the scenario has one
    condition (``random``: every seed is a path of the same condition, whatever payload it draws)."""
    base = SCENARIOS[scenario].env if scenario in SCENARIOS else {}
    return {k: v for k, v in env.items() if k not in base or base[k] != v}


def condition_label(cond: Mapping[str, Any]) -> str:
    """A condition as text, ``"payload_mass=2.0"`` (``""`` for none): the rows' key in metrics.csv."""
    return ", ".join(f"{k}={v!r}" for k, v in sorted(cond.items()))
