"""The tables of a ``scara-eval`` run, printed and in report.md: one row per controller and scenario condition.

Columns of a controller table (docs/evals.md): the controller; the condition, when the scenario has several (a
sweep's payload); ``n``, the runs of the condition, when one has several (they are aggregated: the paths of
``random``, the seeds of ``--seeds N``); ``end``, ``ok`` or why and when the run ended early (``k/n ended early``
over several runs); ``sim s``, the simulated time over the episode's full length; then the metrics — the means over
the n runs, with the RMS error's median [min–max] beside its mean. A row one of whose runs ended early has its
metrics starred (:data:`FOOTNOTE`): they cover less than the whole episode and do not compare with the others.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from scara_evals.runner import mean_over_seeds
from scara_evals.scenarios import CONDITION_COLUMNS


@dataclass(frozen=True)
class Column:
    """A table column: its header and the text of a row's cell."""

    header: str
    cell: Callable[[dict], str]
    metric: bool = True  #: a figure of the run's metrics: starred in a row that ended early


def _fmt(fmt: str, value: Any) -> str:
    """``value`` formatted, ``—`` for NaN (a metric the run does not define) and ``str(value)`` if fmt refuses it."""
    if isinstance(value, float) and math.isnan(value):
        return "—"
    try:
        return fmt.format(value)
    except (ValueError, TypeError):
        return str(value)


def metric(key: str, header: str, fmt: str) -> Column:
    """The column of the metric ``key``."""
    return Column(header, lambda row: _fmt(fmt, row.get(key, math.nan)))


def label(key: str, header: str, fmt: str = "{}") -> Column:
    """A column that names a row (never starred)."""
    return Column(header, lambda row: _fmt(fmt, row.get(key, math.nan)), metric=False)


CONTROLLER_METRICS = (
    metric("pos_rms_mm", "RMS ‖e‖ mm", "{:.4f}"), metric("pos_max_mm", "max ‖e‖ mm", "{:.4f}"),
    metric("steady_state_mm", "steady mm", "{:.2e}"), metric("ori_rms_mrad", "RMS φ mrad", "{:.4f}"),
    metric("tau_peak_theta1", "peak τ1", "{:.1f}"), metric("tau_peak_theta2", "peak τ2", "{:.1f}"),
    metric("tau_peak_d3", "peak f3", "{:.1f}"), metric("tau_peak_theta4", "peak τ4", "{:.2f}"),
    metric("saturation_fraction", "sat %", "{:.1%}"), metric("chattering_per_s", "TV τ /s", "{:.0f}"),
    metric("compute_mean_us", "µs/step", "{:.1f}"), metric("compute_p99_us", "p99 µs", "{:.1f}"),
)
IK_COLUMNS = (
    label("name", "IK algorithm"), label("task", "task"),
    metric("pos_max_mm_during", "max ‖e‖ mm (path)", "{:.2e}"),
    metric("pos_rms_mm_during", "RMS mm (path)", "{:.2e}"),
    metric("ori_max_mrad_during", "max φ mrad (path)", "{:.2e}"),
    metric("pos_max_mm_after", "max mm (after)", "{:.2e}"),
    metric("pos_final_mm", "final mm", "{:.1e}"),
)

#: Under a table with a starred row.
FOOTNOTE = ("`*` ended early (see `end`): these metrics cover only the simulated time shown (for n > 1: a mean over "
            "runs of which some ended early), not the whole episode; they are not comparable with full runs.")


def ended_early(row: dict) -> bool:
    """Whether a run of the row ended early (a termination, not the end of its episode)."""
    return bool(row.get("ended_runs", 0)) or bool(row.get("termination"))


def end_cell(row: dict) -> str:
    """``ok``; the reason and the simulated time at which a run ended early [s]; over several runs how many did."""
    runs = int(row.get("runs", 1))
    if runs > 1:
        count = int(row.get("ended_runs", 0))
        reasons = ", ".join(row.get("terminations", {}))
        return f"{count}/{runs} ended early ({reasons})" if count else "ok"
    reason = str(row.get("termination", ""))
    return f"{reason} at {row['duration_s']:.2f} s" if reason else "ok"


def duration_cell(row: dict) -> str:
    """Simulated time / the episode's full length [s] (the means, over several runs)."""
    done, full = (_fmt("{:.2f}", row.get(k, math.nan)) for k in ("duration_s", "planned_duration_s"))
    return f"{done} / {full}"


def spread_cell(row: dict) -> str:
    """The RMS error's median [min–max] over the runs [mm] (a single run: its value)."""
    if "pos_rms_mm_median" not in row:
        return _fmt("{:.4f}", row.get("pos_rms_mm", math.nan))
    return (f"{_fmt('{:.4f}', row['pos_rms_mm_median'])} "
            f"[{_fmt('{:.4f}', row['pos_rms_mm_min'])}–{_fmt('{:.4f}', row['pos_rms_mm_max'])}]")


def condition_columns(rows: Sequence[dict]) -> list[Column]:
    """A column per env kwarg that tells the rows' conditions apart (``payload kg`` for a sweep), none if one."""
    keys = list(dict.fromkeys(k for r in rows for k in r.get("condition", {})))

    def column(key: str) -> Column:
        header, fmt = CONDITION_COLUMNS.get(key, (key, "{}"))
        return Column(header, lambda row: _fmt(fmt, row.get("condition", {}).get(key, math.nan)), metric=False)

    return [column(k) for k in keys]


def controller_columns(rows: Sequence[dict]) -> list[Column]:
    """The columns of a scenario's aggregated rows (see the module's docstring)."""
    several = any(int(r.get("runs", 1)) > 1 for r in rows)
    cols = [label("name", "controller"), *condition_columns(rows)]
    cols += [label("runs", "n")] if several else []
    cols += [Column("end", end_cell, metric=False), Column("sim s", duration_cell, metric=False)]
    cols += [CONTROLLER_METRICS[0]]
    cols += [Column("RMS median [min–max]", spread_cell)] if several else []
    return cols + list(CONTROLLER_METRICS[1:])


def table(rows: Sequence[dict], columns: Sequence[Column], markdown: bool = True) -> str:
    """The rows as a markdown table (report.md) or as text for a terminal, laid out by rich (:func:`text_table`);
    the metric cells of a row that ended early starred."""
    head = [c.header for c in columns]
    body = [[c.cell(r) + ("*" if c.metric and ended_early(r) else "") for c in columns] for r in rows]
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(b) + " |" for b in body]
        return "\n".join(lines)
    return text_table(head, body)


def text_table(head: Sequence[str], body: Sequence[Sequence[str]]) -> str:
    """A table as plain text by rich: the header, a rule under it, a line per row; every cell whole (no wrapping, no
    markup: a cell's ``[`` is text) and no colour, so the text is the same on a terminal and in a pipe."""
    import io

    from rich import box
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    grid = Table(box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False, header_style="")
    for h in head:
        grid.add_column(Text(h), no_wrap=True)
    for b in body:
        grid.add_row(*(Text(v) for v in b))
    out = io.StringIO()
    Console(file=out, width=100_000, color_system=None, force_terminal=False, legacy_windows=False).print(grid)
    return "\n".join(line.rstrip() for line in out.getvalue().splitlines())


def scenario_table(rows: list[dict], markdown: bool = True) -> str:
    """A scenario's table of its per-run metric rows: one row per controller and condition, and the footnote if a
    row is starred."""
    shown = mean_over_seeds(rows)
    text = table(shown, controller_columns(shown), markdown)
    return text + ("\n\n" + FOOTNOTE if any(ended_early(r) for r in shown) else "")
