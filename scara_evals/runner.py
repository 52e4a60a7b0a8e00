"""Runs evaluation jobs (controller × scenario run, IK algorithm, policy file), in parallel worker processes."""

from __future__ import annotations

import multiprocessing
import os
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import KW_ONLY, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from scara_policies.loading import load_policy

PLOT_DECIMATION = 10  #: logs returned for plotting keep a min and a max per 10 rows (see :func:`envelope`)


def envelope(t: np.ndarray, y: np.ndarray, n: int = PLOT_DECIMATION) -> tuple[np.ndarray, np.ndarray]:
    """Min/max decimation of a signal y (T,) or (T, k) sampled at times t (T,) [s], in bins of ``n`` rows.

    Each bin gives two rows, at the times of its first and last samples; each column holds the bin's minimum and
    maximum in the order they occur. The curve keeps the signal's envelope — a chattering torque keeps its full
    amplitude, where ``y[::n]`` shows whatever phase the stride happens to hit — and a signal monotone over a bin
    comes out as exactly its first and last samples. Returns (t (2B,), y (2B,) or (2B, k)), B = ⌈T/n⌉.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if len(t) != len(y) or len(t) == 0:
        raise ValueError(f"t and y must have the same non-zero length, got {len(t)} and {len(y)}")
    rows = y.reshape(len(y), -1)
    bins = -(-len(rows) // n)
    padded = np.concatenate([rows, np.repeat(rows[-1:], bins * n - len(rows), axis=0)])  # repeats: no new extreme
    blocks = padded.reshape(bins, n, rows.shape[1])
    i_lo, i_hi = blocks.argmin(axis=1), blocks.argmax(axis=1)
    lo, hi = blocks.min(axis=1), blocks.max(axis=1)
    low_first = i_lo <= i_hi
    values = np.stack([np.where(low_first, lo, hi), np.where(low_first, hi, lo)], axis=1).reshape(2 * bins, -1)
    starts = np.arange(bins) * n
    times = np.stack([t[starts], t[np.minimum(starts + n, len(t)) - 1]], axis=1).reshape(-1)
    return times, values.reshape(2 * bins, *y.shape[1:])


def _enveloped(t: np.ndarray, signals: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """{"t": the envelope's times, name: the envelope of each signal} (all (T,) or (T, k) on the grid t)."""
    kept = {name: envelope(t, v)[1] for name, v in signals.items()}
    kept["t"] = envelope(t, t)[0]
    return kept


@dataclass
class Job:
    kind: str  #: "controller", "ik" or "policy"
    name: str  #: controller / IK algorithm name, or the policy file
    scenario: str = "report"
    seed: int = 0
    env: dict[str, Any] = field(default_factory=dict)
    mode: str = "inner"
    _: KW_ONLY  # the rest by name only
    keep_log: bool = False
    trust_pickle: bool = False  #: a policy job may unpickle its file (--trust-pickle)
    #: the env of a policy that is a plain SB3 .zip: {"env_id", "kwargs"} (--env-id / --env-kwargs)
    policy_env: dict[str, Any] | None = None
    #: a policy job runs after commissioning on the scenario's robot (--commission: scara_evals.commissioning)
    commission: bool = False

    @property
    def label(self) -> str:
        return Path(self.name).name.removesuffix(".zip") if self.kind == "policy" else self.name


def run_unit(jobs: list[Job], nthread: int | None = None) -> list[dict[str, Any]]:
    """Run jobs that go together: one IK or policy job, or controller jobs of one scenario and mode — those as one
    vector rollout (one arm per job; each controller object drives its own arms) on ``nthread`` MuJoCo threads
    (None: the vector env's default; 1 where processes are the parallelism: a pool's worker, a Ray task)."""
    import scara_baselines
    from scara_baselines.joint_space import Robust
    from scara_evals.rollout import rollout, rollout_batch

    first = jobs[0]
    if first.kind == "ik":
        return [_ik_result(first)]
    if first.kind == "policy":
        return _policy_unit(jobs)
    if first.kind != "controller":
        raise ValueError(f"unknown job kind {first.kind!r}")
    from scara_evals.learned import gains_for

    made = {name: scara_baselines.make(name, **gains_for(name, first.env))
            for name in dict.fromkeys(j.name for j in jobs)}
    env, options = _arms(jobs, first.env)
    threads = {} if nthread is None else {"nthread": nthread}
    if _single(jobs):
        logs = [rollout(made[first.name], first.seed, first.label, reset_options=options[0] or None, mode=first.mode,
                        **env)]
    else:
        logs = rollout_batch([made[j.name] for j in jobs], [j.seed for j in jobs], [j.label for j in jobs], options,
                             mode=first.mode, **env, **threads)
    results = [_result(j, log) for j, log in zip(jobs, logs, strict=True)]
    for i, (j, log, r) in enumerate(zip(jobs, logs, results, strict=True)):
        if j.keep_log and isinstance(made[j.name], Robust):
            arm = sum(other.name == j.name for other in jobs[:i])  # the controller's arms are its jobs, in order
            r["log"]["phase_plane"] = robust_phase_plane(made[j.name], arm, log)
    return results


def _arms(jobs: list[Job], env: dict[str, Any]) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """(the vector env's kwargs: ``env`` without the payload, each arm's reset options: its job's payload)."""
    shared = {k: v for k, v in env.items() if k != "payload_mass"}
    return shared, [{"payload_mass": j.env["payload_mass"]} if "payload_mass" in j.env else {} for j in jobs]


def _policy_unit(jobs: list[Job]) -> list[dict[str, Any]]:
    """A policy's jobs of one scenario (:func:`plan`): one job in the single env, more as the arms of one vector
    env (each arm its own copy of the policy: its episode state), the payload per arm."""
    from scara_evals.learned import policy_loader
    from scara_evals.rollout import rollout, rollout_policies

    first = jobs[0]
    loaded = [load_policy(j.name, j.trust_pickle, j.policy_env, policy_loader(first.env)) for j in jobs]
    policies, extra = [p for p, _ in loaded], loaded[0][1]  # (a learned base: identified on the scenario's robot)
    commissioned = None
    if first.commission:
        from scara_evals.commissioning import commission, scaled

        commissioned = commission(first.name, first.env, first.trust_pickle, first.policy_env)
        if commissioned.gain == 0.0:
            return _base_unit(jobs, policies, extra, commissioned)
        if getattr(policies[0], "base", None) is not None:
            extra = scaled(extra, commissioned.gain)
    if len(jobs) == 1:
        log = rollout(policies[0], seed=first.seed, name=first.label, mode="inner", **{**first.env, **extra})
        return [_result(first, log, policies[0], commissioned)]
    env, options = _arms(jobs, {**first.env, **extra})
    logs = rollout_policies(policies, [j.seed for j in jobs], [j.label for j in jobs], options, **env)
    return [_result(j, log, p, commissioned) for j, log, p in zip(jobs, logs, policies, strict=True)]


def _base_unit(jobs: list[Job], policies: list, kwargs: dict[str, Any], commissioned) -> list[dict[str, Any]]:
    """A policy's jobs that commissioning gave g = 0: its base alone, as one vector rollout of its arms."""
    from scara_evals.commissioning import base_alone
    from scara_evals.rollout import rollout_batch

    env, options = _arms(jobs, jobs[0].env)
    logs = rollout_batch(base_alone(kwargs), [j.seed for j in jobs], [j.label for j in jobs], options, mode="inner",
                         **env)
    return [_result(j, log, p, commissioned) for j, log, p in zip(jobs, logs, policies, strict=True)]


def _ik_result(job: Job) -> dict[str, Any]:
    from scara_baselines import clik
    from scara_evals.metrics import ik_metrics
    from scara_gym.params import ScaraParams
    from scara_gym.trajectory import report_trajectory

    p = ScaraParams()
    traj = report_trajectory(p)
    result = clik.ALGORITHMS[job.name](traj, p)
    m = ik_metrics(result)
    m["name"] = job.name
    return {"job": job, "metrics": m, "log": ik_log(result, traj, p) if job.keep_log else None}


def ik_log(result, traj, params) -> dict[str, Any]:
    """What the figures of an IK algorithm need, enveloped: q_d [rad, m], q̇_d [rad/s, m/s], x_d and x = k(q_d)
    [m, rad], e = x_d − x, ė = ẋ_d − J_A q̇_d (ẋ_d: the path's exact derivative), the norms of their tracked
    position components [m, m/s] and the manipulability w(q_d) = √det(J Jᵀ) of the planar task [m²]."""
    from scara_gym.kinematics import forward_rows, jacobian_qd_rows
    from scara_gym.manipulability import measure

    _, xd_dot, _ = traj.sample(result.t)
    error_dot = xd_dot - jacobian_qd_rows(result.q, result.qd, params)
    tracked = [i for i in result.task if i < 3]
    kept = _enveloped(result.t, {
        "q": result.q, "qd": result.qd, "x_d": result.x_d, "x": forward_rows(result.q, params),
        "error": result.error, "error_dot": error_dot,
        "pos_error": np.linalg.norm(result.error[:, tracked], axis=1),
        "pos_error_dot": np.linalg.norm(error_dot[:, tracked], axis=1),
        "manipulability": measure(result.q, params),  # type: ignore[dict-item]  # q (N, 4): the N values
    })
    kept.update(algorithm=result.name, task=result.task, path_duration=result.path_duration)
    return kept


def _result(job: Job, log, policy: Any = None, commissioned: Any = None) -> dict[str, Any]:
    from scara_evals.metrics import metrics
    from scara_evals.scenarios import condition

    m: dict[str, Any] = metrics(log)
    m.update(scenario=job.scenario, condition=condition(job.scenario, job.env), seed=job.seed,
             payload_mass=log.payload_mass)
    from scara_baselines import LEARNED

    base = getattr(policy, "base", None)
    if (job.kind == "controller" and job.name in LEARNED) or base in LEARNED:
        from scara_evals.learned import robot_seconds

        # before the run: the identification's (a policy's training is simulated: its env seconds are its own entry)
        m["learning_robot_s"] = robot_seconds(job.name if base is None else base, job.env)
    if commissioned is not None:  # its runs before the scenario's, on the same robot type
        m["commission_gain"] = commissioned.gain
        m["learning_robot_s"] = m.get("learning_robot_s", 0.0) + commissioned.robot_seconds
    return {"job": job, "metrics": m, "log": controller_log(log) if job.keep_log else None}


def controller_log(log) -> dict[str, Any]:
    """What the figures of a controller need, enveloped (see :func:`envelope`): t [s], q, q̇, x, x_ref, e, the
    position error norm ‖e_p‖ [m], τ [N m, N m, N, N m] (from row 1, the first step that applied one; times
    ``t_tau``) and, under ``internal``, the controller's logged state (the adaptive controller's ``pi_hat``)."""
    kept: dict[str, Any] = _enveloped(log.t, {"q": log.q, "qd": log.qd, "x": log.x, "x_ref": log.x_ref,
                                              "error": log.error,
                                              "pos_error": np.linalg.norm(log.error[:, :3], axis=1)})
    kept["t_tau"], kept["tau"] = envelope(log.t[1:], log.tau[1:])
    kept["internal"] = {name: envelope(log.t, v)[1] for name, v in log.internal.items()}
    kept.update(path_duration=log.path_duration, effort_limits=log.effort_limits, payload_mass=log.payload_mass)
    return kept


def robust_phase_plane(controller, arm: int, log) -> dict[str, Any]:
    """The boundary-layer data of a robust controller's arm, at every control step t [s] (not decimated: a
    phase-plane curve pairs q̃ with q̃̇): q̃ = q_d − q [rad, m], q̃̇ [rad/s, m/s], and the controller's ε and
    diag Q₂₂ (z = Q₂₂ q̃̇). q_d is the joint reference the controller tracks."""
    from scara_baselines.clik import DT
    from scara_baselines.controller import joint_reference

    table = joint_reference(controller.reference, controller.tasks[arm])
    rows = table[np.clip(np.rint(log.t / DT).astype(np.int64), 0, len(table) - 1)]
    q_err, qd_err = rows[:, 0:4] - log.q, rows[:, 4:8] - log.qd
    return {"t": log.t, "q_err": q_err, "qd_err": qd_err, "eps": float(controller.eps),
            "q_z": np.asarray(controller.q_diag[4:], dtype=float)}


def plan(jobs: list[Job]) -> list[list[Job]]:
    """Jobs in units run together: one controller's or policy's jobs sharing a scenario, mode and env (but for the
    payload) form one vector rollout (one job: a run in the single env, the N = 1 case of the same code); every
    other job (an IK algorithm) is a unit of its own. The units do not depend on the number of workers, so neither
    do the metrics."""
    groups: dict[tuple, list[Job]] = {}
    units: list[list[Job]] = []
    for job in jobs:
        if job.kind not in ("controller", "policy"):
            units.append([job])
            continue
        env = tuple(sorted((k, repr(v)) for k, v in job.env.items() if k != "payload_mass"))
        policy = (job.trust_pickle, repr(job.policy_env)) if job.kind == "policy" else ()
        groups.setdefault((job.kind, job.scenario, job.mode, env, job.name, *policy), []).append(job)
    return units + list(groups.values())


def _single(unit: list[Job]) -> bool:
    """Does the unit run in the single env? One controller arm as the inner controller."""
    return len(unit) == 1 and unit[0].kind == "controller" and unit[0].mode == "inner"


def unit_size(unit: list[Job]) -> float:
    """A unit's simulated arm-episodes, a random path's episode counted twice (it is about twice the report's), an IK
    algorithm's none (it simulates no arm): the order in which workers take units, largest first, so that no long
    unit starts last and the IK algorithms fill the tail."""
    return sum(0.0 if j.kind == "ik" else 2.0 if j.env.get("trajectory") == "random" else 1.0 for j in unit)


def worker_pool(workers: int) -> ProcessPoolExecutor:
    """``workers`` processes (forkserver on POSIX: no forked copy of the caller's threads) for run units and the
    figures drawn beside them."""
    from scara_evals import lifeline

    ctx = multiprocessing.get_context("forkserver" if os.name == "posix" else "spawn")
    if os.name == "posix":
        ctx.set_forkserver_preload(["scara_evals.lifeline_preload"])  # the forkserver dies with the command ...
    return ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                               initializer=lifeline.die_with_parent)  # ... and each worker with the forkserver


