"""A top-down replay of one run: robot footprints (true and estimated), lidar points, particles, the active
plan and tunnel, new obstacles, written as an animated GIF (pillow) or an MP4 (ffmpeg).

Frames are taken every ``speed / fps`` simulated seconds; each frame shows the latest message of every
topic at or before the frame's time. A run that would need more than ``max_frames`` frames is sampled more
sparsely (frame skipping: the video keeps its frame rate and plays faster). Lidar points are drawn from the
ESTIMATED pose (as Foxglove does with laser under base_link), so a localization error shows as points off
the walls. Start and goal are marked.

Rendering blits: the map, axes, legend and markers are drawn once; each frame restores that background and
draws only the moving artists (``ReplayScene(log, blit=False)`` redraws everything, for MP4 through
matplotlib's writer and as the benchmark's baseline).
"""

from __future__ import annotations

import json
import shutil
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TextIO

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle
from PIL import Image

from ..errors import BadInput
from ..geometry import Pose2
from ..interfaces import RobotGeometry
from ..recording.reader import PoseSeries, RunLog
from .plots import (
    CIRCLE_COLOR,
    ESTIMATE_COLOR,
    OBSTACLE_COLOR,
    TRUE_COLOR,
    background_map,
    draw_map,
    obstacle_rects,
)

#: defaults of the CLI and the API
DEFAULT_FPS = 10.0
DEFAULT_SPEED = 1.0
#: at most this many frames (a longer run is sampled more sparsely and plays faster)
DEFAULT_MAX_FRAMES = 600
#: frame size (inches) and resolution (dots per inch): 810 x 450 px
FRAME_SIZE = (9.0, 5.0)
FRAME_DPI = 90
#: colours in a GIF frame (one shared palette, taken from the first frame)
GIF_COLORS = 128
#: width of the progress bar on stderr (characters)
PROGRESS_WIDTH = 30

ProgressFn = Callable[[int, int], None]


def frame_times(t0: float, t1: float, fps: float, speed: float, max_frames: int | None = None) -> np.ndarray:
    """(F,) simulated times of the frames: every speed / fps seconds from t0, and t1 as the last frame;
    with ``max_frames``, the step grows so that F <= max_frames (frame skipping)."""
    step = speed / fps
    if max_frames is not None and (t1 - t0) / step + 2 > max_frames:
        step = (t1 - t0) / max(max_frames - 2, 1)
    times = np.arange(t0, t1, step)
    return np.append(times, t1) if len(times) == 0 or times[-1] < t1 else times


def latest(stamps: np.ndarray, t: float) -> int:
    """Index of the last stamp <= t, or -1 when none."""
    return int(np.searchsorted(stamps, t, side="right")) - 1


def footprint(pose: np.ndarray, half_extent: tuple[float, float]) -> np.ndarray:
    """(4, 2) corners (m, map) of the base rectangle at pose [x, y, theta]."""
    hx, hy = half_extent
    corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return pose[:2] + corners @ np.array([[c, s], [-s, c]])


def robot_half_extent(log: RunLog) -> tuple[float, float]:
    """The robot's half extent from the log's metadata ("robot_half_extent", JSON), else the default."""
    try:
        hx, hy = json.loads(log.metadata["robot_half_extent"])
        return float(hx), float(hy)
    except (KeyError, ValueError, TypeError):
        return RobotGeometry().half_extent


def progress_bar(stream: TextIO) -> ProgressFn:
    """A callback that draws ``rendering [#####     ] 12/40`` on ``stream`` (a TTY line, rewritten)."""

    def show(done: int, total: int) -> None:
        filled = round(PROGRESS_WIDTH * done / max(total, 1))
        stream.write(f"\rrendering [{'#' * filled}{' ' * (PROGRESS_WIDTH - filled)}] {done}/{total}")
        if done >= total:
            stream.write("\n")
        stream.flush()

    return show


def _point(log: RunLog, key: str) -> tuple[float, float] | None:
    """(x, y) of the metadata entry "start" / "goal" (JSON lists), None when absent or unreadable."""
    try:
        values = json.loads(log.metadata[key])
        return float(values[0]), float(values[1])
    except (KeyError, ValueError, TypeError, IndexError):
        return None


