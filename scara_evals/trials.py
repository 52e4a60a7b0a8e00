"""Repeated trials of one path with iterative learning control (:mod:`scara_baselines.ilc`).

:func:`run_trials` runs the same episode N times on one env (``env.reset(seed=seed)`` before each: the same path,
payload and drive draw), the inner controller an :class:`~scara_baselines.ilc.IterativeLearning` that learns after
each trial. Trial 0 runs with r = 0 (the base computed torque + integral); trial j with the correction learned from
trials 0 … j−1. The env steps at ``control_dt`` (default 5 ms: the inner controller still runs at every 1 ms
physics step); the learning measurement is logged at each control step and linearly interpolated onto the 1 ms
grid (the correction's). Per trial: link-side RMS and max of ‖x_d − x‖ [mm] (``info["position_error"]``), the RMS
of the learning error e over the four joints and the episode, saturated physics steps, the robot time used.

The rule for α and f_Q (:func:`rule`): α = :data:`~scara_baselines.ilc.DEFAULT_ALPHA`, λ the loop's output delay
in whole ms, f_Q per joint by :func:`~scara_baselines.ilc.choose_cutoff` with the delays of the drive (known to the
cell's engineer, not to the controller: the runner reads them from the preset).

``scara-ilc --trials 11 --measurement tool`` (``python -m scara_evals.trials``) prints the table as JSON lines;
``scara-ilc --drive industrial --measure docs/ilc_industrial.json`` writes both variants' measurement (``make ilc``).
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import scara_gym  # noqa: F401  (registers the env)
from scara_baselines import ilc
from scara_evals.learned import datasheet_of, identified_on
from scara_gym import drive as drives
from scara_gym.kinematics import forward_rows
from scara_gym.mjcf import PHYSICS_DT

DEFAULT_CONTROL_DT = 0.005  #: env step of a trial [s] (the inner law runs at 1 ms regardless)


@dataclass(frozen=True)
class Delays:
    """The known delays of a drive's loop [s]: T_d (measurement + action delays + half the 1 ms hold + the
    current loop's time constant) and T_out (reference to the learning measurement once aligned to the time it was
    taken: T_d minus the observation delay, the motor encoders' and the link side's alike)."""

    loop: float
    output: float
    lead: int  #: λ = T_out in whole physics steps
    measurement_delay: int  #: the age of the reading [physics steps]: the observation delay for "motor", else 0


def delays(drive: str | drives.Drive | None, measurement: str) -> Delays:
    """The loop delays of ``drive`` (a preset name, a Drive, or None: ideal) for ``measurement``: the motor
    encoders' reading comes the observation delay late (the learning aligns it), the link side (``"tool"``) not."""
    d = drives.resolve(drive)
    observe = d.observation_delay * PHYSICS_DT
    loop = datasheet_of(d).loop_delay
    out = loop - observe
    return Delays(loop, out, int(round(out / PHYSICS_DT)), d.observation_delay if measurement == "motor" else 0)


def rule(drive, measurement: str, alpha: float = ilc.DEFAULT_ALPHA, omega=None,
         margin: float = ilc.DEFAULT_MARGIN) -> dict:
    """α, λ and the per-joint f_Q [Hz] of the rule for ``drive`` and ``measurement``, with the criterion's value
    at the chosen cut-offs."""
    g = ilc.pole_gains(ilc.base_omega(datasheet_of(drive)) if omega is None else omega)
    dl = delays(drive, measurement)
    cut = ilc.choose_cutoff(alpha, g["kp"], g["kd"], g["ki"], dl.loop, dl.output, dl.lead, margin=margin)
    crit = [ilc.convergence(alpha, cut[j], g["kp"][j], g["kd"][j], g["ki"][j], dl.loop, dl.output, dl.lead)
            for j in range(4)]
    return {"alpha": alpha, "lead": dl.lead, "measurement_delay": dl.measurement_delay, "cutoff": cut,
            "criterion": tuple(crit), "loop_delay": dl.loop, "output_delay": dl.output}


