"""Figures of one run from its log, like the paper's Fig. 7 and 8 (matplotlib's object API, no pyplot state).

:func:`trajectory_figure`: the map (refined, else prior, else truth), the planned path(s) with their safe
circles, the true and estimated trajectories, new obstacles (events of kind "obstacle_spawned" with
``data["rect"] = [x_min, y_min, x_max, y_max]``) and the replanned paths. :func:`error_figure`: localization
error over time, position (m) and heading (rad), with the estimator's claimed 1-sigma and the replan times.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from ..grid import OccupancyGrid
from ..recording.reader import RunLog
from .summary import localization_errors

#: event kinds that carry a new obstacle's rectangle in data["rect"]
OBSTACLE_EVENT_KINDS = frozenset({"obstacle_spawned"})
#: the preferred background map, first found wins
MAP_PREFERENCE = ("/map/refined", "/map/prior", "/map/truth")
#: figure size (inches) and resolution (dots per inch)
FIGURE_SIZE = (9.0, 6.0)
DPI = 120
#: colours of the trajectories and plans
TRUE_COLOR = "black"
ESTIMATE_COLOR = "tab:orange"
PLAN_COLORS = ("tab:blue", "tab:green", "tab:purple", "tab:cyan", "tab:olive", "tab:brown")
CIRCLE_COLOR = "tab:red"
OBSTACLE_COLOR = "tab:red"


def background_map(log: RunLog) -> tuple[str, OccupancyGrid] | None:
    """(topic, grid) of the first logged map in MAP_PREFERENCE (its first message), or None."""
    for topic in MAP_PREFERENCE:
        if log.grids.get(topic):
            return topic, log.grids[topic][0][1]
    return None


def obstacle_rects(log: RunLog) -> list[tuple[float, tuple[float, float, float, float]]]:
    """(t, (x_min, y_min, x_max, y_max)) of every new obstacle the events report."""
    out = []
    for ev in log.events:
        rect = ev.data.get("rect") if ev.kind in OBSTACLE_EVENT_KINDS else None
        if isinstance(rect, list) and len(rect) == 4 and all(isinstance(v, (int, float)) for v in rect):
            out.append((ev.stamp, tuple(float(v) for v in rect)))
    return out  # type: ignore[return-value]


def draw_map(ax: Axes, grid: OccupancyGrid, label: str | None = None) -> None:
    """The occupancy probabilities, 0 white .. 1 black, in metres."""
    ax.imshow(
        grid.prob,
        origin="lower",
        extent=grid.extent,
        cmap="gray_r",
        vmin=0.0,
        vmax=1.0,
        interpolation="nearest",
        label=label,
    )


def draw_circles(ax: Axes, circles: np.ndarray, label: str | None) -> None:
    """Safe circles (K, 3) [x, y, r] as outlines in data units (one collection)."""
    if len(circles) == 0:
        return
    d = 2.0 * circles[:, 2]
    ax.add_collection(
        EllipseCollection(
            d,
            d,
            np.zeros(len(d)),
            units="xy",
            offsets=circles[:, :2],
            offset_transform=ax.transData,
            facecolors="none",
            edgecolors=CIRCLE_COLOR,
            linewidths=0.8,
            alpha=0.8,
        )
    )
    if label:  # collections have no legend handle: a proxy marker stands in
        ax.plot([], [], "o", mfc="none", mec=CIRCLE_COLOR, ms=8, ls="none", label=label)


def draw_plans(ax: Axes, log: RunLog) -> None:
    for k, (t, path) in enumerate(log.plans):
        xy = path.xy()
        label = "planned path" if k == 0 else f"replanned path, t = {t:.1f} s"
        ax.plot(
            xy[:, 0],
            xy[:, 1],
            color=PLAN_COLORS[k % len(PLAN_COLORS)],
            marker="o",
            ms=3,
            lw=1.4,
            ls="-" if k == 0 else "--",
            label=label,
        )
    shown = [c for _, c in log.tunnels if len(c)]
    if shown:
        draw_circles(ax, np.unique(np.concatenate(shown), axis=0), "safe circles (tunnel)")


def draw_trajectories(ax: Axes, log: RunLog) -> None:
    if len(log.pose_true):
        xy = log.pose_true.xyt
        ax.plot(xy[:, 0], xy[:, 1], color=TRUE_COLOR, lw=1.6, label="true trajectory")
        ax.plot(xy[0, 0], xy[0, 1], "o", color=TRUE_COLOR, ms=7, mfc="white", label="start")
    if len(log.pose_estimate):
        xy = log.pose_estimate.xyt
        ax.plot(xy[:, 0], xy[:, 1], color=ESTIMATE_COLOR, lw=1.0, ls=":", label="estimated trajectory")
    if log.plans:
        goal = log.plans[-1][1].nodes[-1]
        ax.plot(goal.x, goal.y, "*", color="gold", mec="black", ms=14, label="goal")


def draw_obstacles(ax: Axes, log: RunLog) -> None:
    for k, (t, (x0, y0, x1, y1)) in enumerate(obstacle_rects(log)):
        ax.add_patch(
            Rectangle(
                (x0, y0),
                x1 - x0,
                y1 - y0,
                facecolor=OBSTACLE_COLOR,
                alpha=0.35,
                hatch="//",
                edgecolor=OBSTACLE_COLOR,
                label="new obstacle" if k == 0 else None,
            )
        )
        ax.annotate(f"t = {t:.1f} s", (x1, y1), fontsize=8, color=OBSTACLE_COLOR)


def _title(log: RunLog) -> str:
    outcome = (log.outcome or {}).get("outcome", "unfinished")
    parts = [
        log.metadata.get("scene", log.path.stem),
        f"seed {log.metadata.get('seed', '?')}",
        log.metadata.get("stack", ""),
        str(outcome),
    ]
    return " | ".join(p for p in parts if p) + (" (truncated log)" if log.truncated else "")


def trajectory_figure(log: RunLog) -> Figure:
    """Fig. 7/8-like top view of one run."""
    fig = Figure(figsize=FIGURE_SIZE, dpi=DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    bg = background_map(log)
    if bg is not None:
        draw_map(ax, bg[1], bg[0])
    draw_plans(ax, log)
    draw_obstacles(ax, log)
    draw_trajectories(ax, log)
    ax.set_aspect("equal")
    if bg is not None:
        x0, x1, y0, y1 = bg[1].extent
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
    else:
        ax.autoscale_view()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(_title(log) + (f"\nmap: {bg[0]}" if bg else ""), fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, framealpha=0.9)
    fig.tight_layout()
    return fig


def error_figure(log: RunLog) -> Figure:
    """Localization error over time: position (m) and heading (rad)."""
    errors = localization_errors(log)
    fig = Figure(figsize=(FIGURE_SIZE[0], 5.0), dpi=DPI)
    FigureCanvasAgg(fig)
    ax_pos, ax_head = fig.subplots(2, 1, sharex=True)
    ax_pos.plot(errors.t, errors.position, color="tab:blue", lw=1.2, label="position error")
    cov = log.covariance
    if len(cov):
        ax_pos.plot(cov.t, cov.position_std, color="tab:gray", lw=0.9, ls="--", label="claimed 1-sigma")
        ax_head.plot(cov.t, cov.heading_std, color="tab:gray", lw=0.9, ls="--", label="claimed 1-sigma")
    ax_head.plot(errors.t, errors.heading, color="tab:red", lw=1.2, label="heading error")
    for k, (t, _) in enumerate(log.plans[1:]):
        for ax in (ax_pos, ax_head):
            ax.axvline(t, color="tab:green", lw=0.8, ls=":", label="replan" if k == 0 else None)
    ax_pos.set_ylabel("position error (m)")
    ax_head.set_ylabel("heading error (rad)")
    ax_head.set_xlabel("simulated time (s)")
    ax_pos.set_title(_title(log), fontsize=10)
    for ax in (ax_pos, ax_head):
        ax.set_ylim(bottom=0.0)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    return fig


#: the figures of plot_run: (file name part, function)
RUN_FIGURES = (("trajectory", trajectory_figure), ("localization_error", error_figure))


def run_figure_paths(log_path: Path, out_dir: Path) -> list[Path]:
    """The files plot_run writes for the log at log_path: <stem>.trajectory.png, <stem>.localization_error.png."""
    return [out_dir / f"{log_path.stem}.{name}.png" for name, _ in RUN_FIGURES]


def plot_run(log: RunLog, out_dir: Path) -> list[Path]:
    """Write trajectory.png and localization_error.png (prefixed by the log's stem) to out_dir."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for path, (_, make) in zip(run_figure_paths(log.path, out_dir), RUN_FIGURES, strict=True):
        make(log).savefig(path)
        written.append(path)
    return written
