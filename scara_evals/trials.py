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

``python -m scara_evals.trials --trials 11 --measurement tool`` prints the table as JSON lines.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict, dataclass, field

import gymnasium as gym
import numpy as np

import scara_gym  # noqa: F401  (registers the env)
from scara_baselines import ilc
from scara_gym import drive as drives
from scara_gym.mjcf import PHYSICS_DT

DEFAULT_CONTROL_DT = 0.005  #: env step of a trial [s] (the inner law runs at 1 ms regardless)


@dataclass(frozen=True)
class Delays:
    """The known delays of a drive's loop [s]: T_d (measurement + action delays + half the 1 ms hold + the
    current loop's time constant) and T_out (reference to the learning measurement)."""

    loop: float
    output: float
    lead: int  #: λ = T_out in whole physics steps


def delays(drive: str | drives.Drive | None, measurement: str) -> Delays:
    """The loop delays of ``drive`` (a preset name, a Drive, or None: ideal) for ``measurement``: the motor
    encoders' reading lags by the observation delay, the link side (``"tool"``) does not."""
    d = drives.resolve(drive)
    observe = d.observation_delay * PHYSICS_DT
    loop = observe + d.action_delay * PHYSICS_DT + 0.5 * PHYSICS_DT + max(d.current_lag)
    out = loop if measurement == "motor" else loop - observe
    return Delays(loop, out, int(round(out / PHYSICS_DT)))


def rule(drive, measurement: str, alpha: float = ilc.DEFAULT_ALPHA, omega=None,
         margin: float = ilc.DEFAULT_MARGIN) -> dict:
    """α, λ and the per-joint f_Q [Hz] of the rule for ``drive`` and ``measurement``, with the criterion's value
    at the chosen cut-offs."""
    g = ilc.pole_gains(ilc.base_omega() if omega is None else omega)
    dl = delays(drive, measurement)
    cut = ilc.choose_cutoff(alpha, g["kp"], g["kd"], g["ki"], dl.loop, dl.output, dl.lead, margin=margin)
    crit = [ilc.convergence(alpha, cut[j], g["kp"][j], g["kd"][j], g["ki"][j], dl.loop, dl.output, dl.lead)
            for j in range(4)]
    return {"alpha": alpha, "lead": dl.lead, "cutoff": cut, "criterion": tuple(crit), "loop_delay": dl.loop,
            "output_delay": dl.output}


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


def run_episode(env: gym.Env, seed: int, key: str) -> dict[str, np.ndarray]:
    """One whole episode with a zero residual: per control step t, y = info[key], ‖e_p‖, saturated."""
    zero = np.zeros(4, dtype=np.float32)
    _, info = env.reset(seed=seed)
    rows = [info]
    while True:
        _, _, terminated, truncated, info = env.step(zero)
        rows.append(info)
        if terminated or truncated:
            break
    return {"t": np.array([r["t"] for r in rows]), "y": np.array([r[key] for r in rows]),
            "e_p": np.array([r["position_error"] for r in rows]),
            "saturated": np.array([r["saturated"] for r in rows[1:]])}


def run_trials(trials: int = 10, measurement: str = "tool", drive: str | drives.Drive = "industrial", seed: int = 0,
               payload_mass: float = 3.0, hold_time: float = 1.0, control_dt: float = DEFAULT_CONTROL_DT,
               alpha: float = ilc.DEFAULT_ALPHA, cutoff=None, lead: int | None = None, omega=None,
               controller: ilc.IterativeLearning | None = None, **env_kwargs) -> TrialsResult:
    """``trials`` runs of one episode with learning between them (module docstring). ``cutoff``/``lead`` None:
    the :func:`rule`'s; ``omega``: the base poles per joint (None: :func:`~scara_baselines.ilc.base_omega`);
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
        controller = ilc.IterativeLearning(
            alpha=alpha, measurement=measurement, omega4=None if omega is None else tuple(np.broadcast_to(omega, 4)),
            cutoff=chosen["cutoff"] if cutoff is None else cutoff, lead=chosen["lead"] if lead is None else lead)
    env = gym.make("Scara-Track-v0", inner_controller=controller, payload_mass=payload_mass, drive=drive,
                   hold_time=hold_time, control_dt=control_dt, **env_kwargs)
    result = TrialsResult(controller.measurement, drive if isinstance(drive, str) else "custom", controller.alpha,
                          tuple(np.broadcast_to(controller.cutoff, 4).tolist()), controller.lead,
                          controller=controller)
    used = 0.0
    try:
        for j in range(n):
            run = run_episode(env, seed, controller.key)
            used += float(run["t"][-1] - run["t"][0])
            e = controller.learning_error(run["t"], run["y"]) if j == n - 1 else controller.learn(run["t"], run["y"])
            steps = len(run["saturated"]) * int(round(control_dt / PHYSICS_DT))
            result.trials.append(Trial(j, 1e3 * math.sqrt(float(np.mean(run["e_p"] ** 2))),
                                       1e3 * float(run["e_p"].max()), math.sqrt(float(np.mean(e**2))),
                                       int(run["saturated"].sum()), float(run["saturated"].sum()) / steps, used))
            if j == 0:
                result.t, result.first_error = run["t"], run["e_p"]
            result.last_error = run["e_p"]
    finally:
        env.close()
    return result


def on_other_path(controller: ilc.IterativeLearning, seed: int = 0, trajectory="random",
                  drive: str | drives.Drive = "industrial", payload_mass: float = 3.0, hold_time: float = 1.0,
                  control_dt: float = DEFAULT_CONTROL_DT, **env_kwargs) -> dict[str, float]:
    """The learned correction r(t) on a path it did not learn (``trajectory``, drawn by ``seed``) against r = 0 on
    that path: link-side RMS and max [mm] of each. The controller's correction is restored afterwards."""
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
    finally:
        controller.correction = learned
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m scara_evals.trials", description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=11, help="runs of the path (trial 0: no learning)")
    ap.add_argument("--measurement", default="tool", choices=sorted(ilc.MEASUREMENTS))
    ap.add_argument("--drive", default="industrial", choices=sorted(drives.PRESETS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--other-path", action="store_true", help="then run the learned r on a random path")
    args = ap.parse_args(argv)
    res = run_trials(args.trials, args.measurement, args.drive, args.seed)
    print(json.dumps({"measurement": res.measurement, "drive": res.drive, "alpha": res.alpha,
                      "cutoff": res.cutoff, "lead": res.lead}))
    for tr in res.trials:
        print(json.dumps(asdict(tr)))
    if args.other_path and res.controller is not None:
        print(json.dumps({"other_path": on_other_path(res.controller, args.seed, drive=args.drive)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
