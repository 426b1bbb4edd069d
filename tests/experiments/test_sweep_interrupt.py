"""Ctrl-C (SIGINT to the process group, as a terminal sends it) or SIGTERM to a sweep with worker processes:
the workers stop without a traceback, the runs cut short have logs marked aborted, and the sweep says how to
resume; the resume command it prints finishes the sweep."""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gridnav_bullet.recording import read

REPO = Path(__file__).resolve().parents[2]
SEEDS = 6

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="process groups and SIGINT are POSIX")


def start_sweep(tmp_path: Path, *extra: str) -> tuple[subprocess.Popen[str], Path, Path]:
    spec = tmp_path / "tiny.yaml"
    spec.write_text(f"name: tiny\nscenes: [scene1]\nseeds: 0-{SEEDS - 1}\nset: {{time_limit: 45}}\n")
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "gridnav_bullet",
            "sweep",
            str(spec),
            "-o",
            str(out),
            "--workers",
            "2",
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(REPO), "MPLBACKEND": "Agg"},
        start_new_session=True,  # its own process group, like a shell job
    )
    return proc, spec, out


def wait_for_runs_in_flight(proc: subprocess.Popen[str], out: Path) -> list[str]:
    """The sweep's stderr lines up to its second finished run, then a wait until a run has had its log open
    for 0.3 s with no result yet. A run's progress line comes after its result is written, so such a run
    began when one of the first two ended: it is past writing its log's header and has seconds to go.
    (After the first line alone, the other first run may be ending just then, its log finished, its result
    not yet written; a run signalled as it opens its log leaves a file without a header.)"""
    assert proc.stderr is not None
    lines = []
    for line in proc.stderr:
        lines.append(line)
        if f"] 2/{SEEDS} " in line:
            break
    else:
        proc.wait(timeout=60)
        raise AssertionError("the sweep ended before its first run: " + "".join(lines))
    deadline, seen = time.monotonic() + 60, {}
    while time.monotonic() < deadline:
        done = {p.stem for p in (out / "runs").glob("*.json")}
        now = time.monotonic()
        for log in (out / "logs").glob("*.mcap"):
            if log.stem not in done:
                seen.setdefault(log.stem, now)
        if any(now - first > 0.3 for stem, first in seen.items() if stem not in done):
            return lines  # a run whose log has been open for 0.3 s: past its header, driving
        time.sleep(0.02)
    raise AssertionError("no run in flight for 60 s: " + "".join(lines))


@pytest.mark.parametrize(
    ("how", "code", "last"),
    [("ctrl-c", 130, "gridnav: interrupted"), ("sigterm", 143, "gridnav: terminated")],
)
def test_a_stopped_sweep_is_quiet_and_says_how_to_resume(
    tmp_path: Path, how: str, code: int, last: str
) -> None:
    proc, spec, out = start_sweep(tmp_path)
    try:
        head = wait_for_runs_in_flight(proc, out)
        if how == "ctrl-c":
            os.killpg(proc.pid, signal.SIGINT)  # the terminal's Ctrl-C reaches the parent and every worker
        else:
            proc.send_signal(signal.SIGTERM)  # the parent alone: it has to stop its workers itself
        _, rest = proc.communicate(timeout=120)
    finally:  # nothing of the group may outlive the test, the parent nor a worker it left behind
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()
    err = "".join(head) + rest
    assert proc.returncode == code, err
    assert "Traceback" not in err and "Error" not in err, err
    lines = err.strip().splitlines()
    assert lines[-1] == last, err
    stopped = lines[-2]
    assert stopped.startswith("gridnav: sweep tiny stopped with "), err
    finished = sorted(p.stem for p in (out / "runs").glob("*.json"))
    assert f"stopped with {len(finished)} of {SEEDS} runs finished" in stopped
    assert 2 <= len(finished) < SEEDS
    cut_short = [p for p in (out / "logs").glob("*.mcap") if p.stem not in finished]
    assert cut_short, "no run was in flight"
    for log in map(read, cut_short):
        assert log.finished and not log.truncated and log.outcome["outcome"] == "aborted"
    resume = shlex.split(stopped.partition("resume with: ")[2])
    assert resume == ["gridnav", "sweep", str(spec), "-o", str(out), "--resume"]
    if how == "ctrl-c":  # the printed command finishes the sweep, running only what is left
        done = subprocess.run(
            [sys.executable, "-m", "gridnav_bullet", *resume[1:], "--workers", "2"],
            capture_output=True,
            text=True,
            timeout=300,
            cwd=tmp_path,
            env={**os.environ, "PYTHONPATH": str(REPO), "MPLBACKEND": "Agg"},
        )
        assert done.returncode == 0, done.stderr
        assert f"({SEEDS - len(finished)} run now, {len(finished)} finished before)" in done.stdout
        assert len(list((out / "runs").glob("*.json"))) == SEEDS
