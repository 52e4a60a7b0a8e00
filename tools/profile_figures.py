"""Performance profiles of the benchmark's random scenarios (docs/evals.md#performance-profiles):
``python tools/profile_figures.py`` → docs/img/profile_<scenario>.png.

The convention: the errors are used as they are, lower is better, so a method's profile at τ is **the fraction of its
runs × tasks whose RMS position error ``pos_rms_mm`` is ≤ τ** [mm], τ on a log axis (rliable's score distribution
P(score > τ) read for errors: P(error ≤ τ)). A run that **ended early** counts as reaching no τ (its error is taken as
+∞): its RMS covers only the time it ran. The bands are rliable's stratified bootstrap
(``library.create_performance_profile``, percentile, runs and tasks resampled) with scara_evals.statistics'
settings (CONFIDENCE, REPS, numpy's global RNG seeded with SEED).

Reads the per-run rows of docs/learned_metrics.json, docs/drive_metrics.json, docs/benchmark_metrics.json and
docs/plain_metrics.json (a method from the first file that has it on the scenario; the tasks are the same seeds in
every file); the runs of a ``--method`` (rows ``NAME[k]``) are pooled as one method, as scara_evals.statistics does.
Drawn: the :data:`N_CLASSICAL` classical controllers of largest area under the profile, and every learned method.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from scara_evals.statistics import CONFIDENCE, METRIC, REPS, SEED, score_matrices, seeded_global_rng  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "img"
#: the metric files, in the order a method is taken from (the first that has it on a scenario)
SOURCES = tuple(ROOT / "docs" / f"{name}_metrics.json" for name in ("learned", "drive", "benchmark", "plain"))
SCENARIOS = ("random", "random_industrial", "random_worn", "random_industrial_wide")
N_CLASSICAL = 3  #: the classical controllers drawn per scenario: those of largest area under the profile
N_TAU = 200  #: thresholds τ per profile, log-spaced
TITLES = {"random": "random paths, ideal robot", "random_industrial": "random paths, industrial drive",
          "random_worn": "random paths, worn drive", "random_industrial_wide": "random paths, industrial, wider draws"}


def profile(errors: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """The fraction of the runs × tasks ``errors`` [mm] (+∞: ended early) that are ≤ each τ of ``taus`` [mm]."""
    return np.mean(np.asarray(errors)[..., None] <= np.asarray(taus), axis=tuple(range(np.ndim(errors))))


def profiles(matrices: dict[str, np.ndarray], taus: np.ndarray, reps: int = REPS, seed: int = SEED,
             confidence: float = CONFIDENCE) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Per method its :func:`profile` over ``taus`` and the 2 × len(taus) bootstrap band (rliable's
    ``create_performance_profile``, runs and tasks resampled, numpy's global RNG seeded with ``seed`` per method)."""
    from rliable import library

    points, bands = {}, {}
    for name, errors in matrices.items():
        with seeded_global_rng(seed):
            p, b = library.create_performance_profile({name: errors}, taus, custom_profile_func=profile,
                                                      task_bootstrap=True, reps=reps,
                                                      confidence_interval_size=confidence)
        points[name], bands[name] = np.asarray(p[name]), np.asarray(b[name])
    return points, bands


def scenario_rows(scenario: str, sources: Sequence[Path] = SOURCES) -> list[dict]:
    """The metric rows of ``scenario``: each method (``method`` or ``name``) from the first of ``sources`` that has
    it."""
    rows: list[dict] = []
    seen: set[str] = set()
    for path in sources:
        if not path.is_file():
            continue
        found = json.loads(path.read_text()).get("scenarios", {}).get(scenario, [])
        new = [r for r in found if str(r.get("method", r["name"])) not in seen]
        seen |= {str(r.get("method", r["name"])) for r in new}
        rows += new
    return rows


def error_matrices(rows: Sequence[dict]) -> dict[str, np.ndarray]:
    """Per method its runs × tasks matrix of ``pos_rms_mm`` [mm] (scara_evals.statistics.score_matrices), a run
    that ended early set to +∞."""
    matrices, _, cells = score_matrices(rows, METRIC)
    return {name: np.where([[bool(c.get("termination")) for c in line] for line in cells[name]], np.inf, m)
            for name, m in matrices.items()}