@dataclass
class Trial:
    """One trial's figures."""

    trial: int
    rms_mm: float  #: link-side RMS of ‖x_d − x‖ [mm]
    max_mm: float  #: link-side max [mm]
    learning_rms: float  #: RMS of e over joints and time [rad, rad, m, rad mixed]
    saturated: int  #: physics steps at which a joint torque hit its limit
    saturated_fraction: float  #: of the episode's physics steps
    robot_time_s: float  #: robot time used up to and including this trial [s]
    #: RMS of ‖x_d − k(y)‖ [mm]: the tool error the learning measurement y shows (motor side: not the deflection)
    seen_rms_mm: float = math.nan
    termination: str = ""  #: why the trial ended early (scara_gym.tracking.TERMINATIONS); "" if it ran to its end


@dataclass
class TrialsResult:
    measurement: str
    drive: str
    alpha: float
    cutoff: tuple
    lead: int
    trials: list[Trial] = field(default_factory=list)
    #: per-trial position error ‖x_d − x‖ [m] at the control steps, and their times [s] (first and last trial)
    t: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    first_error: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    last_error: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    controller: ilc.IterativeLearning | None = field(default=None, repr=False)


def _check_trials(trials) -> int:
    if isinstance(trials, bool) or not isinstance(trials, int | np.integer) or trials < 1:
        raise ValueError(f"trials must be a whole number >= 1, got {trials!r}")
    return int(trials)


def run_episode(env: gym.Env, seed: int, key: str, age: int = 0) -> dict[str, Any]:
    """One whole episode with a zero residual: per control step t, y = info[key], ‖e_p‖, saturated, and the tool
    position error ‖x_d − k(y)‖ [m] the measurement y shows (k the forward kinematics of the robot's geometry; x_d
    at the time y was taken, ``age`` physics steps before it was returned)."""
    zero = np.zeros(4, dtype=np.float32)
    _, info = env.reset(seed=seed)
    rows = [info]
    while True:
        _, _, terminated, truncated, info = env.step(zero)
        rows.append(info)
        if terminated or truncated:
            break
    t, y = np.array([r["t"] for r in rows]), np.array([r[key] for r in rows])
    x_ref = np.array([r["x_ref"][:3] for r in rows])
    taken = np.column_stack([np.interp(t - age * PHYSICS_DT, t, x_ref[:, i]) for i in range(3)])
    seen = taken - forward_rows(y, env.unwrapped.params)[:, :3]  # type: ignore[attr-defined]  # a Scara env
    return {"t": t, "y": y, "seen": np.linalg.norm(seen, axis=1),
            "e_p": np.array([r["position_error"] for r in rows]),
            "saturated": np.array([r["saturated"] for r in rows[1:]]), "termination": rows[-1]["termination"]}


