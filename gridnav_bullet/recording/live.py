"""Watch a run live in Foxglove: a Foxglove WebSocket server (foxglove-sdk) fed by the run's recorder.

:class:`LiveServer` is a :class:`~gridnav_bullet.recording.writer.MessageSink`: the recorder hands it every
topic's channel (the log's topic table, the same schema names and texts) and every message (the very bytes
the log gets, log time = simulated ns), and the server sends them to the subscribed clients. The log times
are simulated time, and the server broadcasts that clock too (Foxglove's "time" capability), so the app's
clock is the simulation's. While no client subscribes to anything, nothing is handed to the SDK.

Pacing is done here, not in the navigation loop: :class:`Pacer` sleeps before a message until the wall clock
has caught up with the message's simulated time divided by the rate (1.0 = real time; inf = as fast as the
simulation goes). A simulation slower than the rate is not slowed further. :class:`PacedSink` paces without
a server (``gridnav run --gui --rate 1``).

Late joiners: the maps, the plan and the tunnel are sent once or rarely, so the last message of each of
those topics (:func:`latched_topics`) is sent again (with its own log time) when a client subscribes to
that topic, before the next message goes out. Clients already subscribed then get it twice.

:func:`stream_log` sends a recorded log the same way (``gridnav play LOG --live``), read sequentially, so a
truncated log streams up to its last complete chunk.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from types import ModuleType
from typing import IO, Any

from ..errors import BadInput

#: where the server listens unless --live says otherwise (Foxglove's default connection string)
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
DEFAULT_ADDRESS = f"{DEFAULT_HOST}:{DEFAULT_PORT}"
#: --rate with --live when none is given: real time
LIVE_RATE = 1.0
#: how to get the optional dependency
EXTRA_HINT = 'pip install "gridnav_bullet[live]"'
#: topics whose last message a newly subscribing client gets at once (sent once or on (re)plans only),
#: besides the maps (the topic table's foxglove.Grid topics)
LATCHED_TOPICS: frozenset[str] = frozenset(("/plan", "/plan/nodes", "/tunnel"))
#: wall s the server stays up after the last message while a client is subscribed (the SDK's queue drains)
DRAIN_TIME = 1.0
#: wall s between two checks for Ctrl-C while --wait-client waits
WAIT_POLL = 0.1
#: wall s --wait-client still waits after the first subscription: a client subscribes to its topics one
#: after the other, and the start should not go out before the rest are in
WAIT_GRACE = 0.25
#: the server's name in Foxglove's connection info
SERVER_NAME = "gridnav"


@dataclass(frozen=True)
class Address:
    """Where the server listens: host name or IP, TCP port (0 = any free port)."""

    host: str
    port: int

    def url(self, port: int | None = None) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port if port is None else port}"


def parse_address(text: str, option: str = "--live") -> Address:
    """``[HOST:]PORT`` -> Address ("8765", ":8765", "0.0.0.0:8765", "[::1]:8765"). BadInput names the option."""
    host, sep, port_text = text.strip().rpartition(":")
    host = host.strip("[]") if sep else ""
    try:
        port = int(port_text)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        raise BadInput(option, None, f"expected [HOST:]PORT with a port 0..65535, got {text!r}")
    return Address(host or DEFAULT_HOST, port)


def check_rate(rate: float, option: str = "--rate") -> float:
    """A pacing rate: a number > 0 (inf = as fast as it goes). BadInput otherwise."""
    if math.isnan(rate) or rate <= 0:
        raise BadInput(
            option, None, f"must be a number > 0 (1 = real time, inf = as fast as it goes), got {rate}"
        )
    return float(rate)


@cache
def latched_topics() -> frozenset[str]:
    """LATCHED_TOPICS and the maps (importing the topic table imports the recording package: not at start-up,
    so ``gridnav --help`` stays quick)."""
    from .topics import GRID_TOPICS

    return LATCHED_TOPICS | frozenset(GRID_TOPICS)


def load_foxglove() -> ModuleType:
    """The foxglove-sdk module, or one BadInput line naming the extra that provides it."""
    try:
        from foxglove.websocket import Capability  # noqa: F401 (the server part of the SDK)

        import foxglove
    except ImportError:
        raise BadInput(
            "--live", None, f"needs the optional extra [live] (foxglove-sdk): {EXTRA_HINT}"
        ) from None
    if not hasattr(foxglove, "start_server"):  # PyPI's unrelated "foxglove" package has the same module name
        raise BadInput("--live", None, f"the installed 'foxglove' module is not foxglove-sdk: {EXTRA_HINT}")
    return foxglove


# ----------------------------------------------------------------------------------------------------------
# Pacing
# ----------------------------------------------------------------------------------------------------------


class Pacer:
    """Holds a stream of log times to ``rate`` x real time: :meth:`wait` returns once the wall clock is at
    least (log time - first log time) / rate past the first call. Log times in ns; a rate of inf never waits."""

    def __init__(
        self,
        rate: float,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.rate = check_rate(rate)
        self._clock, self._sleep = clock, sleep
        self._origin: tuple[float, int] | None = None  # (wall s, log time ns) of the first call

    def wait(self, log_time_ns: int) -> None:
        if self._origin is None:
            self._origin = (self._clock(), log_time_ns)
            return
        if math.isinf(self.rate):
            return
        wall0, ns0 = self._origin
        lag = wall0 + (log_time_ns - ns0) * 1e-9 / self.rate - self._clock()
        if lag > 0:
            self._sleep(lag)


class PacedSink:
    """A MessageSink that only paces (no server): a run at ``rate`` x real time, e.g. with --gui."""

    def __init__(self, rate: float) -> None:
        self.pacer = Pacer(rate)
        self._last_ns = -1

    def add_channel(
        self, topic: str, message_encoding: str, schema_name: str, schema_encoding: str, schema: bytes
    ) -> None:
        pass

    def publish(self, topic: str, log_time_ns: int, payload: bytes) -> None:
        if log_time_ns > self._last_ns:
            self._last_ns = log_time_ns
            self.pacer.wait(log_time_ns)


# ----------------------------------------------------------------------------------------------------------
# The server
# ----------------------------------------------------------------------------------------------------------


class _Listener:
    """The SDK's server callbacks (called on the SDK's thread): count subscriptions, queue latched resends."""

    def __init__(self) -> None:
        self.subscribed = threading.Event()
        self.resend: deque[str] = deque()
        self._lock = threading.Lock()
        self.active = 0  # subscriptions now
        self.latched = latched_topics()

    def on_subscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            self.active += 1
        if channel.topic in self.latched:
            self.resend.append(channel.topic)
        self.subscribed.set()

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            self.active = max(0, self.active - 1)


class LiveServer:
    """A Foxglove WebSocket server as a MessageSink, paced to ``rate`` x real time.

    ``wait_client``: the first message waits (with a line on ``stderr``) until a client subscribes to a
    topic, and the pacing clock starts then. Use it as a context manager: the server starts on entry (one
    line on ``stderr`` with its URL) and stops on exit, after DRAIN_TIME if a client is still subscribed.
    A port that cannot be bound is BadInput naming --live.
    """

    def __init__(
        self,
        address: Address,
        rate: float = LIVE_RATE,
        *,
        wait_client: bool = False,
        stderr: IO[str] | None = None,
    ) -> None:
        self.address = address
        self.pacer = Pacer(rate)
        self.wait_client = wait_client
        self._stderr = stderr if stderr is not None else sys.stderr
        self._fox = load_foxglove()
        self._context: Any = None
        self._server: Any = None
        self._listener = _Listener()
        self._channels: dict[str, Any] = {}
        self._latest: dict[str, tuple[int, bytes]] = {}
        self._latched = latched_topics()
        self._started = False  # the first message went out
        self._clock_ns = -1  # the last simulated time broadcast
        self.sent = 0  # messages handed to the SDK

    # --- life cycle ----------------------------------------------------------------------------------------
    def start(self) -> LiveServer:
        from foxglove.websocket import Capability

        self._context = self._fox.Context()
        try:
            self._server = self._fox.start_server(
                name=SERVER_NAME,
                host=self.address.host,
                port=self.address.port,
                capabilities=[Capability.Time],
                server_listener=self._listener,
                context=self._context,
            )
        except RuntimeError as exc:
            raise BadInput("--live", None, f"cannot listen on {self.address.url()}: {exc}") from None
        rate = "as fast as it goes" if math.isinf(self.pacer.rate) else f"{self.pacer.rate:g}x real time"
        self._say(f"live on {self.url} ({rate}); in Foxglove: Open connection > Foxglove WebSocket")
        return self

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self._server is None:
            return
        if self._listener.active > 0:
            time.sleep(DRAIN_TIME)
        server, self._server = self._server, None
        server.stop()

    def __enter__(self) -> LiveServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def port(self) -> int:
        """The port listened on (the chosen one when the address said 0)."""
        return int(self._server.port) if self._server is not None else self.address.port

    @property
    def url(self) -> str:
        return self.address.url(self.port)

    def _say(self, text: str) -> None:
        self._stderr.write(f"gridnav: {text}\n")
        self._stderr.flush()

    # --- MessageSink -----------------------------------------------------------------------------------------
    def add_channel(
        self, topic: str, message_encoding: str, schema_name: str, schema_encoding: str, schema: bytes
    ) -> None:
        if topic in self._channels:
            return
        channel = self._fox.Channel(
            topic,
            schema=self._fox.Schema(name=schema_name, encoding=schema_encoding, data=schema),
            message_encoding=message_encoding,
            context=self._context,
        )
        self._channels[topic] = channel.base  # the SDK's channel itself: log(bytes, log_time) in one call

    def publish(self, topic: str, log_time_ns: int, payload: bytes) -> None:
        if not self._started:
            self._begin()
        if log_time_ns > self._clock_ns:
            self._tick(log_time_ns)
        if topic in self._latched:
            self._latest[topic] = (log_time_ns, payload)
        if self._listener.active:  # with nobody subscribed, nothing goes to the SDK at all
            self._channels[topic].log(payload, log_time_ns)
            self.sent += 1

    # --- steps -----------------------------------------------------------------------------------------------
    def _begin(self) -> None:
        """The first message: wait for a client if asked (Ctrl-C still works)."""
        self._started = True
        if self.wait_client and not self._listener.subscribed.is_set():
            self._say(f"waiting for a Foxglove client to subscribe on {self.url} (Ctrl-C to stop)")
            while not self._listener.subscribed.wait(WAIT_POLL):
                pass
            time.sleep(WAIT_GRACE)
            self._say("client subscribed; starting")

    def _tick(self, log_time_ns: int) -> None:
        """A new simulated instant: pace, tell the clients the time, send what late subscribers missed."""
        self.pacer.wait(log_time_ns)
        self._clock_ns = log_time_ns
        if self._listener.active:
            self._server.broadcast_time(log_time_ns)
        if self._listener.resend:
            self._send_latched()

    def _send_latched(self) -> None:
        """The last message of each latched topic a client subscribed to since the last message."""
        topics = set()
        while self._listener.resend:
            topics.add(self._listener.resend.popleft())
        for topic in sorted(topics):
            if topic in self._latest:
                ns, payload = self._latest[topic]
                self._channels[topic].log(payload, ns)
                self.sent += 1


# ----------------------------------------------------------------------------------------------------------
# The command line (gridnav run, gridnav play)
# ----------------------------------------------------------------------------------------------------------


def add_arguments(parser: argparse.ArgumentParser, sends: str, *, rate_without_live: bool) -> None:
    """--live [HOST:]PORT, --rate R, --wait-client. ``sends``: what --live does, for its help text;
    ``rate_without_live``: whether --rate also paces without --live (gridnav run) or needs it (gridnav play)."""
    parser.add_argument(
        "--live",
        nargs="?",
        const=DEFAULT_ADDRESS,
        default=None,
        metavar="[HOST:]PORT",
        help=f"{sends} on a Foxglove WebSocket server on HOST:PORT (default {DEFAULT_ADDRESS}); needs the "
        "extra [live]",
    )
    rates = "1 = real time, inf = as fast as it goes"
    parser.add_argument(
        "--rate",
        type=float,
        default=None,
        metavar="R",
        help=f"pace to R x real time ({rates}; default {LIVE_RATE:g} with --live, else as fast as it goes)"
        if rate_without_live
        else f"with --live: pace to R x real time ({rates}; default {LIVE_RATE:g})",
    )
    parser.add_argument(
        "--wait-client",
        action="store_true",
        help="with --live: hold the start until a Foxglove client subscribes to a topic",
    )


@contextmanager
def sink_from_args(args: argparse.Namespace) -> Iterator[LiveServer | PacedSink | None]:
    """The sink that --live, --rate and --wait-client ask for, started, and stopped on exit: a LiveServer
    (--live), a PacedSink (--rate without --live) or None (neither). Bad values are BadInput."""
    if args.live is None:
        if args.wait_client:
            raise BadInput("--wait-client", None, "needs --live")
        yield None if args.rate is None or math.isinf(check_rate(args.rate)) else PacedSink(args.rate)
        return
    address = parse_address(args.live)
    rate = LIVE_RATE if args.rate is None else check_rate(args.rate)
    with LiveServer(address, rate, wait_client=args.wait_client) as server:
        yield server


# ----------------------------------------------------------------------------------------------------------
# A recorded log
# ----------------------------------------------------------------------------------------------------------


def log_records(path: Path) -> Iterator[tuple[str, Any]]:
    """("channel", (topic, message_encoding, schema_name, schema_encoding, schema bytes)) and
    ("message", (topic, log_time ns, payload)) of an MCAP file, in file order, read sequentially (as
    :func:`gridnav_bullet.recording.read` does): a truncated file yields up to its last complete chunk."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    from .reader import _READ_ERRORS, _RECORD_SIZE_LIMIT

    schemas: dict[int, Schema] = {}
    topics: dict[int, str] = {}
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, validate_crcs=True, record_size_limit=_RECORD_SIZE_LIMIT).records:
                if isinstance(record, Message):
                    if record.channel_id in topics:
                        yield "message", (topics[record.channel_id], record.log_time, bytes(record.data))
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel) and record.id not in topics:  # the summary repeats them
                    topics[record.id] = record.topic
                    schema = schemas.get(record.schema_id)
                    name, encoding, data = (
                        (schema.name, schema.encoding, schema.data) if schema else ("", "", b"")
                    )
                    yield "channel", (record.topic, record.message_encoding, name, encoding, bytes(data))
        except _READ_ERRORS:
            return  # the cut of a truncated file: everything before it was streamed


def stream_log(path: Path, sink: Any) -> int:
    """Send a recorded log's channels and messages to a MessageSink (paced by the sink). Returns the
    number of messages sent."""
    count = 0
    for kind, item in log_records(path):
        if kind == "channel":
            sink.add_channel(*item)
        else:
            sink.publish(*item)
            count += 1
    return count
