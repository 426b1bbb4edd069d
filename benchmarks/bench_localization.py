"""Benchmark the particle filter: one step = predict + correct + resample, N particles x B beams.

The vectorized filter (gridnav_bullet.localization.particle_filter) is timed against a naive version in
the same process: a Python loop over particles, each scored with numpy over its beams through
OccupancyGrid.world_to_cell, and filterpy's loop-based systematic_resample. Budgets (issue 6): at most
1.0 ms for 1000 x 140 and 5.0 ms for 5000 x 140 on the project's 2-core machine.

Run:  /work/venv/bin/python benchmarks/bench_localization.py [--repeats 200] [--naive-repeats 5]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import filterpy.monte_carlo as fmc
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout, not installed

from gridnav_bullet.geometry import Pose2  # noqa: E402
from gridnav_bullet.grid import OccupancyGrid, rasterize_rects  # noqa: E402
from gridnav_bullet.interfaces import ComponentContext, Odometry, Scan  # noqa: E402
from gridnav_bullet.localization.particle_filter import ParticleFilter, make_particle_filter  # noqa: E402
from gridnav_bullet.localization.raycast import synthesize_scan  # noqa: E402

BEAMS = 140
BUDGET_MS = {1000: 1.0, 5000: 5.0}
WALLS = [
    (0, 0, 20, 0.2),
    (0, 19.8, 20, 20),
    (0, 0, 0.2, 20),
    (19.8, 0, 20, 20),
    (6, 5, 8, 9),
    (12, 11, 16, 12),
]


def scene() -> tuple[OccupancyGrid, Pose2, Scan]:
    """A 20 x 20 m room at 5 cm (400 x 400 cells) and a 140-beam scan from its middle."""
    grid = rasterize_rects(WALLS, 0.05, (0.0, 0.0, 20.0, 20.0))
    pose = Pose2(10.0, 10.0, 0.3)
    angles = np.linspace(-math.pi, math.pi, BEAMS, endpoint=False)
    return grid, pose, synthesize_scan(grid, pose, angles, range_max=20.0, range_min=0.05)


def vectorized(n: int, model: str, grid: OccupancyGrid, pose: Pose2) -> ParticleFilter:
    # resample_threshold 1.0: every step resamples, so resampling is always in the timing
    params = {"particles": n, "model": model, "resample_threshold": 1.0, "max_beams": 0}
    pf = make_particle_filter(params, ComponentContext(rng=np.random.default_rng(0)))
    pf.reset(pose, grid)
    return pf


def time_vectorized(pf: ParticleFilter, scan: Scan, repeats: int) -> list[float]:
    odoms = [Odometry(0.0, Pose2(0.01 * (k % 2), 0.0, 0.0), 0.0, 0.0) for k in range(2)]
    pf.predict(odoms[1])
    out = []
    for k in range(repeats):
        t0 = time.perf_counter()
        pf.predict(odoms[k % 2])
        pf.correct(scan)
        out.append(time.perf_counter() - t0)
    return out


def naive_step(
    particles: np.ndarray, grid: OccupancyGrid, scan: Scan, rng: np.random.Generator
) -> np.ndarray:
    """The same step written the obvious way: one particle at a time."""
    field = np.minimum(grid.distance_field(), 1.0)
    points = scan.points_in_base()
    weights = np.empty(particles.shape[0])
    for i in range(particles.shape[0]):
        x, y, th = particles[i]
        th += 0.01 * rng.standard_normal()
        x, y = x + 0.01 * math.cos(th), y + 0.01 * math.sin(th)
        particles[i] = (x, y, th)
        c, s = math.cos(th), math.sin(th)
        world = np.column_stack(
            [x + c * points[:, 0] - s * points[:, 1], y + s * points[:, 0] + c * points[:, 1]]
        )
        rc = grid.world_to_cell(world)
        inside = grid.in_bounds(rc)
        d = np.full(points.shape[0], 1.0)
        d[inside] = field[rc[inside, 0], rc[inside, 1]]
        weights[i] = 1.0 / (d.mean() + 0.025)
    weights /= weights.sum()
    return particles[fmc.systematic_resample(weights)]


def time_naive(n: int, pose: Pose2, grid: OccupancyGrid, scan: Scan, repeats: int) -> list[float]:
    rng = np.random.default_rng(0)
    particles = pose.as_array() + rng.normal(0, 0.1, (n, 3))
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        particles = naive_step(particles, grid, scan, rng)
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--naive-repeats", type=int, default=5)
    args = parser.parse_args()
    grid, pose, scan = scene()
    print(f"map {grid.width} x {grid.height} cells at {grid.resolution} m; B = {int(scan.valid.sum())} beams")
    print(
        f"{'model':>16} {'N':>5} {'B':>4} {'median ms':>10} {'min ms':>8} {'budget':>7} {'naive ms':>9} {'ratio':>7}"
    )
    naive_ms: dict[int, float] = {}
    for model in ("paper", "likelihood_field"):
        for n, budget in BUDGET_MS.items():
            times = time_vectorized(vectorized(n, model, grid, pose), scan, args.repeats)
            if n not in naive_ms:
                naive_ms[n] = 1e3 * statistics.median(time_naive(n, pose, grid, scan, args.naive_repeats))
            med, best = 1e3 * statistics.median(times), 1e3 * min(times)
            verdict = "ok" if med <= budget else "OVER"
            print(
                f"{model:>16} {n:>5} {BEAMS:>4} {med:>10.3f} {best:>8.3f} {budget:>5.1f} {verdict:<2}"
                f"{naive_ms[n]:>8.1f} {naive_ms[n] / med:>6.0f}x"
            )
    print(
        "ratio = naive per-particle loop (paper weight, filterpy resampling) / vectorized median, same process"
    )


if __name__ == "__main__":
    main()