def run_trials(trials: int = 10, measurement: str = "tool", drive: str | drives.Drive = "industrial", seed: int = 0,
               payload_mass: float = 3.0, hold_time: float = 1.0, control_dt: float = DEFAULT_CONTROL_DT,
               alpha: float = ilc.DEFAULT_ALPHA, cutoff=None, lead: int | None = None, omega=None,
               controller: ilc.IterativeLearning | None = None, identified: bool = False,
               **env_kwargs) -> TrialsResult:
    """``trials`` runs of one episode with learning between them (module docstring). ``cutoff``/``lead`` None:
    the :func:`rule`'s; ``omega``: the base poles per joint (None: :func:`~scara_baselines.ilc.base_omega` of the
    drive's datasheet);
    ``identified``: on computed torque + integral with the model identified on the drive and its feed-forward
    (:class:`~scara_baselines.ilc.IterativeLearningIdentified`, the identification of
    :func:`scara_evals.learned.identified_on`; its robot time is not in the trials');
    ``controller``: continue from a controller's learned correction (its own α, f_Q, λ); ``env_kwargs`` go to
    ``gym.make("Scara-Track-v0", ...)``."""
    n = _check_trials(trials)
    if controller is None:
        ilc.check_alpha(alpha)
        if measurement not in ilc.MEASUREMENTS:
            raise ValueError(f"measurement must be one of {', '.join(map(repr, ilc.MEASUREMENTS))}, got "
                             f"{measurement!r}")
        if cutoff is not None:
            ilc.check_cutoff(cutoff)
        chosen = rule(drive, measurement, alpha, omega) if cutoff is None or lead is None else {}
        if identified and not isinstance(drive, str):
            raise ValueError(f"identified=True needs a drive preset's name, got {drive!r}")
        common: dict[str, Any] = dict(
            alpha=alpha, measurement=measurement, omega4=None if omega is None else tuple(np.broadcast_to(omega, 4)),
            datasheet=datasheet_of(drive), cutoff=chosen["cutoff"] if cutoff is None else cutoff,
            lead=chosen["lead"] if lead is None else lead,
            measurement_delay=delays(drive, measurement).measurement_delay)
        controller = ilc.IterativeLearningIdentified(identified=identified_on(drive).model, **common) if identified \
            else ilc.IterativeLearning(**common)
    env = gym.make("Scara-Track-v0", inner_controller=controller, payload_mass=payload_mass, drive=drive,
                   hold_time=hold_time, control_dt=control_dt, **env_kwargs)
    result = TrialsResult(controller.measurement, drive if isinstance(drive, str) else "custom", controller.alpha,
                          tuple(np.broadcast_to(controller.cutoff, 4).tolist()), controller.lead,
                          controller=controller)
    used = 0.0
    try:
        for j in range(n):
            run = run_episode(env, seed, controller.key, controller.measurement_delay)
            used += float(run["t"][-1] - run["t"][0])
            e = controller.learning_error(run["t"], run["y"]) if j == n - 1 else controller.learn(run["t"], run["y"])
            steps = len(run["saturated"]) * int(round(control_dt / PHYSICS_DT))
            result.trials.append(Trial(j, 1e3 * math.sqrt(float(np.mean(run["e_p"] ** 2))),
                                       1e3 * float(run["e_p"].max()), math.sqrt(float(np.mean(e**2))),
                                       int(run["saturated"].sum()), float(run["saturated"].sum()) / steps, used,
                                       1e3 * math.sqrt(float(np.mean(run["seen"] ** 2))), run["termination"]))
            if j == 0:
                result.t, result.first_error = run["t"], run["e_p"]
            result.last_error = run["e_p"]
    finally:
        env.close()
    return result


def on_other_path(controller: ilc.IterativeLearning, seed: int = 0, trajectory="random",
                  drive: str | drives.Drive = "industrial", payload_mass: float = 3.0, hold_time: float = 1.0,
                  control_dt: float = DEFAULT_CONTROL_DT, **env_kwargs) -> dict:
    """The learned correction r(t) on a path it did not learn (``trajectory``, drawn by ``seed``) against r = 0 on
    that path: link-side RMS and max [mm] of each, why and when it ended. The controller's correction is restored
    afterwards."""
    learned = controller.correction
    out = {}
    try:
        for label, r in (("without", None), ("with", learned)):
            controller.correction = r
            env = gym.make("Scara-Track-v0", inner_controller=controller, payload_mass=payload_mass, drive=drive,
                           hold_time=hold_time, control_dt=control_dt, trajectory=trajectory, **env_kwargs)
            try:
                run = run_episode(env, seed, controller.key)
            finally:
                env.close()
            out[f"{label}_rms_mm"] = 1e3 * math.sqrt(float(np.mean(run["e_p"] ** 2)))
            out[f"{label}_max_mm"] = 1e3 * float(run["e_p"].max())
            out[f"{label}_termination"] = run["termination"]
            out[f"{label}_duration_s"] = float(run["t"][-1] - run["t"][0])
    finally:
        controller.correction = learned
    return out


