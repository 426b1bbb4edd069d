"""The run log writer: one MCAP file per run, JSON messages with Foxglove's schemas (docs/logging.md).

:class:`RunRecorder` opens the file, registers every topic's schema and channel, writes each message the
encoders of :mod:`gridnav_bullet.recording.messages` make (simulated time is the log time) and closes the
file, with or without the outcome record.

Crash safety: the writer closes the current chunk and flushes the file once per ``flush_period`` simulated
seconds, so a killed process loses about that much; :func:`gridnav_bullet.recording.read` reads such a file
up to its last complete chunk.

Live viewing: a :class:`MessageSink` given to the recorder gets every channel and every message, the bytes
the file gets (docs/live.md); without one the write path and the file are what they were.
"""

from __future__ import annotations

import json
import math
import platform
from collections.abc import Mapping
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import IO, Any, Protocol

import numpy as np
from mcap.writer import CompressionType, IndexType, Writer

from .. import __version__
from ..geometry import Pose2
from ..grid import OccupancyGrid
from ..interfaces import Command, Estimate, Event, Odometry, Scan
from ..interfaces import Path as PlanPath
from . import topics as tp
from .messages import (
    cmd_vel_text,
    covariance_text,
    encode_ranges,
    encode_record,
    error_text,
    event_messages,
    grid_message,
    jsonable,
    metrics_text,
    odom_text,
    particles_text,
    plan_messages,
    pose_in_frame_text,
    scan_info_text,
    scan_text,
    subsample_indices,
    tf_text,
    to_nanoseconds,
    tunnel_message,
)

#: packages whose versions go into the metadata record
_VERSIONED_PACKAGES = ("numpy", "scipy", "pybullet", "mcap")


class RecorderClosed(RuntimeError):
    """A write after finish() or close_truncated()."""


class MessageSink(Protocol):
    """Where a :class:`RunRecorder` sends every message besides (or instead of) its file: a live viewer
    (:mod:`gridnav_bullet.recording.live`). It gets each topic's channel once, before any message, and then each
    message's log time (simulated ns) and the very bytes the log gets, in the order they are written."""

    def add_channel(
        self, topic: str, message_encoding: str, schema_name: str, schema_encoding: str, schema: bytes
    ) -> None: ...

    def publish(self, topic: str, log_time_ns: int, payload: bytes) -> None: ...


def package_versions() -> dict[str, str]:
    """Versions of Python, gridnav_bullet and the packages a run depends on (for the metadata record)."""
    versions = {"version.python": platform.python_version(), "version.gridnav_bullet": __version__}
    for name in _VERSIONED_PACKAGES:
        try:
            versions[f"version.{name}"] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            versions[f"version.{name}"] = "absent"
    return versions


# ----------------------------------------------------------------------------------------------------------
# The recorder
# ----------------------------------------------------------------------------------------------------------


