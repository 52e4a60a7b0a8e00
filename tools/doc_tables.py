"""Generated tables in docs/: each ``<!-- name -->…<!-- /name -->`` block is rewritten from the code.

``python tools/doc_tables.py`` (``make docs``) rewrites them; ``tests/test_docs.py`` fails when one is stale.
"""

from __future__ import annotations

import dataclasses
import functools
import re
import statistics
import sys
import textwrap
from collections import Counter
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _manipulability() -> str:
    from scara_gym.manipulability import report_table

    return report_table()


def _via_table() -> str:
    import numpy as np

    from scara_gym.trajectory import report_trajectory

    traj = report_trajectory()
    t = np.arange(0.0, traj.duration, 1e-4)
    x, _, _ = traj.sample(t)
    rows = ["| via point | (x, y, z) [m] | closest approach [mm] | at t_k [mm] | bound (a_in + a_out)Δt'²/8 [mm] |",
            "| --- | --- | --- | --- | --- |"]
    for k in traj.via_indices:
        p = traj.points[k, :3]
        miss = np.linalg.norm(x[:, :3] - p, axis=1).min()
        at = np.linalg.norm(traj.sample(traj.knot_times[k])[0][:3] - p)
        rows.append(f"| {k + 1} | ({p[0]:g}, {p[1]:g}, {p[2]:g}) | {miss * 1e3:.2f} | {at * 1e3:.2f} | "
                    f"{traj.via_miss_bound(k) * 1e3:.2f} |")
    rows.append(f"\nMaximum ‖ẍ_d‖ bound over the path: {traj.max_acceleration:.3f} m/s².")
    return "\n".join(rows)