def default_controller_run(drive: str | drives.Drive = "industrial", seed: int = 0, payload_mass: float = 3.0,
                           hold_time: float = 1.0, control_dt: float = DEFAULT_CONTROL_DT, **env_kwargs) -> dict:
    """The registry's ``computed_torque_integral`` (ω = 57.1 rad/s on every joint) on the same episode: link-side
    RMS and max [mm], the saturated share of the physics steps, why and when it ended (the 1/10 target's
    reference)."""
    from scara_baselines import ComputedTorqueIntegral

    env = gym.make("Scara-Track-v0", inner_controller=ComputedTorqueIntegral(), payload_mass=payload_mass,
                   drive=drive, hold_time=hold_time, control_dt=control_dt, **env_kwargs)
    try:
        run = run_episode(env, seed, "q")
    finally:
        env.close()
    steps = len(run["saturated"]) * int(round(control_dt / PHYSICS_DT))
    return {"rms_mm": 1e3 * math.sqrt(float(np.mean(run["e_p"] ** 2))), "max_mm": 1e3 * float(run["e_p"].max()),
            "saturated_fraction": float(run["saturated"].sum()) / steps, "termination": run["termination"],
            "duration_s": float(run["t"][-1] - run["t"][0])}


def measure(n_trials: int = 11, drive: str = "industrial", seed: int = 0, omega=None, every: float = 0.05) -> dict:
    """The documented measurement on ``drive``: both measurements' trials (trial 0 unlearned; the tool's also on
    the identified model, key ``tool_identified``), the default
    controller, the learned r of each on a random path; the first and last trial's ‖e_p‖ [mm] every ``every`` s.
    ``omega``: the base poles [rad/s] per joint (None: :func:`~scara_baselines.ilc.base_omega` of the drive's
    datasheet)."""
    base = ilc.base_omega(datasheet_of(drive)) if omega is None else \
        tuple(float(w) for w in np.broadcast_to(omega, 4))
    out: dict = {"drive": drive, "seed": seed, "trials": n_trials, "omega": base,
                 "default": default_controller_run(drive, seed)}
    # both measurements on the nominal model, and the tool one on the identified model with its feed-forward
    for m, identified in [(m, False) for m in ilc.MEASUREMENTS] + [("tool", True)]:
        res = run_trials(n_trials, m, drive, seed, omega=base, identified=identified)
        assert res.controller is not None  # (run_trials sets it)
        stride = max(1, int(round(every / DEFAULT_CONTROL_DT)))
        out[m + ("_identified" if identified else "")] = {
                  "rule": rule(drive, m, omega=base), "trials": [asdict(tr) for tr in res.trials],
                  "ratio_to_default": res.trials[-1].rms_mm / out["default"]["rms_mm"],
                  "other_path": on_other_path(res.controller, seed, drive=drive),
                  "t": res.t[::stride].round(4).tolist(),
                  "first_error_mm": (1e3 * res.first_error[::stride]).round(5).tolist(),
                  "last_error_mm": (1e3 * res.last_error[::stride]).round(5).tolist()}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="scara-ilc", description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=11, help="runs of the path (trial 0: no learning)")
    ap.add_argument("--measurement", default="tool", choices=sorted(ilc.MEASUREMENTS))
    ap.add_argument("--drive", default="industrial", choices=sorted(drives.PRESETS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--omega", type=float, nargs=4, default=None, metavar="W",
                    help="the base poles per joint [rad/s] (default: the datasheet rule's)")
    ap.add_argument("--other-path", action="store_true", help="then run the learned r on a random path")
    ap.add_argument("--measure", metavar="JSON", help="run measure() for --drive and write it to JSON")
    args = ap.parse_args(argv)
    if args.measure:
        found = measure(args.trials, args.drive, args.seed, args.omega)
        out = Path(args.measure)
        tmp = out.with_name(f".{out.name}.tmp")
        tmp.write_text(json.dumps(found, indent=1) + "\n")
        tmp.replace(out)  # (never a half-written file)
        return 0
    res = run_trials(args.trials, args.measurement, args.drive, args.seed, omega=args.omega)
    print(json.dumps({"measurement": res.measurement, "drive": res.drive, "alpha": res.alpha,
                      "cutoff": res.cutoff, "lead": res.lead}))
    for tr in res.trials:
        print(json.dumps(asdict(tr)))
    if args.other_path and res.controller is not None:  # (run_trials always sets it)
        print(json.dumps({"other_path": on_other_path(res.controller, args.seed, drive=args.drive)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
