"""The log stays whole when a run ends badly, in real processes: SIGKILL at a random moment leaves a
truncated log holding everything up to about one simulated second before the kill; Ctrl-C (SIGINT) and an
exception inside a component leave a finished, indexed log with outcome ``aborted`` and the traceback."""

from __future__ import annotations

import signal
from pathlib import Path

import numpy as np
import pytest
from helpers.child_run import assert_aborted, read_until, start_child

from gridnav_bullet.recording import read

FLUSH_PERIOD = 1.0  # s of simulated time between the writer's flushes (recording.writer default)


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


def test_sigint_finishes_the_log_with_outcome_aborted(tmp_path: Path) -> None:
    proc, log_path = start_child(tmp_path, pause_at=2.0)
    try:
        read_until(proc, 2.0)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode != 0 and "KeyboardInterrupt" in err
    assert_aborted(log_path, "interrupted", "KeyboardInterrupt")


def test_an_exception_in_a_component_finishes_the_log_with_its_traceback(tmp_path: Path) -> None:
    proc, log_path = start_child(tmp_path, raise_at=2.0)
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode != 0 and "injected failure" in err
    assert_aborted(log_path, "injected failure", "RuntimeError: injected failure")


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