def tau_grid(matrices: dict[str, np.ndarray], n: int = N_TAU) -> np.ndarray:
    """``n`` log-spaced τ [mm] from the decade below the smallest error to the decade above the largest finite one."""
    finite = np.concatenate([m[np.isfinite(m)] for m in matrices.values()])
    low, high = np.floor(np.log10(finite.min())), np.ceil(np.log10(finite.max()))
    return np.logspace(low, max(high, low + 1), n)


def chosen(matrices: dict[str, np.ndarray], taus: np.ndarray, n_classical: int = N_CLASSICAL) -> list[str]:
    """The methods drawn: the ``n_classical`` classical controllers (scara_baselines.known()) of largest mean
    profile over ``taus`` (the area under it on the log axis), then every learned method, each group best first."""
    import scara_baselines

    known = set(scara_baselines.known())
    area = {n: float(np.mean(profile(m, taus))) for n, m in matrices.items()}
    best = sorted(matrices, key=lambda n: (-area[n], n))
    return [n for n in best if n in known][:n_classical] + [n for n in best if n not in known]


def _label(name: str, errors: np.ndarray) -> str:
    runs, tasks = errors.shape
    early = int(np.sum(~np.isfinite(errors)))
    return (f"{name} ({runs} seeds × {tasks} paths)" if runs > 1 else f"{name} ({tasks} paths)") + \
        (f", {early}/{errors.size} ended early" if early else "")


def method_colors(scenarios: Sequence[str], sources: Sequence[Path] = SOURCES) -> dict[str, tuple[float, ...]]:
    """One colour per method drawn on any of ``scenarios`` (scara_evals.plots.qualitative_colors, in the order they
    are first drawn): a method has the same colour in every profile figure."""
    from scara_evals.plots import qualitative_colors

    names: dict[str, None] = {}
    for scenario in scenarios:
        rows = scenario_rows(scenario, sources)
        if rows:
            matrices = error_matrices(rows)
            names.update(dict.fromkeys(chosen(matrices, tau_grid(matrices))))
    palette = qualitative_colors()
    return {n: palette[k % len(palette)] for k, n in enumerate(names)}


def draw(scenario: str, out: Path, reps: int = REPS, sources: Sequence[Path] = SOURCES,
         colors: dict[str, tuple[float, ...]] | None = None) -> Path | None:
    """The profile figure of ``scenario`` into ``out``/profile_<scenario>.png (``colors``: per method, default
    :func:`method_colors` of this scenario); None if no source has it."""
    from rliable import plot_utils

    rows = scenario_rows(scenario, sources)
    if not rows:
        return None
    import scara_baselines

    matrices = error_matrices(rows)
    taus = tau_grid(matrices)
    names = chosen(matrices, taus)
    points, bands = profiles({n: matrices[n] for n in names}, taus, reps=reps)
    classical = set(scara_baselines.known())
    colors = colors or method_colors([scenario], sources)
    fig, ax = plt.subplots(figsize=(7.5, 5.4))
    plot_utils.plot_performance_profiles(
        {_label(n, matrices[n]): points[n] for n in names}, taus,
        performance_profile_cis={_label(n, matrices[n]): bands[n] for n in names},
        colors={_label(n, matrices[n]): colors[n] for n in names},
        linestyles={_label(n, matrices[n]): "--" if n in classical else "-" for n in names}, ax=ax,
        xlabel="τ: link-side RMS ‖e_p‖ [mm]", ylabel="fraction of runs × paths with RMS ≤ τ",
        labelsize="medium", ticklabelsize="small")
    ax.set_xscale("log")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(f"{TITLES.get(scenario, scenario)}: performance profiles ({CONFIDENCE:.0%} bands; "
                 "ended early = never ≤ τ)", fontsize=9)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    fig.tight_layout()
    path = out / f"profile_{scenario}.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--reps", type=int, default=REPS, help="bootstrap replications")
    args = ap.parse_args(argv)
    scenarios = args.scenarios.split(",")
    colors = method_colors(scenarios)
    for scenario in scenarios:
        path = draw(scenario, args.out, args.reps, colors=colors)
        print(f"wrote {path}" if path else f"{scenario}: in no metrics file, skipped")


if __name__ == "__main__":
    main()
