"""The log stays whole when a run ends badly, in real processes: SIGKILL at a random moment leaves a
truncated log holding everything up to about one simulated second before the kill; Ctrl-C (SIGINT) and an
exception inside a component leave a finished, indexed log with outcome ``aborted`` and the traceback."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from gridnav_bullet.recording import read

REPO = Path(__file__).resolve().parents[1]
FLUSH_PERIOD = 1.0  # s of simulated time between the writer's flushes (recording.writer default)

#: the child runs scene1 with a controller wrapper that prints the simulated time of every control step
#: (flushed), optionally raises once the clock passes RAISE_AT, and optionally waits (wall time, up to
#: 60 s) at the first step past PAUSE_AT, so that a signal sent after reading that step's line lands
#: while the run is still going: without the wait a fast machine finished the whole 20 s run before the
#: parent had read its way to the line (stdout is a pipe, the child never blocks on it)
CHILD = textwrap.dedent(
    """
    import sys
    import time
    from gridnav_bullet.run.runner import run
    from gridnav_bullet.scene import load_scene

    log_path, raise_at, pause_at = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
    scene = load_scene("scene1", {"stack": "baseline", "time_limit": 60.0})
    inner = scene.build("controller")

    class Progress:
        def follow(self, path, grid):
            inner.follow(path, grid)

        def step(self, estimate, scan, t):
            global pause_at
            print(f"{t:.3f}", flush=True)
            if t >= pause_at:
                pause_at = float("inf")
                time.sleep(60.0)  # the parent's signal arrives here
            if t >= raise_at:
                raise RuntimeError(f"injected failure at t = {t:.2f} s")
            return inner.step(estimate, scan, t)

    run(scene, log_path=log_path, components={"controller": Progress()}, overwrite=True)
    """
)


def start_child(
    tmp_path: Path, raise_at: float = float("inf"), pause_at: float = float("inf")
) -> tuple[subprocess.Popen[str], Path]:
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    log = tmp_path / "run.mcap"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, str(script), str(log), str(raise_at), str(pause_at)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
        env=env,
    )
    return proc, log


def read_until(proc: subprocess.Popen[str], sim_time: float) -> float:
    """Read the child's progress lines until its clock reaches ``sim_time`` (s); returns the last one."""
    assert proc.stdout is not None
    for line in proc.stdout:
        t = float(line)
        if t >= sim_time:
            return t
    raise AssertionError(
        f"the child ended before t = {sim_time} s: {proc.stderr.read() if proc.stderr else ''}"
    )


def last_stamp(log) -> float:
    return float(max(log.pose_true.t.max(), log.cmd.t.max(), log.metrics.t.max()))


def test_sigkill_leaves_a_truncated_log_up_to_about_a_second_before(tmp_path: Path) -> None:
    kill_at = float(np.random.default_rng(9).uniform(2.5, 5.5))
    proc, log_path = start_child(tmp_path, pause_at=kill_at)
    try:
        read_until(proc, kill_at)
        proc.send_signal(signal.SIGKILL)
        out, _ = proc.communicate(timeout=30)
    finally:
        proc.kill()
    reached = max([kill_at, *(float(x) for x in out.split())])  # the child may have run on a little
    log = read(log_path)
    assert log.truncated and not log.finished
    assert any("truncated" in w for w in log.warnings)
    last = last_stamp(log)
    assert reached - FLUSH_PERIOD - 0.1 <= last <= reached + 0.1
    # every control step up to the last stamp is there, in order, without gaps
    t = log.pose_true.t
    assert np.all(np.diff(t) > 0) and np.allclose(np.diff(t), 0.05, atol=1e-6)
    assert t[0] == 0.0


def _assert_aborted(log_path: Path, what: str, raised: str) -> None:
    log = read(log_path)
    assert not log.truncated and log.finished
    assert log.outcome["outcome"] == "aborted" and what in log.outcome["reason"]
    (ev,) = [e for e in log.events if e.kind == "aborted"]
    assert ev.data["traceback"].startswith("Traceback") and raised in ev.data["traceback"]
    assert len(log.pose_true) > 20  # the messages before the abort are all there


def test_sigint_finishes_the_log_with_outcome_aborted(tmp_path: Path) -> None:
    proc, log_path = start_child(tmp_path, pause_at=2.0)
    try:
        read_until(proc, 2.0)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode != 0 and "KeyboardInterrupt" in err
    _assert_aborted(log_path, "interrupted", "KeyboardInterrupt")


def test_an_exception_in_a_component_finishes_the_log_with_its_traceback(tmp_path: Path) -> None:
    proc, log_path = start_child(tmp_path, raise_at=2.0)
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode != 0 and "injected failure" in err
    _assert_aborted(log_path, "injected failure", "RuntimeError: injected failure")


@pytest.mark.parametrize("cut", [0.3, 0.7])
def test_a_log_cut_anywhere_still_reads(tmp_path: Path, cut: float) -> None:
    """A finished log cut at a fraction of its bytes (a disk-full or a copy interrupted) reads as truncated."""
    proc, log_path = start_child(tmp_path, raise_at=3.0)
    proc.communicate(timeout=60)
    data = log_path.read_bytes()
    cut_path = tmp_path / "cut.mcap"
    cut_path.write_bytes(data[: int(len(data) * cut)])
    log = read(cut_path)
    assert log.truncated
    if log.finished:  # the cut fell in the summary section, after the outcome record: that much is whole
        assert log.outcome["outcome"] == read(log_path).outcome["outcome"]
    assert 0.0 <= last_stamp(log) <= 3.0