class ReplayScene:
    """The figure and its artists; :meth:`show` moves them to a simulated time, :meth:`rgb` renders.

    blit: draw the static part (map, axes, legend, start and goal) once and only the moving artists per
    frame; False redraws the whole figure every frame."""

    def __init__(self, log: RunLog, *, blit: bool = True) -> None:
        self.log = log
        self.blit = blit
        self.background = None
        self.half_extent = robot_half_extent(log)
        self.fig = Figure(figsize=FRAME_SIZE, dpi=FRAME_DPI)
        self.canvas = FigureCanvasAgg(self.fig)
        ax = self.ax = self.fig.add_subplot()
        bg = background_map(log)
        if bg is not None:
            grid = bg[1]
            draw_map(ax, grid)
            ax.set_xlim(grid.extent[0], grid.extent[1])
            ax.set_ylim(grid.extent[2], grid.extent[3])
        else:
            xy = np.concatenate([log.pose_true.xyt[:, :2], log.pose_estimate.xyt[:, :2], np.zeros((1, 2))])
            ax.set_xlim(xy[:, 0].min() - 1, xy[:, 0].max() + 1)
            ax.set_ylim(xy[:, 1].min() - 1, xy[:, 1].max() + 1)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        self.plan_stamps = np.array([t for t, _ in log.plans])
        self.tunnel_stamps = np.array([t for t, _ in log.tunnels])
        self.particle_stamps = np.array([t for t, _ in log.particles])
        self.scan_stamps = np.array([s.stamp for s in log.scans])
        self.rects = []
        for t, (x0, y0, x1, y1) in obstacle_rects(log):
            patch = Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor=OBSTACLE_COLOR, alpha=0.4, visible=False)
            ax.add_patch(patch)
            self.rects.append((t, patch))
        (self.plan_line,) = ax.plot([], [], "-", color="tab:blue", lw=1.2, marker="o", ms=2.5, label="plan")
        (self.trail,) = ax.plot([], [], "-", color=TRUE_COLOR, lw=1.0, alpha=0.6, label="true trail")
        self.particles = ax.scatter([], [], s=3, color="tab:purple", alpha=0.5, label="particles")
        self.lidar = ax.scatter([], [], s=3, color="tab:green", label="lidar (from estimate)")
        self.true_body = ax.add_patch(
            Polygon(np.zeros((4, 2)), closed=True, fill=False, ec=TRUE_COLOR, lw=1.6, label="robot (true)")
        )
        self.est_body = ax.add_patch(
            Polygon(
                np.zeros((4, 2)),
                closed=True,
                fill=False,
                ec=ESTIMATE_COLOR,
                lw=1.4,
                ls="--",
                label="robot (estimate)",
            )
        )
        ax.plot([], [], "o", mfc="none", mec=CIRCLE_COLOR, ls="none", label="tunnel")
        start, goal = _point(log, "start"), _point(log, "goal")
        if start is not None:
            ax.plot(*start, "o", color=TRUE_COLOR, ms=7, mfc="white", ls="none", label="start")
        if goal is not None:
            ax.plot(*goal, "*", color="gold", mec="black", ms=14, ls="none", label="goal")
        self.tunnel: EllipseCollection | None = None
        self.tunnel_index = -2
        self.clock = ax.text(
            0.01,
            0.99,
            "",
            transform=ax.transAxes,
            va="top",
            fontsize=9,
            bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"},
        )
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, framealpha=0.85)
        ax.set_title(log.metadata.get("scene", log.path.stem), fontsize=10)
        self.fig.tight_layout()
        for artist in self._moving():
            artist.set_animated(blit)

    def _moving(self) -> list:
        """The artists that change between frames, in drawing order."""
        moving = [patch for _, patch in self.rects]
        if self.tunnel is not None:
            moving.append(self.tunnel)
        return [
            *moving,
            self.plan_line,
            self.trail,
            self.particles,
            self.lidar,
            self.true_body,
            self.est_body,
            self.clock,
        ]

    def _pose(self, series: PoseSeries, t: float) -> np.ndarray | None:
        i = latest(series.t, t)
        return series.xyt[i] if i >= 0 else None

    def _show_tunnel(self, t: float) -> None:
        i = latest(self.tunnel_stamps, t)
        if i == self.tunnel_index:
            return
        self.tunnel_index = i
        if self.tunnel is not None:
            self.tunnel.remove()
            self.tunnel = None
        circles = self.log.tunnels[i][1] if i >= 0 else np.zeros((0, 3))
        if len(circles):
            d = 2.0 * circles[:, 2]
            self.tunnel = EllipseCollection(
                d,
                d,
                np.zeros(len(d)),
                units="xy",
                offsets=circles[:, :2],
                offset_transform=self.ax.transData,
                facecolors="none",
                edgecolors=CIRCLE_COLOR,
                linewidths=0.8,
                animated=self.blit,
            )
            self.ax.add_collection(self.tunnel, autolim=False)

    def show(self, t: float) -> None:
        """Move every artist to simulated time t (s)."""
        log = self.log
        truth, est = self._pose(log.pose_true, t), self._pose(log.pose_estimate, t)
        for body, pose in ((self.true_body, truth), (self.est_body, est)):
            body.set_visible(pose is not None)
            if pose is not None:
                body.set_xy(footprint(pose, self.half_extent))
        n = latest(log.pose_true.t, t) + 1
        self.trail.set_data(log.pose_true.xyt[:n, 0], log.pose_true.xyt[:n, 1])
        i = latest(self.plan_stamps, t)
        xy = log.plans[i][1].xy() if i >= 0 else np.zeros((0, 2))
        self.plan_line.set_data(xy[:, 0], xy[:, 1])
        self._show_tunnel(t)
        i = latest(self.particle_stamps, t)
        self.particles.set_offsets(log.particles[i][1][:, :2] if i >= 0 else np.zeros((0, 2)))
        i = latest(self.scan_stamps, t)
        scan_pose = self._pose(log.pose_estimate, self.scan_stamps[i]) if i >= 0 else None
        points = log.scans[i].points_in_map(Pose2.from_array(scan_pose)) if scan_pose is not None else None
        self.lidar.set_offsets(points if points is not None else np.zeros((0, 2)))
        for t_rect, patch in self.rects:
            patch.set_visible(t >= t_rect)
        self.clock.set_text(f"t = {t:6.2f} s")

    def rgb(self) -> np.ndarray:
        """(H, W, 3) uint8 of the current frame."""
        if not self.blit:
            self.canvas.draw()
        else:
            if self.background is None:  # the static part, drawn once
                self.canvas.draw()
                self.background = self.canvas.copy_from_bbox(self.fig.bbox)
            self.canvas.restore_region(self.background)
            for artist in self._moving():
                if artist.get_visible():
                    self.ax.draw_artist(artist)
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()


