"""A run in a real child process that the test can signal: scene1 (baseline stack) with a controller
wrapper that prints the simulated time of every control step, may raise at a chosen time and may wait at
a chosen step for the signal; and the checks of a log such a run finished as ``aborted``. Used by
tests/recording/test_log_integrity.py and tests/cli/test_first_use.py."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

from gridnav_bullet.recording import read

from . import REPO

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
    """Start the child in ``tmp_path`` (raise past ``raise_at`` s, wait at ``pause_at`` s); returns the
    process (stdout: one simulated time per line) and its log's path."""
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


def assert_aborted(log_path: Path, what: str, raised: str) -> None:
    """The log is finished (not truncated) with outcome ``aborted``, ``what`` in the reason, an
    ``aborted`` event whose traceback names ``raised``, and the messages before the abort."""
    log = read(log_path)
    assert not log.truncated and log.finished
    assert log.outcome["outcome"] == "aborted" and what in log.outcome["reason"]
    (ev,) = [e for e in log.events if e.kind == "aborted"]
    assert ev.data["traceback"].startswith("Traceback") and raised in ev.data["traceback"]
    assert len(log.pose_true) > 20  # the messages before the abort are all there