def run_jobs(jobs: list[Job], workers: int = 1, progress: Callable[[int], None] | None = None,
             pool: ProcessPoolExecutor | None = None) -> Iterator[dict]:
    """Results of ``jobs`` as they finish (``workers`` processes, those of ``pool`` if given; 1 runs them here)."""
    units = plan(jobs)
    if workers <= 1:
        for unit in units:
            yield from run_unit(unit)
            if progress:
                progress(len(unit))
        return
    if pool is None:
        with worker_pool(workers) as own:
            yield from _pooled(units, own, progress)
        return
    yield from _pooled(units, pool, progress)


def _pooled(units: list[list[Job]], pool: ProcessPoolExecutor, progress) -> Iterator[dict]:
    # the largest units first, so that the pool does not wait on a long tail
    order = sorted(units, key=unit_size, reverse=True)
    futures = {pool.submit(run_unit, unit, 1): unit for unit in order}
    try:
        for fut in as_completed(futures):
            yield from fut.result()
            if progress:
                progress(len(futures[fut]))
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise


def summarise(results: list[dict], scenarios: Sequence[str] = ()) -> dict[str, Any]:
    """Group results: per scenario its metric rows, one per run (by controller, payload, seed), the scenarios in the
    order of ``scenarios`` (the order asked for; results arrive as they finish); the IK rows in the report's order.
    :func:`mean_over_seeds` makes the tables' rows of them."""
    by_scenario: dict[str, list[dict]] = {}
    ik_rows = []
    for r in results:
        if r["job"].kind == "ik":
            ik_rows.append(r["metrics"])
        else:
            by_scenario.setdefault(r["job"].scenario, []).append(r["metrics"])
    for rows in by_scenario.values():
        rows.sort(key=lambda m: (str(m["name"]), float(m.get("payload_mass", 0.0)), int(m.get("seed", 0))))
    asked = [s for s in dict.fromkeys(scenarios) if s in by_scenario]
    by_scenario = {s: by_scenario[s] for s in asked + [s for s in by_scenario if s not in asked]}
    from scara_baselines.clik import ALGORITHMS

    order = {name: i for i, name in enumerate(ALGORITHMS)}  # the report's order
    ik_rows.sort(key=lambda m: order.get(str(m["name"]), 99))
    return {"scenarios": by_scenario, "ik": ik_rows}