def _write_gif(
    scene: ReplayScene, times: np.ndarray, out: Path, fps: float, progress: ProgressFn | None
) -> None:
    """Stream frames into palette images (one shared palette: no flicker, 1 byte per pixel in memory)."""
    frames: list[Image.Image] = []
    palette: Image.Image | None = None
    for k, t in enumerate(times):
        scene.show(float(t))
        image = Image.fromarray(scene.rgb())
        if palette is None:
            palette = image.quantize(colors=GIF_COLORS)
        frames.append(image.quantize(palette=palette, dither=Image.Dither.NONE))
        if progress:
            progress(k + 1, len(times))
    frames[0].save(out, save_all=True, append_images=frames[1:], duration=round(1000 / fps), loop=0)


def _write_mp4(
    scene: ReplayScene, times: np.ndarray, out: Path, fps: float, progress: ProgressFn | None
) -> None:
    from matplotlib.animation import FFMpegWriter

    writer = FFMpegWriter(fps=fps)
    with writer.saving(scene.fig, str(out), dpi=FRAME_DPI):
        for k, t in enumerate(times):
            scene.show(float(t))
            writer.grab_frame()
            if progress:
                progress(k + 1, len(times))


def animate_run(
    log: RunLog,
    out: Path,
    *,
    fps: float = DEFAULT_FPS,
    speed: float = DEFAULT_SPEED,
    max_frames: int | None = DEFAULT_MAX_FRAMES,
    progress: ProgressFn | None = None,
) -> int:
    """Render the replay to ``out`` (.gif, or .mp4 when ffmpeg is on PATH). Returns the number of frames.

    fps: frames per second of the output; speed: simulated seconds per second of video (2 = twice as fast);
    max_frames: at most this many frames (a longer run plays faster; None: no limit).
    """
    if not (np.isfinite(fps) and fps > 0):
        raise BadInput("--fps", None, f"must be a positive number, got {fps}")
    if not (np.isfinite(speed) and speed > 0):
        raise BadInput("--speed", None, f"must be a positive number, got {speed}")
    if max_frames is not None and max_frames < 2:
        raise BadInput("--max-frames", None, f"must be at least 2, got {max_frames}")
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise BadInput(str(out), None, "the output must end in .gif or .mp4")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise BadInput(str(out), None, "writing .mp4 needs ffmpeg on PATH; write a .gif instead")
    if len(log.pose_true) == 0:
        raise BadInput(str(log.path), None, "the log has no /pose/true messages: nothing to animate")
    times = frame_times(float(log.pose_true.t[0]), float(log.pose_true.t[-1]), fps, speed, max_frames)
    scene = ReplayScene(log, blit=suffix == ".gif")  # matplotlib's MP4 writer redraws the figure itself
    (_write_gif if suffix == ".gif" else _write_mp4)(scene, times, out, fps, progress)
    return len(times)


def default_progress() -> ProgressFn | None:
    """The progress bar on stderr when stderr is a terminal; None (no bar) for pipes and files."""
    return progress_bar(sys.stderr) if sys.stderr.isatty() else None
