"""Smoke test of benchmarks/benchmark.py: the quick refine section runs and prints its ratios (no timing
assertions: timing belongs to the benchmark, not to tests)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "benchmark.py"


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


#: CPU seconds each ray cast is made to burn in the breakdown test, far above a real scan's own work
RAY_BURN = 0.004


def test_the_breakdown_splits_the_run_into_pybullets_work_and_ours(capsys, monkeypatch) -> None:
    import importlib.util
    import time

    from gridnav_bullet.scene import load_scene
    from gridnav_bullet.sim.lidar import Lidar

    spec = importlib.util.spec_from_file_location("gridnav_benchmark", SCRIPT)
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    cast = Lidar.cast

    def slow_cast(self, *args, **kwargs):  # a ray cast of known, large cost: where it is counted shows
        t0 = time.process_time()
        while time.process_time() - t0 < RAY_BURN:
            pass
        return cast(self, *args, **kwargs)

    monkeypatch.setattr(Lidar, "cast", slow_cast)
    bench.breakdown(load_scene("scene1", {"time_limit": 2.0}))
    out = capsys.readouterr().out
    total = float(re.search(r"whole run (\d+\.\d+) s", out).group(1))
    rows = {m.group(1): float(m.group(2)) for m in re.finditer(r"^\| ([^|]+?) \| (\d+\.\d+) \|", out, re.M)}
    for label, _, _ in bench._piece_methods():
        assert label in rows
    rays = re.search(r"^\| lidar rays \(one rayTestBatch a scan\) \| (\d+\.\d+) \| (\d+) \|", out, re.M)
    ray_time, scans = float(rays.group(1)), int(rays.group(2))
    assert scans >= 10 and ray_time >= scans * RAY_BURN - 0.001  # the rays are in their own row ...
    scan_rest = rows["lidar scan: beam angles, noise, Scan (minus its rays)"]
    assert 0 < scan_rest < scans * RAY_BURN / 4  # ... and not again in the scan's
    m = re.search(r"pybullet's own work .*?: (\d+\.\d+) s, .*? Everything else .*?: (\d+\.\d+) s,", out)
    simulator, ours = float(m.group(1)), float(m.group(2))
    assert abs(simulator - sum(rows[label] for label in bench.SIMULATOR)) < 0.005  # rows are rounded
    assert abs(simulator + ours - total) < 0.01