#: The metrics whose spread over a condition's runs the aggregated rows carry: ``<metric>_median``, ``_min``, ``_max``.
SPREAD_METRICS = ("pos_rms_mm",)


def mean_over_seeds(rows: list[dict]) -> list[dict]:
    """One row per controller and scenario condition, in the order of their first runs. The runs of a condition
    differ only by their seed (the paths of ``random``, the seeds of ``--seeds N``); a sweep's payloads are distinct
    conditions (see :func:`scara_evals.scenarios.condition`), so they stay apart.

    A row of several runs holds ``runs`` (n), the mean of every numeric metric over them (``payload_mass``: the mean
    payload [kg]; ``ended_early``: the fraction that ended early), the median, minimum and maximum of each
    :data:`SPREAD_METRICS`, ``ended_runs`` (how many ended early) and ``terminations`` (reason → count). A condition of
    one run gives that run's row with ``runs``, ``ended_runs`` and ``terminations`` added."""
    from scara_evals.scenarios import condition_label

    groups: dict[tuple[str, str], list[dict]] = {}
    for m in rows:
        groups.setdefault((str(m["name"]), condition_label(m.get("condition", {}))), []).append(m)
    return [_over_runs(ms) for ms in groups.values()]


def _is_number(value: Any) -> bool:
    return isinstance(value, float | int) and not isinstance(value, bool)


def _over_runs(ms: list[dict]) -> dict[str, Any]:
    """The row of one condition's runs ``ms`` (see :func:`mean_over_seeds`)."""
    ended = Counter(str(m["termination"]) for m in ms if m.get("termination"))
    counts = {"runs": len(ms), "ended_runs": sum(ended.values()), "terminations": dict(sorted(ended.items()))}
    if len(ms) == 1:
        return {**ms[0], **counts}
    row: dict[str, Any] = {"name": ms[0]["name"], "scenario": ms[0].get("scenario"),
                           "condition": dict(ms[0].get("condition", {})), **counts}
    for k, v in ms[0].items():
        if _is_number(v) and k != "seed":
            values = np.array([m[k] for m in ms], dtype=float)
            row[k] = float(np.mean(values))
            if k in SPREAD_METRICS:
                row[f"{k}_median"], row[f"{k}_min"], row[f"{k}_max"] = (float(np.median(values)),
                                                                        float(np.min(values)), float(np.max(values)))
    return row