def _effort_table() -> str:
    import numpy as np

    from scara_gym import dynamics
    from scara_gym.params import JOINT_NAMES, ScaraParams
    from scara_gym.trajectory import report_trajectory

    p = ScaraParams()
    traj = report_trajectory(p)
    q, qd, qdd = traj.sample_joint(np.arange(0.0, traj.duration, 0.002))
    tau = np.array([dynamics.inverse_dynamics(a, b, c, p) for a, b, c in zip(q, qd, qdd, strict=True)])
    units = ("N m", "N m", "N", "N m")
    rows = ["| joint | range used | peak q̇_d | peak q̈_d | peak τ (3 kg payload) | limit | peak / limit |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for i, name in enumerate(JOINT_NAMES):
        peak = np.abs(tau[:, i]).max()
        rows.append(f"| {name} | [{q[:, i].min():.3f}, {q[:, i].max():.3f}] | {np.abs(qd[:, i]).max():.3f} | "
                    f"{np.abs(qdd[:, i]).max():.3f} | {peak:.2f} {units[i]} | {p.effort_limits[i]:g} {units[i]} | "
                    f"{peak / p.effort_limits[i]:.1%} |")
    return "\n".join(rows)


def _env_observation() -> str:
    from scara_gym.tracking import OBSERVATION_PARTS, OBSERVATION_SIZE, OBSERVATION_SLICES

    rows = ["| slice | part | size | meaning |", "| --- | --- | --- | --- |"]
    for name, size, meaning in OBSERVATION_PARTS:
        sl = OBSERVATION_SLICES[name]
        rows.append(f"| {sl.start}:{sl.stop} | `{name}` | {size} | {meaning} |")
    rows.append(f"\nTotal: {OBSERVATION_SIZE} entries, float32.")
    return "\n".join(rows)


def _env_info() -> str:
    from scara_gym.tracking import INFO_KEYS

    return "\n".join(["| key | meaning |", "| --- | --- |"] + [f"| `{k}` | {v} |" for k, v in INFO_KEYS])


def _env_kwargs() -> str:
    import inspect

    from scara_gym.env import KWARG_DOCS, ScaraTrackEnv

    rows = ["| kwarg | default | meaning |", "| --- | --- | --- |"]
    for name, par in inspect.signature(ScaraTrackEnv.__init__).parameters.items():
        if name == "self":
            continue
        rows.append(f"| `{name}` | `{par.default!r}` | {KWARG_DOCS[name]} |")
    return "\n".join(rows)


def _env_reward() -> str:
    import inspect

    from scara_gym.env import ScaraTrackEnv
    from scara_gym.tracking import DEFAULT_REWARD_WEIGHTS

    d = inspect.signature(ScaraTrackEnv.__init__).parameters
    w = DEFAULT_REWARD_WEIGHTS
    return "\n".join([
        "| term | formula | default weight | range |", "| --- | --- | --- | --- |",
        f"| `reward_position` | w_p · exp(−‖e_p‖ / σ_p), σ_p = {d['position_scale'].default} m | {w['position']} | "
        f"[0, w_p] |",
        f"| `reward_orientation` | w_φ · exp(−\\|e_φ\\| / σ_φ), σ_φ = {d['orientation_scale'].default} rad | "
        f"{w['orientation']} | [0, w_φ] |",
        f"| `reward_effort` | −w_τ · ‖a‖² / 4 (a: the clipped action) | {w['effort']} | [−w_τ, 0] |",
    ])


def _metric_docs() -> str:
    from scara_evals.metrics import METRIC_DOCS

    return "\n".join(["| metric | meaning |", "| --- | --- |"] + [f"| `{k}` | {v} |" for k, v in METRIC_DOCS.items()])


def _scenarios() -> str:
    from scara_evals.scenarios import SCENARIOS

    rows = ["| scenario | runs | mode | env kwargs | what |", "| --- | --- | --- | --- | --- |"]
    for name, spec in SCENARIOS.items():
        runs = spec.runs
        env = dict(spec.env)
        if spec.payloads:
            env["payload_mass"] = list(spec.payloads)
        kw = ", ".join(f"{k}={v!r}" for k, v in env.items()) or "(defaults)"
        rows.append(f"| `{name}` | {runs} | {spec.mode} | `{kw}` | {spec.description} |")
    return "\n".join(rows)


def _residual_results() -> str:
    import json

    path = ROOT / "scara_policies" / "residual-id" / "verify.json"
    if not path.is_file():
        return "(no shipped policy: run `make train`)"
    v = json.loads(path.read_text())
    s = v["summary"]
    rep, nop = v["report"], v["no_payload"]
    rows = ["| scenario | residual-id RMS mm | inverse dynamics RMS mm | ratio | saturation (residual / ID) |",
            "| --- | --- | --- | --- | --- |"]
    for label, r in (("report (3 kg unknown)", rep), ("no payload", nop)):
        a, b = r["residual"], r["inverse_dynamics"]
        ratio = a["pos_rms_mm"] / b["pos_rms_mm"]
        rows.append(f"| {label} | {a['pos_rms_mm']:.4f} | {b['pos_rms_mm']:.4f} | {ratio:.3f} | "
                    f"{a['saturation_fraction']:.1%} / {b['saturation_fraction']:.1%} |")
    held = v["held_out"]
    rows.append(f"| {len(held)} held-out random paths, payload in [1, 5] kg | median ratio "
                f"{s['held_out_rms_ratio_median']:.3f} | | worst {s['held_out_rms_ratio_worst']:.3f} | "
                f"residual better on {s['held_out_wins']} |")
    return "\n".join(rows)


def _train_config() -> str:
    import dataclasses

    from scara_training import config as settings

    rows = ["| setting | option | default | must be | meaning |", "| --- | --- | --- | --- | --- |"]
    for f in dataclasses.fields(settings.TrainConfig):
        bound = f.metadata["bound"]
        must = bound.words if bound else settings.type_words(settings.hints()[f.name])
        default = "(none)" if f.default is None else f"`{settings.toml_value(f.default)}`"
        rows.append(f"| `{f.name}` | `{settings.option(f.name)}` | {default} | `{must}` | "
                    f"{f.metadata['doc']} |")
    return "\n".join(rows)


#: The report scenario's metrics that README and docs show (written by `make results` from a fresh scara-eval).
RESULTS = ROOT / "docs" / "report_metrics.json"
_SHIPPED_METHOD = "**residual-adaptive** (SAC residual on adaptive, history 4, 10 ms; {runs})"
_LABELS = {"robust": "robust (ε = 0.01)", "robust_eps0.001": "robust (ε = 0.001)",
           "pid_gravity": "pid_gravity (PID + ĝ + B̂ q̈_d)", "computed_torque_integral": "computed torque + integral",
           "residual-id": "**residual-id** (SAC residual on inverse dynamics, 10 ms; the first version)",
           "residual-adaptive": _SHIPPED_METHOD.format(runs="seed 0 of 5"),
           "scratch-sac": "**scratch-sac** (SAC on torques directly, 10 ms; same budget)"}
#: The rows of a --method (its training seeds as one): the benchmark table's mean is over all of its runs.
_METHOD_LABELS = {"residual-adaptive": _SHIPPED_METHOD.format(runs="the five seeds")}
_ORDER = ("pd_gravity", "pid_gravity", "inverse_dynamics", "computed_torque_integral", "robust", "robust_eps0.001",
          "os_inverse_dynamics", "adaptive", "residual-id", "residual-adaptive", "scratch-sac")


def _method(m: dict) -> str:
    """The row a metric row belongs to: its --method (the runs of several seeds as one), else its name."""
    return m.get("method") or m["name"]


def _report_results() -> str:
    import json

    if not RESULTS.is_file():
        return "(no results: run `make results`)"
    rows = {m["name"]: m for m in json.loads(RESULTS.read_text())["scenarios"]["report"]}
    out = ["| controller | RMS ‖e‖ mm | max ‖e‖ mm | steady mm | RMS φ mrad | peak τ1 N m | peak f3 N | sat % | "
           "TV τ /s | µs/step |", "|---|---|---|---|---|---|---|---|---|---|"]
    for name in [n for n in _ORDER if n in rows] + sorted(set(rows) - set(_ORDER)):
        out.append(_report_row(_LABELS.get(name, name), rows[name]))
    if any(m.get("termination") for m in rows.values()):
        from scara_evals.tables import FOOTNOTE

        out.append("\n" + FOOTNOTE)
    return "\n".join(out)


def _report_row(label: str, m: dict) -> str:
    """A README row; a run that ended early says why and when, and its metrics are starred (as scara-eval's)."""
    star = "*" if m.get("termination") else ""
    if star:
        label += f" — ended early: {m['termination']} at {m['duration_s']:.2f} / {m['planned_duration_s']:.2f} s"
    steady = f"{m['steady_state_mm']:.2f}" if m["steady_state_mm"] >= 0.01 else f"{m['steady_state_mm']:.1e}"
    cells = [f"{m['pos_rms_mm']:.4f}", f"{m['pos_max_mm']:.4f}", steady, f"{m['ori_rms_mrad']:.3f}",
             f"{m['tau_peak_theta1']:.1f}", f"{m['tau_peak_d3']:.1f}", f"{m['saturation_fraction']:.1%}",
             f"{m['chattering_per_s']:.0f}", f"{m['compute_mean_us']:.1f}"]
    return f"| {label} | " + " | ".join(c + star for c in cells) + " |"


#: Every controller and policy on every benchmark scenario (written by `make benchmark`).
BENCHMARK = ROOT / "docs" / "benchmark_metrics.json"


def _benchmark_table() -> str:
    """RMS ‖e_p‖ [mm] of every controller and policy (rows) on every scenario (columns): the mean over a scenario's
    runs, the median in brackets where it has several; the best of each column in bold, a run that ended early
    starred."""
    import json

    import numpy as np

    if not BENCHMARK.is_file():
        return "(no benchmark: run `make benchmark`)"
    scenarios = json.loads(BENCHMARK.read_text())["scenarios"]
    rows: dict[str, dict[str, list[dict]]] = {}
    for scenario, runs in scenarios.items():
        for m in runs:
            rows.setdefault(_method(m), {}).setdefault(scenario, []).append(m)
    means = {s: {n: float(np.mean([m["pos_rms_mm"] for m in by[s]])) for n, by in rows.items() if s in by}
             for s in scenarios}
    methods = {m["method"] for runs in scenarios.values() for m in runs if m.get("method")}
    args = json.loads(BENCHMARK.read_text()).get("args", {})
    runs = {s: max(Counter(m["name"] for m in scenarios[s]).values()) for s in scenarios}
    out = [f"(`scara-eval --scenarios {args.get('scenarios')} --seeds {args.get('seeds')}`; runs per controller in "
           "each heading; a method's row, its training seeds as one: that many runs per seed)\n",
           "| controller | " + " | ".join(f"{s} ({runs[s]})" for s in scenarios) + " |",
           "|---" * (len(scenarios) + 1) + "|"]
    for name in [n for n in _ORDER if n in rows] + sorted(set(rows) - set(_ORDER)):
        out.append(f"| {_METHOD_LABELS.get(name) if name in methods else _LABELS.get(name, name)} | " + " | ".join(
            _benchmark_cell(rows[name].get(s), means[s]) for s in scenarios) + " |")
    return "\n".join(out)


def _headline() -> str:
    """Per benchmark scenario: the best classical controller against every learned policy (mean RMS ‖e_p‖ [mm];
    where the scenario has several runs, the IQM with its 95 % bootstrap interval from scara-eval's statistics, and
    the probability that the policy's error is the lower)."""
    import json

    import scara_baselines

    if not BENCHMARK.is_file():
        return "(no benchmark: run `make benchmark`)"
    data = json.loads(BENCHMARK.read_text())
    out = ["| scenario | best classical controller | learned policy | ratio to the best | P(policy better) |",
           "|---|---|---|---|---|"]
    for scenario, runs in data["scenarios"].items():
        stats = dict(data.get("statistics", {}).get(scenario, {}).get("methods", []))
        names = dict.fromkeys(_method(m) for m in runs)
        score = {n: _score(n, [m for m in runs if _method(m) == n], stats) for n in names}
        classical = [n for n in score if n in scara_baselines.names()]
        best = min(classical, key=lambda n: score[n][0])
        for name in [n for n in score if n not in classical]:
            p = _improvement(data, scenario, name, best)
            out.append(f"| {scenario} | {best} {score[best][1]} | {name} {score[name][1]} | "
                       f"{score[name][0] / score[best][0]:.2f} | {p} |")
    return "\n".join(out)


def _score(name: str, runs: list[dict], stats: dict) -> tuple[float, str]:
    """(the value compared, its text): the IQM [CI] of the statistics where there are several runs, else the mean."""
    import numpy as np

    if name in stats and len(runs) > 1:
        s = stats[name]
        return s["iqm"], f"{s['iqm']:.4f} [{s['iqm_ci_low']:.4f}, {s['iqm_ci_high']:.4f}]"
    mean = float(np.mean([m["pos_rms_mm"] for m in runs]))
    return mean, f"{mean:.4f}" + ("*" if any(m.get("termination") for m in runs) else "")


def _improvement(data: dict, scenario: str, a: str, b: str) -> str:
    pairs = data.get("statistics", {}).get(scenario, {}).get("probability_of_improvement", [])
    for pair in pairs:
        if {pair["a"], pair["b"]} == {a, b}:
            p = pair["probability"] if pair["a"] == a else 1.0 - pair["probability"]
            return f"{p:.2f}"
    return "—"


def _benchmark_cell(runs: list[dict] | None, column: dict[str, float]) -> str:
    import numpy as np

    if not runs:
        return "—"
    mean = float(np.mean([m["pos_rms_mm"] for m in runs]))
    text = f"{mean:.4f}" if len(runs) == 1 else f"{mean:.4f} ({float(np.median([m['pos_rms_mm'] for m in runs])):.4f})"
    if any(m.get("termination") for m in runs):
        text += "*"
    return f"**{text}**" if mean == min(column.values()) else text


def _by_run(scenario: str, runs: list[dict]) -> dict[str, list[dict]]:
    """A scenario's metric rows per row label (a --method run: ``NAME[k]``), each sorted by seed."""
    out: dict[str, list[dict]] = {}
    for m in runs:
        out.setdefault(m["name"], []).append(m)
    return {k: sorted(v, key=lambda m: m["seed"]) for k, v in out.items()}


def _seed_rows(runs: dict[str, list[dict]], names: list[str], base: str = "adaptive") -> list[str]:
    """Per policy (row label): the median RMS on the random paths, its ratio to the base's median with a 95 %
    bootstrap interval over the paths, and on how many paths it beats inverse dynamics."""
    import numpy as np

    rng = np.random.default_rng(0)
    ref, id_rms = (np.array([m["pos_rms_mm"] for m in runs[n]]) for n in (base, "inverse_dynamics"))
    out = []
    for name in names:
        rms = np.array([m["pos_rms_mm"] for m in runs[name]])
        idx = rng.integers(0, len(rms), (2000, len(rms)))  # paths resampled, the same ones for both
        boot = np.median(rms[idx], axis=1) / np.median(ref[idx], axis=1)
        lo, hi = np.percentile(boot, [2.5, 97.5])
        out.append(f"{np.median(rms):.4f} | {np.median(rms) / np.median(ref):.3f} [{lo:.3f}, {hi:.3f}] | "
                   f"{int((rms < id_rms).sum())}/{len(rms)}")
    return out


def _seeds_table() -> str:
    """The shipped method's five seeds on the benchmark's held-out scenarios (issue: residual RL that adapts)."""
    import json

    import numpy as np

    if not BENCHMARK.is_file():
        return "(no benchmark: run `make benchmark`)"
    data = json.loads(BENCHMARK.read_text())["scenarios"]
    if "random" not in data or "random_empty" not in data:
        return "(the benchmark lacks the random and random_empty scenarios: run `make benchmark`)"
    random, empty = _by_run("random", data["random"]), _by_run("random_empty", data["random_empty"])
    seeds = sorted(n for n in random if n.startswith("residual-adaptive["))
    pick = {k: _by_run(k, data[k]) for k in ("pick_place", "pick_place_random") if k in data}
    lines = [f"(random: {len(random['adaptive'])} held-out paths, payloads in [1, 5] kg unknown; random_empty: the "
             "same paths at 0 kg; saturation: the largest fraction of steps at an effort limit over every run of "
             "the benchmark, all its scenarios)\n",
             "| run | random: median RMS mm | ratio to adaptive's median [95 % CI] | better than ID | 0 kg: median RMS "
             "mm | ratio to ID at 0 kg | pick_place RMS mm | pick_place_random median mm | saturation |",
             "|---|---|---|---|---|---|---|---|---|"]
    everything = [m for rows in data.values() for m in rows]
    for name, cells in zip(seeds + ["adaptive"], _seed_rows(random, seeds + ["adaptive"]), strict=True):
        e, e_id = (np.median([m["pos_rms_mm"] for m in empty[n]]) for n in (name, "inverse_dynamics"))
        pp = [f"{np.median([m['pos_rms_mm'] for m in pick[k][name]]):.4f}" if k in pick else "—"
              for k in ("pick_place", "pick_place_random")]
        sat = max(m["saturation_fraction"] for m in everything if m["name"] == name)
        lines.append(f"| {name} | {cells} | {e:.4f} | {e / e_id:.2f} | {pp[0]} | {pp[1]} | {sat:.2%} |")
    return "\n".join(lines)


#: The ablation's policies on the held-out scenarios (written by `make ablation`).
ABLATION = ROOT / "docs" / "ablation_metrics.json"


def _ablation_table() -> str:
    """What each part of the shipped method buys: seed 0 of each variant on the random and random_empty paths."""
    import json

    import numpy as np

    if not ABLATION.is_file() or not BENCHMARK.is_file():
        return "(no ablation: run `make benchmark` and `make ablation`)"
    runs = {}
    for scenario in ("random", "random_empty"):  # the ablation's policies, and the others from the benchmark
        rows = json.loads(BENCHMARK.read_text())["scenarios"].get(scenario, []) + \
            json.loads(ABLATION.read_text())["scenarios"].get(scenario, [])
        runs[scenario] = {"residual-adaptive" if k == "residual-adaptive[0]" else k: v
                          for k, v in _by_run(scenario, rows).items()}
    random, empty = runs["random"], runs["random_empty"]
    if not all(b in random and b in empty for b in ("adaptive", "inverse_dynamics")):
        return "(the benchmark lacks the random_empty scenario: run `make benchmark`, then `make ablation`)"
    names = [n for n in ("residual-adaptive", "residual-adaptive-h0", "residual-cti-h4", "residual-id-h4",
                         "residual-id", "scratch-sac") if n in random and n in empty]
    what = {"residual-adaptive": "the shipped method (base adaptive, history 4)",
            "residual-adaptive-h0": "base adaptive, no history",
            "residual-cti-h4": "base computed torque + integral, history 4",
            "residual-id-h4": "base inverse dynamics, history 4",
            "residual-id": "the first version (base inverse dynamics, no history, 4× the steps, fine-tuned)",
            "scratch-sac": "no base: torques directly"}
    lines = [f"(seed 0 of each; random: {len(random['adaptive'])} held-out paths, payloads in [1, 5] kg; 0 kg: the "
             "same paths without payload)\n",
             "| policy | what | random: median RMS mm | ratio to adaptive [95 % CI] | better than ID | 0 kg: median "
             "RMS mm | ratio to ID at 0 kg |", "|---|---|---|---|---|---|---|"]
    for name, cells in zip(names, _seed_rows(random, names), strict=True):
        e, e_id = (np.median([m["pos_rms_mm"] for m in empty[n]]) for n in (name, "inverse_dynamics"))
        lines.append(f"| {name} | {what[name]} | {cells} | {e:.4f} | {e / e_id:.2f} |")
    base = [n for n in ("adaptive", "computed_torque_integral", "inverse_dynamics") if n in random]
    for name in base:
        rms = np.median([m["pos_rms_mm"] for m in random[name]])
        e = np.median([m["pos_rms_mm"] for m in empty[name]])
        lines.append(f"| {name} (controller) | the base alone | {rms:.4f} | | | {e:.4f} | |")
    return "\n".join(lines)


def _robustness_table() -> str:
    """The robustness scenarios, inverse dynamics against the adaptive controller and the shipped method: RMS ‖e_p‖
    [mm] (a mean and the range over the runs where there are several), the pick-and-place split, and what a
    scenario disturbs most (orientation under torque noise and randomisation, the peak under a push)."""
    import json

    from scara_evals.scenarios import ROBUSTNESS_SCENARIOS

    if not BENCHMARK.is_file():
        return "(no benchmark: run `make benchmark`)"
    data = json.loads(BENCHMARK.read_text())["scenarios"]
    names = ("inverse_dynamics", "adaptive", "residual-adaptive")
    out = ["| scenario (runs per controller) | inverse dynamics | adaptive | residual-adaptive (the shipped method: "
           "its runs × its training seeds) |", "|---" * (len(names) + 1) + "|"]
    for scenario in [s for s in ROBUSTNESS_SCENARIOS if s in data]:
        by = {n: [m for m in data[scenario] if _method(m) == n] for n in names}
        cells = [_robustness_cell(scenario, by[n]) if by[n] else "—" for n in names]
        n = len(by["adaptive"])
        out.append(f"| `{scenario}` ({n}) | " + " | ".join(cells) + " |")
    return "\n".join(out)


def _robustness_cell(scenario: str, runs: list[dict]) -> str:
    """A controller's runs of a robustness scenario as text (means over the runs: the evals' own row of them)."""
    from scara_evals.runner import mean_over_seeds

    (m,) = mean_over_seeds([{**r, "name": "method"} for r in runs])  # its seeds' runs as one row
    spread = f" [{m['pos_rms_mm_min']:.4f}–{m['pos_rms_mm_max']:.4f}]" if len(runs) > 1 else ""
    text = f"{m['pos_rms_mm']:.4f}{spread}"
    ended = [r for r in runs if r.get("termination")]
    if ended:
        text += f"; **{len(ended)} ended early** ({ended[0]['termination']} at {ended[0]['duration_s']:.2f} s)"
    if scenario == "pick_place":
        text += (f" (before {m['pos_rms_mm_before']:.4f} / carrying {m['pos_rms_mm_carrying']:.4f} / after "
                 f"{m['pos_rms_mm_after']:.4f}; peak after pick {m['pick_peak_mm']:.3f}, after place "
                 f"{m['place_peak_mm']:.3f}; settle {m['pick_settle_s']:.3f} / {m['place_settle_s']:.3f} s)")
    elif scenario in ("torque_noise", "randomized"):
        text += f"; RMS φ {m['ori_rms_mrad']:.3f} mrad"
    elif scenario == "force_pulse":
        text += f"; max {m['pos_max_mm']:.3f}"
    sat = max(r["saturation_fraction"] for r in runs)
    return text + (f"; saturated {sat:.2%} of the steps" if sat > 0 else "")


#: The controllers and policies on the real drives (written by `make benchmark-drives`).
DRIVES = ROOT / "docs" / "drive_metrics.json"
#: per path kind: (the ideal scenario in benchmark_metrics.json, its industrial and worn twins in drive_metrics.json)
_DRIVE_COLUMNS = {"report path, 3 kg unknown": ("report", "industrial", "worn"),
                  "random paths, 1-5 kg unknown": ("random", "random_industrial", "random_worn")}


def _drive_tables() -> str:
    """Every controller and policy on ideal / industrial / worn drives, one table per path kind: the mean RMS and
    max ‖e_p‖ [mm] over the runs, the saturated share of the physics steps, the runs that ended early."""
    import json

    if not DRIVES.is_file() or not BENCHMARK.is_file():
        return "(no drive benchmark: run `make benchmark`)"
    ideal = json.loads(BENCHMARK.read_text())["scenarios"]
    drives = json.loads(DRIVES.read_text())
    data = {**ideal, **drives["scenarios"]}
    out = [f"(`scara-eval --scenarios {drives.get('args', {}).get('scenarios')} --seeds "
           f"{drives.get('args', {}).get('seeds')}`; the ideal columns from the benchmark above; a cell: mean RMS / "
           "mean max ‖e_p‖ mm, saturated steps, runs ended early of all)\n"]
    for title, (base, industrial, worn) in _DRIVE_COLUMNS.items():
        names = [n for n in _ORDER if any(_method(m) == n for m in data.get(industrial, []))]
        names += sorted({_method(m) for m in data.get(industrial, [])} - set(names))
        out += [f"**{title}**\n", "| controller | ideal | industrial | worn |", "|---|---|---|---|"]
        for name in names:
            cells = [_drive_cell([m for m in data.get(s, []) if _method(m) == name]) for s in (base, industrial, worn)]
            label = _METHOD_LABELS.get(name, _LABELS.get(name, name))
            out.append(f"| {label} | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


def _drive_cell(runs: list[dict]) -> str:
    import numpy as np

    if not runs:
        return "—"
    rms, peak = np.mean([m["pos_rms_mm"] for m in runs]), np.mean([m["pos_max_mm"] for m in runs])
    sat = np.mean([m["saturation_fraction"] for m in runs])
    ended = sum(1 for m in runs if m.get("termination"))
    return f"{rms:.4f} / {peak:.3f}; sat {sat:.1%}; ended {ended}/{len(runs)}"


#: The learned baselines on the real drives (written by `make benchmark-learned`), and identification's reports
#: (`make identification`: docs/identification_<drive>.json).
LEARNED = ROOT / "docs" / "learned_metrics.json"
PLAIN = ROOT / "docs" / "plain_metrics.json"  #: plain PPO's reference on the same scenarios (make benchmark-plain)
_LEARNED_SCENARIOS = {"industrial": "report path, industrial", "worn": "report path, worn",
                      "random_industrial": "random paths, industrial", "random_worn": "random paths, worn",
                      "random_industrial_wide": "random paths, wider draws", "random": "random paths, ideal",
                      "latency": "report path, ideal, 3 ms delay"}
DRIVE_METHOD = "residual-drive"  #: the method on the real drives (make train-drive), as benchmark-learned names it
DRIVE_METHOD_BASE = "computed_torque_integral_identified"
#: the methods that learn by repeating a path, left out of "the best controller that does not repeat the path"
_REPEATING = ("ilc",)


def _best_classical(scenario: str, stats: dict) -> tuple[str, dict] | None:
    """The classical controller of lowest IQM on ``scenario``, over benchmark-learned's, the drive benchmark's and
    the ideal benchmark's statistics (the same tasks: the scenario's seeds), learned policies and path-repeating
    methods left out."""
    import json

    import scara_baselines

    candidates = dict(stats.get("methods", {}))
    for other in (DRIVES, BENCHMARK):
        if other.is_file():
            candidates.update(json.loads(other.read_text()).get("statistics", {}).get(scenario, {}).get("methods", {}))
    known = set(scara_baselines.known())
    classical = {n: m for n, m in candidates.items() if n in known and not n.startswith(_REPEATING)
                 and m["n_tasks"] == len(stats["tasks"])}
    return min(classical.items(), key=lambda kv: kv[1]["iqm"]) if classical else None


def _seed_ratios(rows: list[dict], base: str) -> dict[int, list[float]]:
    """Per run of the drive method: its RMS over ``base``'s on each task (seed) both ran."""
    base_rms = {m["seed"]: m["pos_rms_mm"] for m in rows if m.get("name") == base and not m.get("method")}
    runs: dict[int, list[float]] = {}
    for m in rows:
        if m.get("method") == DRIVE_METHOD and m["seed"] in base_rms:
            runs.setdefault(int(m.get("run", 0)), []).append(m["pos_rms_mm"] / base_rms[m["seed"]])
    return dict(sorted(runs.items()))


def _seed_wins(rows: list[dict], base: str) -> list[float]:
    """Per run of the drive method: the fraction of tasks (seeds) on which it has a lower RMS than ``base``."""
    return [sum(r < 1.0 for r in ratios) / len(ratios) for ratios in _seed_ratios(rows, base).values()]


def _seed_gains(rows: list[dict]) -> str:
    """Per run of the drive method: the residual authority commissioning kept (``commission_gain``; — without)."""
    gains: dict[int, set] = {}
    for m in rows:
        if m.get("method") == DRIVE_METHOD:
            gains.setdefault(int(m.get("run", 0)), set()).add(m.get("commission_gain"))
    return ", ".join("/".join("—" if g is None else f"{g:g}" for g in sorted(v, key=str))
                     for _, v in sorted(gains.items()))


#: the trained methods of benchmark-learned: name → a folder of one of its runs (every run trains the same)
_TRAINED = {DRIVE_METHOD: ROOT / "scara_policies" / "residual-drive-seeds" / "seed-0",
            "residual-drive-tuned": ROOT / "scara_policies" / "ablation" / "residual-drive-tuned",
            "plain-ppo": ROOT / "scara_policies" / "plain-ppo"}


def _training_seconds(name: str) -> float:
    """The robot time [s] a trained method's run used in training (scara_training.train.run_seconds), 0 for
    others."""
    from scara_training.train import run_seconds

    folder = _TRAINED.get(name)
    return run_seconds(folder) if folder is not None and (folder / "config.json").is_file() else 0.0


def _drive_method_budget() -> str:
    """The drive method's seeds: env steps, updates, wall time and its parts, the kept step, robot time."""
    import json

    from scara_training.train import run_seconds

    folders = [f for f in sorted((ROOT / "scara_policies" / "residual-drive-seeds").glob("seed-*"))
               if (f / "summary.json").is_file()]
    if not folders:
        return "(no drive-method seeds: run `make train-drive`)"
    out = ["| seed | env steps | updates | wall s | updates s | env s | evaluations s | kept step | robot time s |",
           "|---|---|---|---|---|---|---|---|---|"]
    for f in folders:
        s, c = json.loads((f / "summary.json").read_text()), json.loads((f / "config.json").read_text())
        p = s["profile_s"]
        updates = max(0, s["steps"] - c["learning_starts"]) // c["train_freq"] * c["gradient_steps"]
        out.append(f"| {f.name.removeprefix('seed-')} | {s['steps']} | {updates} | {s['wall_s']:.0f} | "
                   f"{p['updates']:.0f} | {p['env']:.0f} | {p['evaluation']:.0f} | {s['best_step']} | "
                   f"{run_seconds(f):.0f} |")
    return "\n".join(out) + ("\n\n(robot time: the training episodes' and the evaluation runs' simulated seconds; "
                             "the base's identification adds its own, 70 s.)")


def _drive_method_results() -> str:
    """The drive method against the best classical controller that does not repeat the path, per scenario: IQM
    [95 % CI] over seeds × paths, their ratio, P(method lower), each seed's wins over its base, saturation."""
    import json

    if not LEARNED.is_file():
        return "(no drive-method benchmark: run `make train-drive` and `make benchmark-learned`)"
    data = json.loads(LEARNED.read_text())
    out = ["| scenario | residual-drive IQM mm [95 % CI] | best classical (no repetition) IQM mm [95 % CI] | ratio | "
           "P(residual-drive lower) | seeds' wins over their base | median ratio to the base | commissioned g | "
           "max saturation; ended early |",
           "|---|---|---|---|---|---|---|---|---|"]
    single = []
    for scenario, label in _LEARNED_SCENARIOS.items():
        stats = data.get("statistics", {}).get(scenario)
        if scenario in data["scenarios"] and not stats:
            single.append(label)  # one task: no interval (its means are in the learned-baselines table)
        if not stats or DRIVE_METHOD not in stats["methods"]:
            continue
        mine, best = stats["methods"][DRIVE_METHOD], _best_classical(scenario, stats)
        if best is None:
            continue
        name, theirs = best
        pairs = [p for p in stats["probability_of_improvement"] if p["a"] == DRIVE_METHOD and p["b"] == name]
        poi = f"{pairs[0]['probability']:.3f} [{pairs[0]['ci_low']:.3f}–{pairs[0]['ci_high']:.3f}]" if pairs else "—"
        rows = data["scenarios"][scenario]
        wins = ", ".join(f"{w:.0%}" for w in _seed_wins(rows, DRIVE_METHOD_BASE))
        ratios = [r for v in _seed_ratios(rows, DRIVE_METHOD_BASE).values() for r in v]
        runs = [m for m in rows if m.get("method") == DRIVE_METHOD]
        sat = max(m["saturation_fraction"] for m in runs)
        ended = sum(bool(m.get("termination")) for m in runs)
        out.append(f"| {label} | {_ci(mine)} | {name}: {_ci(theirs)} | {mine['iqm'] / theirs['iqm']:.2f} | {poi} | "
                   f"{wins} | {statistics.median(ratios):.3f} | {_seed_gains(rows)} | {sat:.1%}; "
                   f"{ended}/{len(runs)} |")
    if single:
        out += ["", f"(One path, so no interval: {', '.join(single)}; the means per run are in the table of "
                    "[evals](evals.md#learning-from-the-robot).)"]
    return "\n".join(out)


def _ci(m: dict) -> str:
    return f"{m['iqm']:.4f} [{m['iqm_ci_low']:.4f}–{m['iqm_ci_high']:.4f}]"


def _learned_tables() -> str:
    """Computed torque + integral as shipped, tuned from the datasheet, and on the identified model; the adaptive
    controller on the identified model: mean RMS / max ‖e_p‖ [mm] per scenario, with the robot time learned."""
    import json

    if not LEARNED.is_file():
        return "(no learned-baseline benchmark: run `make benchmark-learned`)"
    data = json.loads(LEARNED.read_text())
    if PLAIN.is_file():  # plain PPO's rows (and the defaults beside it), from its own run of the same seeds
        for s, rows in json.loads(PLAIN.read_text())["scenarios"].items():
            have = {_method(m) for m in data["scenarios"].get(s, [])}  # a controller both ran: its runs once
            data["scenarios"].setdefault(s, []).extend(m for m in rows if _method(m) not in have)
    scenarios = [s for s in _LEARNED_SCENARIOS if s in data["scenarios"]]
    order = ["computed_torque_integral", "computed_torque_integral_tuned", "computed_torque_integral_identified",
             "adaptive_identified"]
    names = sorted({_method(m) for s in scenarios for m in data["scenarios"][s]},
                   key=lambda n: (order.index(n) if n in order else len(order), n))
    out = [f"(`scara-eval --scenarios {data.get('args', {}).get('scenarios')} --seeds "
           f"{data.get('args', {}).get('seeds')}`; a cell: mean RMS / mean max ‖e_p‖ mm, saturated steps, runs "
           "ended early of all; robot time: the identification's excitation and held-out runs, and a trained "
           "method's training episodes and evaluation runs)\n",
           "| controller | robot time s | " + " | ".join(_LEARNED_SCENARIOS[s] for s in scenarios) + " |",
           "|---|---|" + "---|" * len(scenarios)]
    for name in names:
        runs = {s: [m for m in data["scenarios"][s] if _method(m) == name] for s in scenarios}
        seconds = max((m.get("learning_robot_s", 0.0) for r in runs.values() for m in r), default=0.0)
        seconds += _training_seconds(name)
        out.append(f"| {name} | {seconds:g} | " + " | ".join(_drive_cell(runs[s]) for s in scenarios) + " |")
    return "\n".join(out)


def _identification_tables() -> str:
    """Per drive: held-out relative torque error per joint, the condition number; the base parameters (WLS ± 95 %)
    beside the simulated robot's."""
    import json

    reports = {d: ROOT / "docs" / f"identification_{d}.json" for d in ("ideal", "industrial", "worn")}
    if not all(p.is_file() for p in reports.values()):
        return "(no identification reports: run `make identification`)"
    data = {d: json.loads(p.read_text()) for d, p in reports.items()}
    out = ["| drive | held-out error τ1 | τ2 | f3 | τ4 | condition number | robot time s |",
           "|---|---|---|---|---|---|---|"]
    for d, r in data.items():
        e = r["held_out_error"]
        out.append(f"| {d} | " + " | ".join(f"{x:.1%}" for x in e) + f" | {r['condition_number']:.3g} | "
                   f"{r['robot_seconds']:g} |")
    out += ["", "| base parameter | truth | " + " | ".join(f"{d} (WLS ± 95 %)" for d in data) + " |",
            "|---|---|" + "---|" * len(data)]
    rows = data["ideal"]["base_parameters"]
    for i, row in enumerate(rows):
        cells = [f"{data[d]['base_parameters'][i]['wls']:.4g} ± {data[d]['base_parameters'][i]['ci95']:.2g}"
                 for d in data]
        truth = data["industrial"]["base_parameters"][i].get("truth", row.get("truth", float("nan")))
        out.append(f"| {row['parameter']} | {truth:.4g} | " + " | ".join(cells) + " |")
    out.append("\n(truth: the simulated robot's rigid parameters and the industrial draw's Coulomb friction; the "
               "worn drive's friction is twice that, its viscous friction twice the model's)")
    return "\n".join(out)


def _ilc_tables() -> str:
    """Per drive (docs/ilc_<drive>.json, `make ilc`): the rule's choices, link-side RMS / max per trial of both
    measurements, the ratio to the shipped computed torque + integral, and the learned r on another path."""
    import json

    out = []
    for drive in ("industrial", "worn"):
        path = ROOT / "docs" / f"ilc_{drive}.json"
        if not path.is_file():
            return "(no ILC measurement: run `make ilc`)"
        d = json.loads(path.read_text())
        tool, motor, default = d["tool"], d["motor"], d["default"]
        rule = tool["rule"]
        omega = ", ".join(f"{w:.3g}" for w in d["omega"])
        out += [f"**{drive}** (report path, 3 kg unknown, seed {d['seed']}; base poles ω = ({omega}) rad/s; α = "
                f"{rule['alpha']:g}, λ = {rule['lead']} ms, f_Q = {rule['cutoff'][0]:g} Hz, loop delay "
                f"{1e3 * rule['loop_delay']:.3g} ms)\n",
                "| trial | robot time s | tool: RMS / max mm | motor: RMS / max mm | tool, identified base: RMS / max "
                "mm | saturated steps (tool, motor, identified) |", "|---|---|---|---|---|---|"]
        ident = d.get("tool_identified", {"trials": [None] * len(tool["trials"])})["trials"]

        def cell(tr: dict | None) -> str:
            if tr is None:
                return "—"
            return f"{tr['rms_mm']:.4f} / {tr['max_mm']:.3f}" + (f" (ended: {tr['termination']})"
                                                                  if tr["termination"] else "")

        for a, b, c in zip(tool["trials"], motor["trials"], ident, strict=True):
            sat = f"{a['saturated']}, {b['saturated']}, {c['saturated'] if c else '—'}"
            out.append(f"| {a['trial']} | {a['robot_time_s']:g} | {cell(a)} | {cell(b)} | {cell(c)} | {sat} |")
        last_t, last_m = tool["trials"][-1]["rms_mm"], motor["trials"][-1]["rms_mm"]
        ended = f", ended early ({default['termination']} at {default['duration_s']:.3g} s)" \
            if default["termination"] else ""
        other = tool["other_path"]
        out += ["", f"`computed_torque_integral` as shipped on the same episode: {default['rms_mm']:.4f} mm RMS, "
                f"{default['max_mm']:.3f} max, saturated {default['saturated_fraction']:.1%}{ended}. Last trial / "
                f"that: tool {last_t / default['rms_mm']:.4f}, motor {last_m / default['rms_mm']:.4f}. On a random "
                f"path it did not learn (seed {d['seed']}): {other['without_rms_mm']:.3f} mm RMS without r, "
                f"{other['with_rms_mm']:.3f} with the tool-learned r"
                + (f" (ended: {other['with_termination']})" if other["with_termination"] else "") + ".", ""]
    return "\n".join(out)


@dataclasses.dataclass(frozen=True)
class InputBound:
    """A number a user gives outside the env kwargs: ``kind`` (train: a TrainConfig field, its option and TOML key;
    eval: a scara-eval option; tune: a key of a scara-tune search file's [tune]; policy: a policy.json field),
    ``name`` (the field, option or key), its range (as the
    code checks it), whether it is whole, its unit and why."""

    kind: str
    name: str
    low: float
    high: float
    low_open: bool
    integer: bool
    range: str
    unit: str
    why: str

    def given_as(self) -> str:
        if self.kind == "train":
            return f"`scara-train --{self.name.replace('_', '-')}`, `--config` key `{self.name}`"
        if self.kind == "tune":
            return f"`scara-tune --space` key `[tune] {self.name}`"
        return f"`scara-eval {self.name}`" if self.kind == "eval" else f"policy.json `{self.name}`"


def input_bounds() -> list[InputBound]:
    """Every number ``scara-train``, ``scara-eval``, ``scara-tune``'s [tune] and ``policy.json`` take, from the
    bounds their checks read: the :class:`~scara_training.config.Range` of each numeric TrainConfig field,
    scara_evals.cli.COUNTS, scara_training.tune.space.TUNE_BOUNDS, scara_policies.policy.POLICY_BOUNDS
    (docs/reliability.md#bounds; tests/test_bounds_cli.py tries each row)."""
    from typing import get_args

    from scara_evals.cli import COUNTS
    from scara_policies.policy import POLICY_BOUNDS
    from scara_training import config as settings
    from scara_training.tune.space import TUNE_BOUNDS

    rows = []
    for f in dataclasses.fields(settings.TrainConfig):
        bound = f.metadata["bound"]
        if bound is None or bound.range is None:
            continue
        r = bound.range
        more = "" if bound.words == f"in {r.text()}" else f"; must be {bound.words}"
        integer = settings.hints()[f.name] is int or int in get_args(settings.hints()[f.name])
        rows.append(InputBound("train", f.name, r.low, r.high, r.low_open, integer, r.text(), r.unit, r.why + more))
    for option, (most, unit, why) in COUNTS.items():
        rows.append(InputBound("eval", option, 1, most, False, True, f"[1, {most}]", unit, why))
    for key, t in TUNE_BOUNDS.items():
        r = t.range
        rows.append(InputBound("tune", key, r.low, r.high, r.low_open, t.whole, r.text(), r.unit,
                               r.why + ("; may be left out" if t.optional else "")))
    for key, b in POLICY_BOUNDS.items():
        integer = isinstance(b.low, int) and isinstance(b.high, int)
        rows.append(InputBound("policy", key, b.low, b.high, b.low_open, integer, b.text(), b.unit, b.why))
    return rows


def _input_bounds() -> str:
    rows = ["| given as | range | whole | unit | why |", "| --- | --- | --- | --- | --- |"]
    rows += [f"| {b.given_as()} | {b.range} | {'yes' if b.integer else ''} | {b.unit} | {b.why} |"
             for b in input_bounds()]
    return "\n".join(rows) + f"\n\n{len(rows) - 2} numbers."


def _env_bounds() -> str:
    from scara_gym.bounds import table

    return table()


def _drive_presets() -> str:
    from scara_gym.drive import preset_table

    return preset_table()


def _drive_observation() -> str:
    """What the controllers are given under each preset (from the presets and the robot's gears)."""
    from scara_gym.drive import PRESETS, encoder_quantum
    from scara_gym.params import ScaraParams

    p = ScaraParams()
    out = ["| preset | positions q (`info[\"q\"]`, an inner controller's q) | quantum at the link (θ1, θ2, d3, θ4) | "
           "velocities q̇ | delay (observation + action) |", "|---|---|---|---|---|"]
    for name, d in PRESETS.items():
        side = "motor side (link − deflection)" if d.elastic else "the joints (= link side)"
        quantum = encoder_quantum(d, p)
        q_text = "exact" if d.encoder_bits is None else ", ".join(
            f"{v * 1e6:.3g} {'µm' if i == 2 else 'µrad'}" for i, v in enumerate(quantum))
        bits = "" if d.encoder_bits is None else f" ({d.encoder_bits[0]}-bit motor encoders)"
        v_text = "exact" if d.velocity_filter_hz is None else (
            f"backward difference of q through a {d.velocity_filter_hz:g} Hz first-order filter")
        delay = f"{d.observation_delay} + {d.action_delay} ms" if d.observation_delay or d.action_delay else "none"
        out.append(f"| `{name}` | {side}{bits} | {q_text} | {v_text} | {delay} |")
    return "\n".join(out)


def _drive_curves() -> str:
    """The drive method's learning curves per drive preset (docs/drive_curves.json, tools/drive_curves.py): the IQM
    [95 % CI] over seeds × evaluation runs at each kept step."""
    import json

    path = ROOT / "docs" / "drive_curves.json"
    if not path.is_file():
        return "(no curves: `make train-drive` then `make drive-curves` write docs/drive_curves.json)"
    data = json.loads(path.read_text())
    drives = list(data["drives"])
    steps = [p["steps"] for p in data["drives"][drives[0]]]
    out = ["| env steps | " + " | ".join(f"{d}: IQM mm [95 % CI]" for d in drives) + " |",
           "|---|" + "---|" * len(drives)]
    for i, step in enumerate(steps):
        out.append(f"| {step} | " + " | ".join(_ci(data["drives"][d][i]) for d in drives) + " |")
    out.append(f"\n({len(data['runs'])} seeds × the training's evaluation runs (the report path and the held-out "
               "paths); step 0 is the base.)")
    return "\n".join(out)


LEARNING_CURVE = ROOT / "docs" / "img" / "learning_curve.json"  #: the shipped method's five seeds' curve's data


def _steps(n: int) -> str:
    """An env step count in the docs' form (10 000)."""
    return f"{n:,}".replace(",", " ")


def _learning_curve_text() -> str:
    """The text under the shipped method's learning curve (docs/training.md), from the figure's data
    (docs/img/learning_curve.json, tools/seed_curves.py) and the five seeds' eval.json and summary.json."""
    import json

    import scara_policies

    if not LEARNING_CURVE.is_file():
        return "(no curve: `make docs` draws docs/img/learning_curve.png and its .json)"
    points = {p["steps"]: p for p in json.loads(LEARNING_CURVE.read_text())}
    first, last = min(points), max(points)
    seeds = [(json.loads((f / "eval.json").read_text()), json.loads((f / "summary.json").read_text()))
             for f in scara_policies.SEEDS]
    base = seeds[0][0][0]["report_delayed"]["pos_rms_mm"]
    # the first evaluation from which a seed's models break under the delay (10 × the base's error) for good
    broke = [min(e["steps"] for e in ev if all(x["report_delayed"]["pos_rms_mm"] > 10 * base
                                               for x in ev if x["steps"] >= e["steps"])) for ev, _ in seeds]
    delayed = [ev[-1]["report_delayed"]["pos_rms_mm"] for ev, _ in seeds]
    kept = [summary["best_step"] for _, summary in seeds]
    iqm = " → ".join(f"{points[k]['iqm']:.3f}" for k in sorted(points))
    text = (f"The shipped method's {len(seeds)} seeds (`scara_policies.SEEDS`) from their `eval.json`: at each "
            "evaluation the IQM over seeds × the evaluation's runs (the report path, the held-out paths and the "
            "report path under the 3 ms torque delay) and its 95 % stratified-bootstrap interval (rliable, "
            "`tools/seed_curves.py`, `make docs`); step 0 is the base, the adaptive controller. The IQM goes "
            f"{iqm} mm from step {_steps(first)} to {_steps(last)}. The band's top is the delayed report path: every "
            f"seed's models break under the delay from {_steps(min(broke))}–{_steps(max(broke))} steps on "
            f"({min(delayed):.0f}–{max(delayed):.0f} mm at {_steps(last)} steps, against the base's {base:.3f} mm), "
            "which is why the kept models are early ones (steps "
            f"{', '.join(_steps(k) for k in kept)} for seeds 0–{len(seeds) - 1}; [five seeds](#five-seeds)).")
    return textwrap.fill(text, width=116, break_long_words=False, break_on_hyphens=False)


def _train_profile() -> str:
    """A quiet `make train` on a fresh clone: the session's wall time per part and the make's own
    (docs/train_profile.json, written by tools/train_profile.py; kept apart from the shipped run's summary.json,
    which was timed beside other runs)."""
    import json

    path = ROOT / "docs" / "train_profile.json"
    record = json.loads(path.read_text()) if path.is_file() else {}
    profile = record.get("summary", {}).get("profile_s")
    if not profile or "settings" not in record:
        return "(no profile: `make train-profile` writes docs/train_profile.json)"
    wall, cfg = profile["wall"], record["settings"]
    steps = list(range(0 if cfg["eval_at_start"] else cfg["eval_every"], cfg["steps"] + 1, cfg["eval_every"]))
    at = ", ".join(f"{k / 1000:g}k" if k else "0" for k in steps)
    delayed = f", and the report's under a {cfg['eval_torque_delay'] * 1e3:g} ms torque delay" \
        if cfg["eval_torque_delay"] else ""
    words = {"updates": "SAC's gradient updates (`model.train`)", "env": "env steps and resets (the residual env, "
             f"its base, `{cfg.get('base', 'adaptive')}`, at 1 kHz inside)",
             "evaluation": f"evaluations ({len(steps)}: steps {at}; "
                           f"{cfg['eval_paths']} held-out paths and the report's, whole{delayed})",
             "checkpoint": "checkpoints (model, replay buffer, exports)",
             "other": "the rest: SB3's collection loop (the actor's forward pass for each action, the replay "
             "buffer), set-up"}
    rows = ["| part | s | share |", "|---|---|---|"]
    rows += [f"| {words[k]} | {profile[k]:.1f} | {profile[k] / wall:.1%} |" for k in words]
    rows.append(f"| the session (`scara-train`) | {wall:.1f} | 100 % |")
    rows.append(f"\n{record['what']}: **{_min_s(record['make_train_wall_s'])} wall** for `make train`, the "
                f"`scara-train` session of the table **{_min_s(wall)}**.")
    check = record.get("check")
    if check:
        seeds = check["shipped_iqm_mm"].values()
        rows.append(f"`make train-check` on that run: IQM {check['iqm_mm']:.4f} mm on the {check['paths']} held-out "
                    f"`{check['scenario']}` paths, the five shipped seeds' {min(seeds):.4f}–{max(seeds):.4f} mm: "
                    f"**{'within' if check['within'] else 'outside'}** their range.")
    return "\n".join(rows)


def _min_s(seconds: float) -> str:
    minutes, rest = divmod(round(seconds), 60)
    return f"{minutes} min {rest} s"


PI_HAT_SETTLED_S = 0.2  #: from when the adaptive m̂_l3's band around its true value is quoted [s]
PI_HAT_ALONG_S = 1.0  #: from when m̂_l3's error along the path is quoted in the payloads' table [s]
PI_HAT_PAYLOADS = (1.5, 3.0, 5.0)  #: the payloads of that table [kg] (3 kg: the report scenario's, the figure's)


def pi_hat_run(payload: float | None = None) -> dict[str, dict[str, float]]:
    """The adaptive controller's π̂(t) on the report scenario (the run behind eval_pi_hat_adaptive.png), with
    ``payload`` [kg] on the arm instead of the scenario's (None: the scenario's): per adapted parameter its start,
    min, max and end value, its true value and the robot's without the payload [kg, kg m²], and m̂_l3's largest
    relative error from :data:`PI_HAT_SETTLED_S` on (``settled``), from :data:`PI_HAT_ALONG_S` to the path's end
    (``along``) and at the end (``end_rel``); the payload [kg]. One run per payload (cached): the text under the
    figure and the payloads' table quote the same one."""
    from scara_evals.scenarios import jobs_for

    return _pi_hat_run(float(jobs_for("report")[0]["env"]["payload_mass"] if payload is None else payload))


@functools.cache
def _pi_hat_run(payload: float) -> dict[str, dict[str, float]]:
    import numpy as np

    import scara_baselines
    from scara_evals.learned import gains_for
    from scara_evals.plots import ADAPTED, true_parameters
    from scara_evals.rollout import rollout
    from scara_evals.scenarios import jobs_for
    from scara_gym.params import DYNAMIC_PARAMETER_NAMES

    job = jobs_for("report")[0]
    env = {k: v for k, v in job["env"].items() if k != "payload_mass"}
    log = rollout(scara_baselines.make("adaptive", **gains_for("adaptive", job["env"])), job["seed"], "adaptive",
                  reset_options={"payload_mass": payload}, mode=job["mode"], **env)
    true, bare = true_parameters(log.payload_mass), true_parameters(0.0)
    out: dict[str, dict[str, float]] = {"payload": {"mass": float(log.payload_mass)}}
    along = (log.t > PI_HAT_ALONG_S) & (log.t <= log.path_duration)
    for name in ADAPTED:
        v = log.internal["pi_hat"][:, DYNAMIC_PARAMETER_NAMES.index(name)]
        rel = np.abs(v - true[name]) / true[name]
        out[name] = {"start": float(v[0]), "min": float(v.min()), "max": float(v.max()), "end": float(v[-1]),
                     "true": true[name], "bare": bare[name], "settled": float(np.max(rel[log.t >= PI_HAT_SETTLED_S])),
                     "along": float(np.max(rel[along])), "end_rel": float(rel[-1])}
    return out


def _closed(i: dict[str, float]) -> float:
    """The share of Î_l4's initial error closed at the end."""
    return 1.0 - abs(i["end"] - i["true"]) / abs(i["start"] - i["true"])


def _pi_hat_payloads() -> str:
    """The adaptive estimates' table over payloads (docs/baselines.md), from :func:`pi_hat_run`."""
    lines = [f"| payload | true m_l3 | m̂_l3 along the path (from {PI_HAT_ALONG_S:g} s) | m̂_l3 at the end | true I_l4 "
             "| Î_l4 at the end |", "| --- | --- | --- | --- | --- | --- |"]
    for mass in PI_HAT_PAYLOADS:
        run = pi_hat_run(mass)
        m, i = run["m_l3"], run["I_l4"]
        side = "past" if i["end"] > i["true"] else "short of"
        lines.append(f"| {mass:g} kg | {m['true']:g} kg | within {100 * m['along']:.2f} % | {m['end']:.4g} kg, rel. "
                     f"error {m['end_rel']:.0e} | {1e3 * i['true']:.2f} g m² | {1e3 * i['end']:.2f} g m² ({side} it; "
                     f"{100 * _closed(i):.0f} % of the error closed) |")
    return "\n".join(lines)


def _sci(x: float) -> str:
    """``x`` in the docs' 5.28e-3 form (three significant digits)."""
    mantissa, exponent = f"{x:.2e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def _pi_hat_text() -> str:
    """The paragraph under the adaptive π̂(t) figure, from :func:`pi_hat_run`."""
    run = pi_hat_run()
    m, i, payload = run["m_l3"], run["I_l4"], run["payload"]["mass"]
    closed = _closed(i)  # as the payloads' table of docs/baselines.md
    side = "past" if i["end"] > i["true"] else "short of"
    text = ("`pi_hat_<name>.png`: the two adapted parameters against their true values, taken from `ScaraParams` "
            f"with the run's payload (m_l3 = quill + wrist {m['bare']:g} + payload {payload:g} = {m['true']:g} kg; "
            f"I_l4 = wrist {_sci(i['bare'])} + payload = {_sci(i['true'])} kg m²), not from the controller. "
            f"m̂_l3 leaves the nominal {m['start']:g} kg (the robot without the payload) at once, overshoots to "
            f"{m['max']:.1f} kg, stays within {100 * m['settled']:.1f} % of {m['true']:g} kg from "
            f"t = {PI_HAT_SETTLED_S:g} s and ends at {m['end']:.3f} kg; Î_l4 starts at {_sci(i['start'])} kg m², "
            f"swings between {_sci(i['min'])} and {_sci(i['max'])} and ends at {_sci(i['end'])}, {side} the true "
            f"{_sci(i['true'])} ({100 * closed:.0f} % of its initial error closed) — the path excites I_l4 little, "
            "and the law guarantees only Y(π̂ − π) → 0 (the report's caveat):")
    return textwrap.fill(text, width=116, break_long_words=False, break_on_hyphens=False)


GENERATORS: dict[str, Callable[[], str]] = {
    "pi-hat-text": _pi_hat_text,
    "pi-hat-payloads": _pi_hat_payloads,
    "learning-curve-text": _learning_curve_text,
    "train-profile": _train_profile,
    "drive-curves": _drive_curves,
    "seeds-table": _seeds_table,
    "ablation-table": _ablation_table,
    "report-results": _report_results,
    "benchmark-table": _benchmark_table,
    "headline": _headline,
    "robustness-table": _robustness_table,
    "drive-tables": _drive_tables,
    "drive-presets": _drive_presets,
    "learned-tables": _learned_tables,
    "drive-method-results": _drive_method_results,
    "drive-method-budget": _drive_method_budget,
    "ilc-tables": _ilc_tables,
    "identification-tables": _identification_tables,
    "drive-observation": _drive_observation,
    "manipulability-table": _manipulability,
    "via-table": _via_table,
    "effort-table": _effort_table,
    "env-observation": _env_observation,
    "env-info": _env_info,
    "env-kwargs": _env_kwargs,
    "env-bounds": _env_bounds,
    "input-bounds": _input_bounds,
    "env-reward": _env_reward,
    "metric-docs": _metric_docs,
    "scenarios": _scenarios,
    "residual-results": _residual_results,
    "train-config": _train_config,
}


def render(text: str) -> str:
    """``text`` with every known generated block replaced by the current output of its generator."""
    for name, gen in GENERATORS.items():
        pattern = re.compile(rf"(<!-- {re.escape(name)} -->\n)(.*?)(<!-- /{re.escape(name)} -->)", re.S)
        text = pattern.sub(lambda m, g=gen: m.group(1) + g().rstrip("\n") + "\n" + m.group(3), text)
    return text


def doc_files() -> list[Path]:
    return sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]


def main() -> int:
    for path in doc_files():
        old = path.read_text()
        new = render(old)
        if new != old:
            path.write_text(new)
            print(f"updated {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