class RunRecorder:
    """One MCAP file per run, JSON encoding, Foxglove schemas, chunks ZSTD, index CHUNK|MESSAGE.

    The constructor writes the header (profile "gridnav"), the metadata record "gridnav" (the runner's
    ``metadata`` plus package versions and the log format), the resolved scene as attachment "scene.yaml"
    and the schema and channel of every topic in :data:`~gridnav_bullet.recording.topics.TOPICS`. It refuses
    to overwrite an existing file unless ``overwrite=True`` (FileExistsError). Use it as a context manager or
    call :meth:`finish` (normal end) or :meth:`close_truncated` (fault) on every path.

    ``sink``: a :class:`MessageSink` that gets every channel and message too (the file is byte for byte the
    same with or without one). ``path=None`` writes no file: the messages go to the sink only.
    """

    def __init__(
        self,
        path: Path | None,
        *,
        metadata: Mapping[str, str],
        scene_text: str,
        flush_period: float = 1.0,
        overwrite: bool = False,
        compression: CompressionType = CompressionType.ZSTD,
        sink: MessageSink | None = None,
    ) -> None:
        if not (math.isfinite(flush_period) and flush_period > 0):
            raise ValueError(f"flush_period must be a positive number of seconds, got {flush_period!r}")
        if path is None and sink is None:
            raise ValueError("a recorder needs a file path, a sink or both")
        self.path = None if path is None else Path(path)
        self._sink = sink
        self._flush_period = float(flush_period)
        self._next_flush = self._flush_period
        self._channels: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self._closed = False
        self._file: IO[bytes] | None = None
        self._writer: Writer | None = None
        if self.path is not None:
            self._open(self.path, metadata, scene_text, overwrite, compression)
        else:
            self._sequence = dict.fromkeys((t.name for t in tp.TOPICS), 0)
        if sink is not None:
            self._register_sink_topics(sink)

    # --- setup -------------------------------------------------------------------------------------------
    def _open(
        self,
        path: Path,
        metadata: Mapping[str, str],
        scene_text: str,
        overwrite: bool,
        compression: CompressionType,
    ) -> None:
        """Open the file and write the header, the metadata, the scene and every topic's channel."""
        self._file = open(path, "wb" if overwrite else "xb")  # noqa: SIM115 (closed in finish)
        try:
            self._writer = Writer(
                self._file, compression=compression, index_types=IndexType.CHUNK | IndexType.MESSAGE
            )
            self._writer.start(profile=tp.PROFILE, library=f"gridnav_bullet {__version__}")
            self._writer.add_metadata(tp.RUN_METADATA, self._run_metadata(metadata))
            self._writer.add_attachment(
                create_time=0,
                log_time=0,
                name=tp.SCENE_ATTACHMENT,
                media_type="application/yaml",
                data=scene_text.encode("utf-8"),
            )
            self._register_topics()
            self._writer.flush()
        except BaseException:
            self._file.close()
            raise

    @staticmethod
    def _run_metadata(metadata: Mapping[str, str]) -> dict[str, str]:
        record = {str(k): (v if isinstance(v, str) else json.dumps(jsonable(v))) for k, v in metadata.items()}
        record.update(package_versions())
        record["log_format"] = tp.LOG_FORMAT
        return record

    def _register_topics(self) -> None:
        schema_ids: dict[str, int] = {}
        for topic in tp.TOPICS:
            if topic.schema not in schema_ids:
                schema_ids[topic.schema] = self._writer.register_schema(
                    topic.schema, tp.SCHEMA_ENCODING, tp.schema_bytes(topic.schema)
                )
            self._channels[topic.name] = self._writer.register_channel(
                topic.name, tp.MESSAGE_ENCODING, schema_ids[topic.schema]
            )
            self._sequence[topic.name] = 0

    @staticmethod
    def _register_sink_topics(sink: MessageSink) -> None:
        for topic in tp.TOPICS:
            sink.add_channel(
                topic.name,
                tp.MESSAGE_ENCODING,
                topic.schema,
                tp.SCHEMA_ENCODING,
                tp.schema_bytes(topic.schema),
            )

    # --- the one write path ------------------------------------------------------------------------------
    def _publish(self, topic: str, ns: int, message: dict[str, Any]) -> None:
        self._publish_text(topic, ns, json.dumps(message, allow_nan=False, separators=(",", ":")))

    def _publish_text(self, topic: str, ns: int, text: str) -> None:
        self._publish_texts(ns, ((topic, text),))

    def _publish_texts(self, ns: int, messages: tuple[tuple[str, str], ...]) -> None:
        """Several (topic, JSON text) messages of one instant (the per-step state: one call, not six)."""
        if self._closed:
            raise RecorderClosed(f"{self.path}: the log is closed; nothing more can be written")
        sink = self._sink
        if sink is not None:
            self._publish_to_sink(sink, ns, messages)
            return
        add, channels, sequence = self._writer.add_message, self._channels, self._sequence
        for topic, text in messages:
            seq = sequence[topic]
            sequence[topic] = seq + 1
            add(channels[topic], log_time=ns, data=text.encode("utf-8"), publish_time=ns, sequence=seq)

    def _publish_to_sink(self, sink: MessageSink, ns: int, messages: tuple[tuple[str, str], ...]) -> None:
        """The write path with a sink: the file (if any) first, then the sink, message by message."""
        writer, channels, sequence = self._writer, self._channels, self._sequence
        for topic, text in messages:
            seq = sequence[topic]
            sequence[topic] = seq + 1
            data = text.encode("utf-8")
            if writer is not None:
                writer.add_message(channels[topic], log_time=ns, data=data, publish_time=ns, sequence=seq)
            sink.publish(topic, ns, data)

    def _maybe_flush(self, t: float) -> None:
        """Close the chunk and flush the file once per flush_period simulated seconds."""
        if t >= self._next_flush:
            if self._writer is not None:
                self._writer.flush()
            # the next multiple of the period: flush times do not drift with the message times
            self._next_flush = (math.floor(t / self._flush_period) + 1) * self._flush_period

    # --- topics --------------------------------------------------------------------------------------------
    def transforms(self, t: float, estimate: Pose2, truth: Pose2, laser: Pose2) -> None:
        """/tf: map->base_link (estimate), map->base_link_true (truth), base_link->laser (laser in base_link)."""
        ns = to_nanoseconds(t)
        self._publish_text("/tf", ns, tf_text(ns, estimate, truth, laser))
        self._maybe_flush(t)

    def state(
        self,
        t: float,
        truth: Pose2,
        est: Estimate,
        odom: Odometry,
        laser: Pose2,
        err_xy: float,
        err_theta: float,
    ) -> None:
        """One control step's state at once: the messages of :meth:`transforms`, :meth:`pose_true`,
        :meth:`pose_estimate`, :meth:`odom` and :meth:`localization_error`, byte for byte, in that order."""
        ns = to_nanoseconds(t)
        self._publish_texts(
            ns,
            (
                ("/tf", tf_text(ns, est.pose, truth, laser)),
                ("/pose/true", pose_in_frame_text(ns, truth)),
                ("/pose/estimate", pose_in_frame_text(ns, est.pose)),
                (
                    "/pose/estimate/covariance",
                    covariance_text(ns, est.covariance, bool(est.lost), est.position_std, est.heading_std),
                ),
                ("/odom", odom_text(ns, odom)),
                ("/localization/error", error_text(ns, err_xy, err_theta, truth.theta)),
            ),
        )
        self._maybe_flush(t)

    def scan(self, t: float, scan: Scan) -> None:
        """/scan (foxglove.LaserScan, frame laser) and /scan/info (what replays the Scan bit for bit)."""
        ns = to_nanoseconds(t)
        if not (math.isfinite(scan.range_max) and math.isfinite(scan.range_min)):
            raise ValueError("scan range_min and range_max must be finite")
        angles = np.asarray(scan.angles, dtype=np.float64)
        ranges, intensities = encode_ranges(scan.ranges, scan.range_max)
        start, end = (float(angles[0]), float(angles[-1])) if len(angles) else (0.0, 0.0)
        equally_spaced = np.array_equal(np.linspace(start, end, len(angles)), angles)
        self._publish_text("/scan", ns, scan_text(ns, start, end, ranges, intensities))
        self._publish_text("/scan/info", ns, scan_info_text(ns, scan, None if equally_spaced else angles))
        self._maybe_flush(t)

    def _pose_in_frame(self, topic: str, ns: int, pose: Pose2) -> None:
        self._publish_text(topic, ns, pose_in_frame_text(ns, pose))

    def pose_true(self, t: float, pose: Pose2) -> None:
        """/pose/true: the ground-truth pose in map."""
        self._pose_in_frame("/pose/true", to_nanoseconds(t), pose)
        self._maybe_flush(t)

    def pose_estimate(self, t: float, est: Estimate) -> None:
        """/pose/estimate (PoseInFrame) and /pose/estimate/covariance (3x3 row-major, lost, stds)."""
        ns = to_nanoseconds(t)
        self._pose_in_frame("/pose/estimate", ns, est.pose)
        self._publish_text(
            "/pose/estimate/covariance",
            ns,
            covariance_text(ns, est.covariance, bool(est.lost), est.position_std, est.heading_std),
        )
        self._maybe_flush(t)

    def localization_error(
        self, t: float, err_xy: float, err_theta: float, true_heading: float | None = None
    ) -> None:
        """/localization/error: position error (m) and absolute heading error (rad) for Foxglove's plots,
        and the exact true heading (rad) when given (what an offline replay shows a TruthAware localizer)."""
        ns = to_nanoseconds(t)
        self._publish_text("/localization/error", ns, error_text(ns, err_xy, err_theta, true_heading))
        self._maybe_flush(t)

    def odom(self, t: float, odom: Odometry) -> None:
        """/odom: the wheel odometry the localizer was given (exact floats; foxglove.Odometry's quaternion
        would not give theta back bit for bit)."""
        ns = to_nanoseconds(t)
        self._publish_text("/odom", ns, odom_text(ns, odom))
        self._maybe_flush(t)

    def cmd_vel(self, t: float, cmd: Command, issued: bool) -> None:
        """/cmd_vel: the command held this control step (v m/s, omega rad/s); issued = new this step."""
        ns = to_nanoseconds(t)
        self._publish_text("/cmd_vel", ns, cmd_vel_text(ns, cmd, bool(issued)))
        self._maybe_flush(t)

    def grid(self, topic: str, t: float, grid: OccupancyGrid) -> None:
        """A map on one of GRID_TOPICS: probabilities quantized to 0..100 ({0, 1} grids round-trip exactly)."""
        if topic not in tp.GRID_TOPICS:
            raise ValueError(f"unknown grid topic {topic!r}; grid topics: {', '.join(tp.GRID_TOPICS)}")
        ns = to_nanoseconds(t)
        self._publish(topic, ns, grid_message(ns, grid))
        self._maybe_flush(t)

    def plan(self, t: float, path: PlanPath) -> None:
        """/plan (PosesInFrame of the nodes) and /plan/nodes (precision, speed per node; search figures)."""
        ns = to_nanoseconds(t)
        poses, nodes = plan_messages(ns, path)
        self._publish("/plan", ns, poses)
        self._publish("/plan/nodes", ns, nodes)
        self._maybe_flush(t)

    def tunnel(self, t: float, circles: np.ndarray) -> None:
        """/tunnel: the safe circles (K, 3) [x, y, r] (m) as flat cylinders in map; an empty array clears them."""
        ns = to_nanoseconds(t)
        self._publish("/tunnel", ns, tunnel_message(ns, circles))
        self._maybe_flush(t)

    def particles(self, t: float, poses: np.ndarray, weights: np.ndarray, max_count: int = 200) -> None:
        """/particles: (N, 3) poses in map with (N,) weights, subsampled deterministically to max_count."""
        ns = to_nanoseconds(t)
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        keep = subsample_indices(np.asarray(weights, dtype=float).reshape(-1), max_count)
        self._publish_text("/particles", ns, particles_text(ns, poses[keep]))
        self._maybe_flush(t)

    def metrics(self, t: float, clearance: float, contacts: int, speed: float) -> None:
        """/metrics: TRUE minimum clearance of the body (m), contact points this step, true speed (m/s)."""
        ns = to_nanoseconds(t)
        self._publish_text("/metrics", ns, metrics_text(ns, clearance, contacts, speed))
        self._maybe_flush(t)

    def event(self, ev: Event) -> None:
        """/events (foxglove.Log: name = kind) and /events/data (the event with its data as JSON text)."""
        ns = to_nanoseconds(ev.stamp)
        log, data = event_messages(ns, ev)
        self._publish("/events", ns, log)
        self._publish("/events/data", ns, data)
        self._maybe_flush(ev.stamp)

    # --- ending --------------------------------------------------------------------------------------------
    def finish(self, outcome: Mapping[str, Any]) -> None:
        """Write the metadata record "outcome" (outcome, reason, metrics; non-strings as JSON) as the last
        data record, then the summary and footer, and close the file. Idempotent."""
        if self._closed:
            return
        if self._writer is not None:
            self._writer.flush()
            self._writer.add_metadata(tp.OUTCOME_METADATA, encode_record(outcome))
        self._close()

    def close_truncated(self) -> None:
        """For faults: write what is buffered and close the file WITHOUT the outcome record (the reader then
        reports outcome None: the run did not finish). Idempotent; a no-op after finish."""
        if self._closed:
            return
        self._close()

    def _close(self) -> None:
        self._closed = True
        if self._writer is None or self._file is None:
            return
        try:
            self._writer.finish()
        finally:
            self._file.close()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> RunRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close_truncated()
