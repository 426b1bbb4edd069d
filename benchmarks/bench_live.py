"""Live benchmark: what ``--live`` costs a run when no client is connected, and how well ``--rate 1`` holds the
simulated clock to the wall clock.

Run: python benchmarks/bench_live.py [--scene scene1] [--repeats 3] [--drift-scene scene1]
Needs the extra [live] (foxglove-sdk) and websockets (the test extra) for the client of the drift part.

1. Overhead: the same run (scene, seed 0) with and without a LiveServer (rate inf, no client), interleaved,
   in this process; medians of wall and CPU time (CPU counts the server's threads too) and their ratios, for
   a run that writes its log (``gridnav run`` vs ``gridnav run --live``) and for one that does not
   (``--no-log`` vs ``--no-log --live``: the live run then builds every message, the plain one none); and
   the time spent inside the server during one run with a log, as a share of the run.
2. Drift: one run at rate 1 with a client subscribed to every topic; at each message the wall time since the
   first message against the message's simulated time since the first; prints the relative drift at the end
   of the run and the largest lag seen.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import threading
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from gridnav_bullet.recording.live import Address, LiveServer  # noqa: E402
from gridnav_bullet.run.runner import run  # noqa: E402
from gridnav_bullet.scene import load_scene  # noqa: E402

LOOPBACK_ANY_PORT = Address("127.0.0.1", 0)


def timed_run(scene: Any, log: Path | None, live: bool) -> tuple[float, float]:
    """(wall s, CPU s) of one run; the server is started and stopped outside the timing."""
    server = LiveServer(LOOPBACK_ANY_PORT, float("inf"), stderr=_Quiet()).start() if live else None
    try:
        w0, c0 = time.perf_counter(), time.process_time()
        run(scene, seed=0, log_path=log, record=log is not None, overwrite=True, sink=server)
        return time.perf_counter() - w0, time.process_time() - c0
    finally:
        if server is not None:
            server.close()


class _Quiet:
    def write(self, text: str) -> int:
        return len(text)

    def flush(self) -> None:
        pass


def overhead(scene_name: str, repeats: int, tmp: Path) -> None:
    scene = load_scene(scene_name)
    print(f"## --live with no client: {scene_name}, seed 0, {repeats} interleaved repeats (medians)\n")
    print("| run | plain wall s | --live wall s | ratio | plain CPU s | --live CPU s | ratio |")
    print("|---|---|---|---|---|---|---|")
    for label, log in (("with log", tmp / "bench_live.mcap"), ("--no-log", None)):
        plain: list[tuple[float, float]] = []
        with_live: list[tuple[float, float]] = []
        for _ in range(repeats):
            plain.append(timed_run(scene, log, live=False))
            with_live.append(timed_run(scene, log, live=True))
        pw, lw = (statistics.median(x[0] for x in r) for r in (plain, with_live))
        pc, lc = (statistics.median(x[1] for x in r) for r in (plain, with_live))
        print(f"| {label} | {pw:.2f} | {lw:.2f} | {lw / pw:.3f} | {pc:.2f} | {lc:.2f} | {lc / pc:.3f} |")


class NullSink:
    """A MessageSink that does nothing: what timing a call costs by itself."""

    def add_channel(self, *args: Any) -> None:
        pass

    def publish(self, topic: str, log_time_ns: int, payload: bytes) -> None:
        pass


class TimedSink:
    """A MessageSink around another that adds up the CPU time of this thread spent inside it."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.seconds = 0.0
        self.calls = 0

    def add_channel(self, *args: Any) -> None:
        self.inner.add_channel(*args)

    def publish(self, topic: str, log_time_ns: int, payload: bytes) -> None:
        t0 = time.thread_time()
        self.inner.publish(topic, log_time_ns, payload)
        self.seconds += time.thread_time() - t0
        self.calls += 1


