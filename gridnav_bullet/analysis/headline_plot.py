"""The headline figure of a sweep: reached, arrived and contacts against the localization regime or error."""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from pathlib import Path

from ..errors import BadInput
from .sweep_stats import summarize

# ----------------------------------------------------------------------------------------------------------
# The headline plot
# ----------------------------------------------------------------------------------------------------------


def plot_headline(
    results_csv: str | Path, out_png: str | Path, *, x: str | None = None, line: str = "stack"
) -> Path:
    """Three panels against ``x``, one line per value of ``line`` (default the stack): the rate of runs
    that reached the goal and the rate that arrived (each with its Wilson 95 % interval), and the mean
    contacts. ``x`` defaults to the column ``regime`` when the file has one (categories in the file's
    order), else the noisy localizer's error level ``localizer.level`` (m, numeric). Returns out_png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(results_csv)
    rows = _read_results(path)
    x = x if x is not None else ("regime" if "regime" in rows[0] else "localizer.level")
    for col in (x, line, "outcome", "contacts"):
        if col not in rows[0]:
            raise BadInput(str(path), col, f"no such column; columns: {', '.join(rows[0])}")
    positions, ticks = _x_positions(rows, x)
    fig, (ax_r, ax_a, ax_c) = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    labels = list(dict.fromkeys(r[line] for r in rows))
    for i, label in enumerate(labels):
        groups = summarize(sorted((r for r in rows if r[line] == label), key=lambda r: positions[r[x]]), [x])
        # lines side by side by a little, so equal intervals do not hide each other
        shift = (i - (len(labels) - 1) / 2) * (0.08 if ticks else 0.0)
        xs = [positions[g.key[0]] + shift for g in groups]
        for ax, rate, lo, hi in (
            (ax_r, [g.rate for g in groups], [g.ci_low for g in groups], [g.ci_high for g in groups]),
            (
                ax_a,
                [g.arrived_rate for g in groups],
                [g.arrived_ci_low for g in groups],
                [g.arrived_ci_high for g in groups],
            ),
        ):
            err = [
                [100 * max(0.0, r - low) for r, low in zip(rate, lo, strict=True)],
                [100 * max(0.0, high - r) for r, high in zip(rate, hi, strict=True)],
            ]
            ax.errorbar(xs, [100 * r for r in rate], yerr=err, marker="o", capsize=3, label=f"{line} {label}")
        ax_c.plot(xs, [g.mean_contacts for g in groups], marker="o", label=f"{line} {label}")
    xlabel = x if ticks else f"{x} (m)"
    ax_r.set(xlabel=xlabel, ylabel="runs (%)", ylim=(-5, 105), title="reached (truth within tolerance)")
    ax_a.set(xlabel=xlabel, ylabel="runs (%)", ylim=(-5, 105), title="arrived (stopped at the believed goal)")
    ax_c.set(xlabel=xlabel, ylabel="contact steps per run", title="contacts (mean)")
    top = max(1.0, ax_c.get_ylim()[1])
    ax_c.set_ylim(-0.05 * top, top)  # zero stays visible, and no negative scale when no run had a contact
    for ax in (ax_r, ax_a, ax_c):
        if ticks:
            ax.set_xticks(range(len(ticks)), ticks, rotation=30, ha="right")
        ax.grid(alpha=0.3)
        ax.legend()
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def _read_results(path: Path) -> list[dict[str, str]]:
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except FileNotFoundError:
        raise BadInput(str(path), None, "results file does not exist") from None
    if not rows:
        raise BadInput(str(path), None, "has no runs")
    return rows


def _x_positions(rows: Sequence[Mapping[str, str]], x: str) -> tuple[dict[str, float], list[str]]:
    """Each value of column x -> its plot position, and the tick labels: numbers are their own position
    (no labels); any other text makes the column categorical, in the file's order."""
    values = list(dict.fromkeys(r[x] for r in rows))
    try:
        return {v: float(v) for v in values}, []
    except ValueError:
        return {v: float(i) for i, v in enumerate(values)}, values
