"""The ILC figure of docs/ilc.md: link-side RMS tool error per trial, both measurements (log y), and the error
over time of trial 0 against the last trial, from the measurement files of ``python -m scara_evals.trials
--measure`` (docs/ilc_<drive>.json: ``make ilc``).

``python tools/ilc_figures.py`` → docs/img/ilc_trials.png.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "img" / "ilc_trials.png"
DRIVES = ("industrial", "worn")
STYLE = {"tool": ("tab:blue", "o", "tool (link side)"), "motor": ("tab:red", "s", "motor encoders"),
         "tool_identified": ("tab:green", "^", "tool, identified base")}


def load(drive: str) -> dict | None:
    path = ROOT / "docs" / f"ilc_{drive}.json"
    return json.loads(path.read_text()) if path.exists() else None


def main() -> None:
    found = {d: m for d in DRIVES if (m := load(d)) is not None}
    if "industrial" not in found:
        raise SystemExit("run `make ilc` first (scara-ilc --drive industrial --measure docs/ilc_industrial.json)")
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), gridspec_kw={"width_ratios": [1, 1.6]})
    ax = axes[0]
    for drive, m in found.items():
        for meas, (colour, marker, label) in STYLE.items():
            if meas not in m:
                continue
            rows = m[meas]["trials"]
            worn = drive != "industrial"
            ax.semilogy([r["trial"] for r in rows], [r["rms_mm"] for r in rows], marker=marker, color=colour,
                        ls="--" if worn else "-", mfc="none" if worn else colour, label=f"{label}, {drive}")
        default = m["default"]
        if not default["termination"]:
            ax.axhline(default["rms_mm"], color="0.4", lw=0.8, ls=":")
            ax.axhline(default["rms_mm"] / 10, color="0.4", lw=0.8, ls="-.")
    ax.set_xlabel("trial (0: no learning)")
    ax.set_ylabel("link-side RMS ‖x_d − x‖ [mm]")
    ax.set_title("ILC, report path, 3 kg unknown\n(industrial: dotted the shipped CT+I, dash-dot 1/10 of it)",
                 fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax = axes[1]
    ind = found["industrial"]
    last = ind["trials"] - 1
    ax.plot(ind["tool"]["t"], ind["tool"]["first_error_mm"], color="0.5", lw=0.8, label="trial 0 (r = 0)")
    for meas, (colour, _, label) in STYLE.items():
        if meas not in ind:
            continue
        ax.plot(ind[meas]["t"], ind[meas]["last_error_mm"], color=colour, lw=0.8, label=f"trial {last}, {label}")
    ax.set_yscale("log")
    ax.set_ylim(1e-3, None)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("‖x_d − x‖ [mm] (every 50 ms)")
    ax.set_title("industrial drive: the error along the path", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, dpi=110)
    print(OUT.relative_to(ROOT))


if __name__ == "__main__":
    main()
