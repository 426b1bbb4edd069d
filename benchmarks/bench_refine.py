"""Benchmark and measure the map refiners.

Timing (default): refine a 400 x 400 and a 1000 x 1700 noisy building map (budgets: 20 ms and 200 ms on
the project's 2-core machine), with the median of several runs of CPU time (time.process_time: the
machine is shared, and wall time under load varies by 2-3x); every time is also printed as a ratio
against the plain threshold of the same map, and the closed-form Hopfield update against a per-neuron
asynchronous sweep (the straightforward vectorization: b*b numpy steps over all blocks per sweep) run in
the same process.

Cleaning (--cleaning): rasterized buildings and the shared ROS maps as ground truth, synthetic noise
from gridnav_bullet.scene.prior.add_noise, and for each refiner the share of noise cells put right, the share
of true free space lost, and the true obstacle cells left free (passages opened). Prints Markdown tables.

Run:  python benchmarks/bench_refine.py [--repeats 15] [--cleaning] [--seeds 3]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout, not installed

from gridnav_bullet.grid import OccupancyGrid, load_ros_map, rasterize_rects  # noqa: E402
from gridnav_bullet.refine import HopfieldParams, HopfieldRefiner, MorphologyRefiner, ThresholdRefiner  # noqa: E402
from gridnav_bullet.refine.hopfield import RunTable, run_form, settle_runs, stored_patterns  # noqa: E402
from gridnav_bullet.scene.prior import PriorNoise, add_noise  # noqa: E402

RES = 0.05  # m
BUDGET_MS = {(400, 400): 20.0, (1000, 1700): 200.0}
SHARED_MAPS = Path(__file__).resolve().parents[2] / "shared" / "maps"


# --- ground truth: a building of rooms with 1-3 cell walls, doorways and furniture -----------------------


def building(height: int, width: int, rng: np.random.Generator) -> OccupancyGrid:
    """A (height, width)-cell building at RES: outer wall, a grid of ~4-6 m rooms whose walls are 1, 2 or
    3 cells thick, a 0.9 m door in every wall segment, and a few boxes of furniture per room."""
    w_m, h_m = width * RES, height * RES
    rects = [(0, 0, w_m, 0.15), (0, h_m - 0.15, w_m, h_m), (0, 0, 0.15, h_m), (w_m - 0.15, 0, w_m, h_m)]
    xs = np.cumsum(rng.uniform(4.0, 6.0, int(w_m / 4) + 1))
    ys = np.cumsum(rng.uniform(4.0, 6.0, int(h_m / 4) + 1))
    xs, ys = xs[xs < w_m - 3], ys[ys < h_m - 3]
    edges_x, edges_y = np.r_[0.0, xs, w_m], np.r_[0.0, ys, h_m]
    for x in xs:  # vertical walls, one segment per room row, each with a door
        t = RES * rng.integers(1, 4)
        for y0, y1 in zip(edges_y[:-1], edges_y[1:], strict=True):
            door = rng.uniform(y0 + 0.5, y1 - 1.4)
            rects += [(x, y0, x + t, door), (x, door + 0.9, x + t, y1)]
    for y in ys:
        t = RES * rng.integers(1, 4)
        for x0, x1 in zip(edges_x[:-1], edges_x[1:], strict=True):
            door = rng.uniform(x0 + 0.5, x1 - 1.4)
            rects += [(x0, y, door, y + t), (door + 0.9, y, x1, y + t)]
    for x0, x1 in zip(edges_x[:-1], edges_x[1:], strict=True):
        for y0, y1 in zip(edges_y[:-1], edges_y[1:], strict=True):
            for _ in range(3):
                bw, bh = rng.uniform(0.3, 1.5, 2)
                bx, by = rng.uniform(x0 + 0.6, x1 - 0.6 - bw), rng.uniform(y0 + 0.6, y1 - 0.6 - bh)
                rects.append((bx, by, bx + bw, by + bh))
    return rasterize_rects(rects, RES, (0.0, 0.0, w_m, h_m))


# --- timing ------------------------------------------------------------------------------------------------


def median_ms(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm up
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return 1e3 * statistics.median(times)


def neuron_sweep_baseline(occupied: np.ndarray, b: int) -> np.ndarray:
    """The straightforward vectorization: asynchronous sweeps one neuron index at a time (b*b numpy steps
    per sweep), all blocks at once, with the overlaps m kept up to date (the field is xi m - P x).
    Returns the settled run values, for a check against the closed form."""
    table = RunTable.of(stored_patterns(b))
    h, w = occupied.shape
    by, bx = -(-h // b), -(-w // b)
    padded = np.pad(occupied, ((0, by * b - h), (0, bx * b - w)), mode="edge")
    x = (padded.astype(np.int32) * 2 - 1).reshape(by, b, bx, b).transpose(1, 3, 0, 2).reshape(b * b, -1)
    xi = table.xi.astype(np.int32)  # (N, P)
    m = xi.T @ x  # (P, K)
    p = xi.shape[1]
    while True:
        changed = False
        for k in range(b * b):
            h_k = xi[k] @ m - p * x[k]
            new = np.where(h_k > 0, 1, np.where(h_k < 0, -1, x[k]))
            d = new - x[k]
            if d.any():
                changed = True
                m += np.outer(xi[k], d)
                x[k] = new
        if not changed:
            return x[table.starts]


def time_refiners(repeats: int, shapes: tuple[tuple[int, int], ...] = tuple(BUDGET_MS)) -> None:
    print(f"## Timing (median of {repeats} runs, CPU ms; ratio = time / threshold of the same map)\n")
    print(
        "| map | cells | threshold | hopfield (safe) | hopfield literal | morphology | budget | "
        "per-neuron sweep | closed form | speed-up |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    noise = PriorNoise(prob_sigma=0.03, speckles=0.01, holes=0.02)
    for shape in shapes:
        grid = add_noise(building(*shape, rng), noise, rng)
        refiners = {
            "threshold": ThresholdRefiner(),
            "hopfield": HopfieldRefiner(),
            "literal": HopfieldRefiner(HopfieldParams(mode="literal")),
            "morphology": MorphologyRefiner(),
        }
        t = {name: median_ms(lambda r=r, g=grid: r.refine(g), repeats) for name, r in refiners.items()}
        occ = grid.occupied()
        table = RunTable.of(stored_patterns(10))
        sums, first, _ = run_form(occ, table)
        closed = median_ms(partial(settle_runs, sums, first, table), repeats)
        baseline = median_ms(partial(neuron_sweep_baseline, occ, 10), max(2, repeats // 5))
        assert np.array_equal(neuron_sweep_baseline(occ, 10), settle_runs(sums, first, table)[0])
        base = t["threshold"]

        def cells(name: str, t: dict[str, float] = t, base: float = base) -> str:
            return f"{t[name]:.1f} ({t[name] / base:.0f}x)"

        budget = BUDGET_MS.get(shape, math.nan)
        verdict = "ok" if t["hopfield"] <= budget else "OVER"
        print(
            f"| {shape[0]} x {shape[1]} | {occ.size} | {base:.2f} | {cells('hopfield')} | {cells('literal')} | "
            f"{cells('morphology')} | {budget:.0f} ({verdict}) | {baseline:.1f} | {closed:.1f} | "
            f"{baseline / closed:.0f}x |"
        )
    print()


# --- cleaning ----------------------------------------------------------------------------------------------

NOISES = {
    "speckles 1% (1 cell)": PriorNoise(speckles=0.01),
    "speckles 0.5% (2x2)": PriorNoise(speckles=0.005, speckle_size=2),
    "holes 10%": PriorNoise(holes=0.10),
    "prob_sigma 0.05": PriorNoise(prob_sigma=0.05),
    "scene-like (0.03, 0.2%, 1%)": PriorNoise(prob_sigma=0.03, speckles=0.002, holes=0.01),
}


def cleaning_refiners() -> dict[str, object]:
    return {
        "threshold": ThresholdRefiner(),
        "hopfield": HopfieldRefiner(),
        "hopfield, isolation 0": HopfieldRefiner(HopfieldParams(speckle_isolation=0.0)),
        "hopfield literal": HopfieldRefiner(HopfieldParams(mode="literal")),
        "morphology": MorphologyRefiner(),
    }


def truths(rng: np.random.Generator) -> dict[str, np.ndarray | OccupancyGrid]:
    out: dict[str, OccupancyGrid] = {"building 240x400": building(240, 400, rng)}
    for yaml_path in sorted(SHARED_MAPS.glob("*/*.yaml")):
        out[yaml_path.parent.name] = load_ros_map(yaml_path).binary()  # unknown counts as occupied
    return out


def measure(truth: OccupancyGrid, noisy: OccupancyGrid, refined: OccupancyGrid) -> tuple[float, float, int]:
    """(share of noise cells put right, share of true free cells lost, true obstacle cells left free)."""
    t, n, r = truth.prob > 0.5, noisy.occupied(), refined.prob > 0.5
    noise = n != t
    fixed = float(np.mean(r[noise] == t[noise])) if noise.any() else float("nan")
    return fixed, float(np.mean(r[~t])), int(np.sum(t & ~r))


def cleaning_tables(seeds: int) -> None:
    rng = np.random.default_rng(1)
    maps = truths(rng)
    names = list(cleaning_refiners())
    print("## Cleaning: noise cells put right / true free space lost / true obstacle cells left free\n")
    print(f"Mean over {seeds} noise seeds; the last number is summed over the seeds.\n")
    for noise_name, noise in NOISES.items():
        print(f"### {noise_name}\n")
        print("| truth | " + " | ".join(names) + " |")
        print("|---|" + "---|" * len(names))
        for map_name, truth in maps.items():
            row = {n: [] for n in names}
            for seed in range(seeds):
                noisy = add_noise(truth, noise, np.random.default_rng([seed, 7]))
                for n, refiner in cleaning_refiners().items():
                    row[n].append(measure(truth, noisy, refiner.refine(noisy)))
            cells = []
            for n in names:
                fixed, lost, opened = np.array(row[n]).T
                cells.append(f"{np.mean(fixed):.0%} / {np.mean(lost):.1%} / {int(opened.sum())}")
            print(f"| {map_name} | " + " | ".join(cells) + " |")
        print()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--cleaning", action="store_true", help="print the cleaning tables instead of timing")
    ap.add_argument("--seeds", type=int, default=3, help="noise seeds per cleaning cell")
    args = ap.parse_args()
    if args.cleaning:
        cleaning_tables(args.seeds)
    else:
        time_refiners(args.repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
