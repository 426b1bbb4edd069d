"""Smoke test of benchmarks/benchmark.py: the quick refine section runs and prints its ratios (no timing
assertions: timing belongs to the benchmark, not to tests)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "benchmark.py"


def test_quick_refine_section_prints_the_machine_and_ratios() -> None:
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick", "--only", "refine"],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    ).stdout
    assert re.search(r"CPU: .+, \d+ cores", out)
    assert re.search(r"pybullet \d+\.\d+", out)
    row = next(line for line in out.splitlines() if line.startswith("| 400 x 400 |"))
    # every refiner's time carries its ratio to the plain threshold, and the closed form its speed-up
    assert len(re.findall(r"\d+\.\d \(\d+x\)", row)) == 3
    assert re.search(r"\| \d+x \|$", row)


def test_an_unknown_section_is_refused() -> None:
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--only", "nothing"], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 2
    assert "invalid choice" in proc.stderr