def timed_share(scene: Any, inner: Any, log: Path) -> tuple[TimedSink, float]:
    """(the timed sink, the run's CPU s of this thread) of one run with a log."""
    sink = TimedSink(inner)
    c0 = time.thread_time()
    run(scene, seed=0, log_path=log, overwrite=True, sink=sink)
    return sink, time.thread_time() - c0


def share(scene_name: str, tmp: Path) -> None:
    """The CPU time a run with a log spends inside the live server (no client), less what the same timing
    measures around a sink that does nothing, against the run's CPU time (all of the running thread): a
    direct measure of the overhead that the noise of a shared machine does not drown."""
    scene = load_scene(scene_name)
    null, _ = timed_share(scene, NullSink(), tmp / "share.mcap")
    with LiveServer(LOOPBACK_ANY_PORT, float("inf"), stderr=_Quiet()) as server:
        timed, cpu = timed_share(scene, server, tmp / "share.mcap")
    extra = timed.seconds - null.seconds
    print(
        f"\ninside the live server: {1e3 * timed.seconds:.1f} ms over {timed.calls} messages, "
        f"{1e3 * null.seconds:.1f} ms inside a sink that does nothing: {1e6 * extra / timed.calls:.2f} us "
        f"a message, {100 * extra / cpu:.2f} % of the run's {cpu:.2f} s of CPU"
    )


class DriftProbe:
    """A MessageSink around a LiveServer: (wall s, sim s) at each message, after the server's pacing."""

    def __init__(self, server: LiveServer) -> None:
        self.server = server
        self.samples: list[tuple[float, int]] = []

    def add_channel(self, *args: Any) -> None:
        self.server.add_channel(*args)

    def publish(self, topic: str, log_time_ns: int, payload: bytes) -> None:
        self.server.publish(topic, log_time_ns, payload)
        self.samples.append((time.perf_counter(), log_time_ns))


def subscribe_all(url: str, stop: threading.Event, received: list[int]) -> None:
    """A Foxglove client on its own thread: subscribe to every advertised channel and count messages."""
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    with connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
        subscribed: set[int] = set()
        while not stop.is_set():
            try:
                frame = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except ConnectionClosed:
                return
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg["op"] == "advertise":
                    new = [c["id"] for c in msg["channels"] if c["id"] not in subscribed]
                    subscribed.update(new)
                    subs = [{"id": cid, "channelId": cid} for cid in new]
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif frame[0] == 1:
                received[0] += 1


def drift(scene_name: str) -> None:
    scene = load_scene(scene_name)
    with LiveServer(LOOPBACK_ANY_PORT, 1.0, stderr=_Quiet()) as server:
        stop, received = threading.Event(), [0]
        client = threading.Thread(target=subscribe_all, args=(server.url, stop, received), daemon=True)
        client.start()
        probe = DriftProbe(server)
        result = run(scene, seed=0, record=False, sink=probe)
        stop.set()
    client.join(5)
    (w0, n0), (w1, n1) = probe.samples[0], probe.samples[-1]
    sim = (n1 - n0) / 1e9
    lags = [(w - w0) - (n - n0) / 1e9 for w, n in probe.samples]
    print(f"\n## --rate 1: {scene_name}, seed 0, a client subscribed to every topic\n")
    print(f"run: {result.line()}")
    print(
        f"simulated {sim:.2f} s in {w1 - w0:.2f} s of wall time: drift {100 * ((w1 - w0) / sim - 1):+.2f} %"
    )
    print(f"largest lag of a message behind its simulated time: {max(lags):.3f} s; client got {received[0]}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="scene1", help="scene of the overhead part")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--drift-scene", default="scene1", help="scene of the drift part (a run of about 40 s)")
    ap.add_argument("--skip-overhead", action="store_true")
    ap.add_argument("--skip-drift", action="store_true")
    args = ap.parse_args()
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        if not args.skip_overhead:
            overhead(args.scene, args.repeats, Path(tmp))
            share(args.scene, Path(tmp))
    if not args.skip_drift:
        drift(args.drift_scene)


if __name__ == "__main__":
    main()
