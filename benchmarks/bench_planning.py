"""Planning benchmark: lattice (all P together) and grid_astar on office maps, against scikit-image baselines.

Usage: python benchmarks/bench_planning.py [--queries N] [--repeat K] [--baseline REV] [--costs] [--large]

Prints, per office map (20 x 20 m and 40 x 40 m at 0.05 m, 5 m rooms with 1.0 m doorways): median CPU time of
each planner and of skimage.graph.route_through_array on the same queries, the ratios between them, and the
path length over the geodesic limit (skimage.graph.MCP_Geometric on the cells free for a disk of the path's
clearance radius). With --repeat K each planner runs K times per query and keeps its fastest (the machine is
shared: the minimum is the steadiest figure). With --baseline REV the lattice of git revision REV (extracted
into a temporary directory and imported as a separate package) plans every query too, interleaved with the
current one: the before/after ratio comes from the same process and the same moments of machine load.
With --costs: the paper cost against the default cost on every packaged scene and shared map.
With --large: one query each on cluttered post fields (gaps 0.6-0.9 m), the largest shared maps and a
1000 x 1700-cell map whose only route is a 0.75 m corridor 2 x 85 m long (analysis/gap_maps.py): CPU time of
the paper stack's lattice and of grid_astar against route_through_array on the same query, and which search
of the lattice found the path (its own, or the fine-grid fallback).
Times are process CPU seconds on whatever machine runs this; the ratios are the portable part.
"""

from __future__ import annotations

import argparse
import importlib
import io
import math
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from skimage.graph import MCP_Geometric, route_through_array

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from gridnav_bullet import registry  # noqa: E402
from gridnav_bullet.geometry import Pose2  # noqa: E402
from gridnav_bullet.grid import OccupancyGrid, load_ros_map, rasterize_rects  # noqa: E402
from gridnav_bullet.interfaces import ComponentContext, PlanningError  # noqa: E402
from gridnav_bullet.planning.fields import ClearanceLookup, segment_fractions, segment_points  # noqa: E402


def office(size: float, room: float = 5.0, door: float = 1.0, res: float = 0.05) -> OccupancyGrid:
    """size x size m, rooms of room x room m separated by 0.1 m walls with one doorway per room side."""
    t = 0.1
    rects = [(0, 0, size, t), (0, size - t, size, size), (0, 0, t, size), (size - t, 0, size, size)]
    for k in np.arange(room, size - 1e-9, room):
        for y0 in np.arange(0.0, size - 1e-9, room):
            c = y0 + room / 2
            rects += [
                (k - t / 2, y0, k + t / 2, c - door / 2),
                (k - t / 2, c + door / 2, k + t / 2, y0 + room),
            ]
            rects += [
                (y0, k - t / 2, c - door / 2, k + t / 2),
                (c + door / 2, k - t / 2, y0 + room, k + t / 2),
            ]
    return rasterize_rects(rects, res, (0.0, 0.0, size, size))


def queries(
    grid: OccupancyGrid, n: int, rng: np.random.Generator, min_dist: float
) -> list[tuple[Pose2, Pose2]]:
    rows, cols = np.nonzero(grid.distance_field() >= 0.6)
    xy = grid.cell_to_world(np.stack([rows, cols], axis=-1))
    out = []
    while len(out) < n:
        a, b = xy[rng.choice(len(xy), 2)]
        if math.dist(a, b) >= min_dist:
            out.append((Pose2(*a, float(rng.uniform(-math.pi, math.pi))), Pose2(*b)))
    return out


def geodesic(grid: OccupancyGrid, clearance: float, a: Pose2, b: Pose2) -> float:
    """Shortest 8-connected (MCP_Geometric) length (m) through the cells with clearance >= ``clearance``."""
    free = grid.distance_field() >= clearance
    cost = np.where(free, 1.0, np.inf)
    (ra, ca), (rb, cb) = grid.world_to_cell(np.array([[a.x, a.y], [b.x, b.y]]))
    cost[ra, ca] = cost[rb, cb] = 1.0
    mcp = MCP_Geometric(cost, fully_connected=True)
    dist, _ = mcp.find_costs([(ra, ca)], [(rb, cb)])
    return float(dist[rb, cb]) * grid.resolution


def route_baseline(grid: OccupancyGrid, clearance: float, a: Pose2, b: Pose2) -> float:
    cost = np.where(grid.distance_field() >= clearance, 1.0, 1e6)
    (ra, ca), (rb, cb) = grid.world_to_cell(np.array([[a.x, a.y], [b.x, b.y]]))
    t0 = time.process_time()
    route_through_array(cost, (ra, ca), (rb, cb), fully_connected=True, geometric=True)
    return time.process_time() - t0


def min_clearance(grid: OccupancyGrid, xy: np.ndarray) -> float:
    """Smallest distance-field lookup (m) along the polyline, sampled every half cell."""
    look = ClearanceLookup.of(grid)
    vals = [
        look(
            segment_points(
                xy[k], xy[k + 1], segment_fractions(math.dist(xy[k], xy[k + 1]), grid.resolution / 2)
            )
        )
        for k in range(len(xy) - 1)
    ]
    return float(min(v.min() for v in vals))


def planner(name: str, **params: object):
    return registry.create(
        "planner", {"type": name, **params}, ComponentContext(rng=np.random.default_rng(0))
    )


def baseline_lattice(rev: str, into: Path) -> object:
    """The ``lattice`` planner (default parameters) of git revision ``rev``: its gridnav_bullet package is
    extracted under ``into`` as ``gridnav_baseline`` (relative imports keep it apart from the current one)."""
    blob = subprocess.run(
        ["git", "-C", str(REPO), "archive", rev, "gridnav_bullet"], capture_output=True, check=True
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(blob)) as tar:
        tar.extractall(into, filter="data")
    os.rename(into / "gridnav_bullet", into / "gridnav_baseline")
    sys.path.insert(0, str(into))
    lattice = importlib.import_module("gridnav_baseline.planning.lattice")
    robot = importlib.import_module("gridnav_baseline.interfaces").RobotGeometry()
    return lattice.LatticePlanner(lattice.LatticeParams(), robot)


def fastest(plan: Callable[[], object], repeat: int) -> tuple[object, float]:
    """plan() run ``repeat`` times: (its last result, its smallest CPU time in s)."""
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.process_time()
        out = plan()
        best = min(best, time.process_time() - t0)
    return out, best


def bench_office(size: float, n: int, repeat: int = 1, baseline: object | None = None) -> None:
    """One office map: the table of median times, time ratios and length ratios (Markdown on stdout)."""
    grid = office(size)
    grid.distance_field()  # the runner's refined map arrives with its field cached the same way
    qs = queries(grid, n, np.random.default_rng(7), min_dist=size / 2)
    lat, ga = planner("lattice"), planner("grid_astar")
    t_lat, t_ga, t_rta, ratio_lat, ratio_ga, exp_lat, fails = [], [], [], [], [], [], 0
    t_base, speedup, same = [], [], 0
    for a, b in qs:
        try:
            if baseline is not None:
                old, dt_old = fastest(lambda: baseline.plan(grid, a, b), repeat)  # noqa: B023
            p, dt = fastest(lambda: lat.plan(grid, a, b), repeat)  # noqa: B023
            t_lat.append(dt)
            exp_lat.append(p.expansions)
            ratio_lat.append(p.length / geodesic(grid, p.clearance_radius, a, b))
            if baseline is not None:
                t_base.append(dt_old)
                speedup.append(dt / dt_old)
                same += old.xy().shape == p.xy().shape and bool(np.allclose(old.xy(), p.xy()))
        except PlanningError:
            fails += 1
        try:
            q, dt = fastest(lambda: ga.plan(grid, a, b), repeat)  # noqa: B023
            t_ga.append(dt)
            ratio_ga.append(q.length / geodesic(grid, q.clearance_radius, a, b))
            t_rta.append(min(route_baseline(grid, q.clearance_radius, a, b) for _ in range(repeat)))
        except PlanningError:
            pass
    med = statistics.median
    print(
        f"## office {size:g} x {size:g} m ({grid.width} x {grid.height} cells), {n} queries, lattice failures {fails}"
    )
    print(f"load average {' / '.join(f'{v:.2f}' for v in os.getloadavg())}, fastest of {repeat} per query")
    print("| planner | median time (ms) | time / route_through_array | median length / geodesic | max |")
    print("|---|---|---|---|---|")
    rta = med(t_rta)
    print(
        f"| lattice (all P) | {1e3 * med(t_lat):.1f} | {med(t_lat) / rta:.2f} | {med(ratio_lat):.3f} | {max(ratio_lat):.3f} |"
    )
    if baseline is not None:
        print(
            f"| lattice at the baseline revision | {1e3 * med(t_base):.1f} | {med(t_base) / rta:.2f} | - | - |"
        )
    print(
        f"| grid_astar | {1e3 * med(t_ga):.1f} | {med(t_ga) / rta:.2f} | {med(ratio_ga):.3f} | {max(ratio_ga):.3f} |"
    )
    print(f"| skimage route_through_array | {1e3 * rta:.1f} | 1.00 | - | - |")
    print(
        f"lattice median expansions (all P): {med(exp_lat):.0f}; lattice / grid_astar time: {med(t_lat) / med(t_ga):.2f}"
    )
    if baseline is not None:
        print(
            f"lattice / baseline lattice, median over queries: {med(speedup):.3f} "
            f"(range {min(speedup):.3f} to {max(speedup):.3f}); identical paths: {same} of {len(speedup)}"
        )
    print()


def scene_cases() -> list[tuple[str, OccupancyGrid, Pose2, Pose2]]:
    from gridnav_bullet.scene import load_scene

    cases = []
    for path in sorted((REPO / "scenes").glob("*.yaml")):
        try:
            scene = load_scene(path)
            cases.append((path.stem, scene.truth_map().binary(), scene.start, scene.goal))
        except Exception as exc:  # a scene another engineer is still writing must not stop the benchmark
            print(f"(skipped scene {path.name}: {exc})")
    shared = REPO.parent / "shared" / "maps"
    for yaml_path in sorted(shared.glob("*/*.yaml")):
        grid = load_ros_map(yaml_path).binary()
        rows, cols = np.nonzero(grid.distance_field() >= 0.6)
        xy = grid.cell_to_world(np.stack([rows, cols], axis=-1))
        a, b = xy[np.argmin(xy.sum(axis=1))], xy[np.argmax(xy.sum(axis=1))]
        cases.append((yaml_path.parent.name, grid, Pose2(*a), Pose2(*b)))
    return cases


def bench_costs() -> None:
    print("## paper cost against default cost")
    print("| case | cost | result | length (m) | min clearance (m) | expansions | time (ms) |")
    print("|---|---|---|---|---|---|---|")
    for name, grid, a, b in scene_cases():
        for cost in ("paper", "default"):
            t0 = time.process_time()
            try:
                p = planner("lattice", cost=cost).plan(grid, a, b)
                dt = time.process_time() - t0
                print(
                    f"| {name} | {cost} | ok (P={p.precision:g}) | {p.length:.2f} | {min_clearance(grid, p.xy()):.3f} "
                    f"| {p.expansions} | {1e3 * dt:.0f} |"
                )
            except PlanningError as exc:
                dt = time.process_time() - t0
                print(
                    f"| {name} | {cost} | {type(exc).__name__} | - | - | {exc.expansions} | {1e3 * dt:.0f} |"
                )
    print()


def large_cases() -> list[tuple[str, OccupancyGrid, Pose2, Pose2]]:
    """Post fields, the two largest shared maps (corner to corner, as scene_cases) and the 1000 x 1700 map."""
    from gridnav_bullet.analysis.gap_maps import long_narrow_route, post_field

    cases = [(f"posts {gap:g} m", *post_field(gap)) for gap in (0.6, 0.75, 0.9)]
    cases += [
        (f"posts {gap:g} m, 5 rows, 6 m wide", *post_field(gap, rows=5, corridor=6.0)) for gap in (0.75, 0.9)
    ]
    shared = sorted(
        (c for c in scene_cases() if c[0] not in {p.stem for p in (REPO / "scenes").glob("*.yaml")}),
        key=lambda c: c[1].height * c[1].width,
    )
    cases += shared[-2:]
    cases.append(("long narrow route", *long_narrow_route(0.75)))
    return cases


def bench_large(repeat: int) -> None:
    from gridnav_bullet.scene import STACKS

    paper = {k: v for k, v in STACKS["paper"]["planner"].items() if k != "type"}
    print("## cluttered fields, large maps: one query each")
    print(f"load average {' / '.join(f'{v:.2f}' for v in os.getloadavg())}, fastest of {repeat} per query")
    print(
        "| case | cells | lattice (paper stack) ms | search | / route_through_array | grid_astar ms "
        "| / route_through_array | route_through_array ms |"
    )
    print("|---|---|---|---|---|---|---|---|")
    lat, ga = planner("lattice", **paper), planner("grid_astar")
    for name, grid, a, b in large_cases():
        grid.distance_field()
        row = [name, f"{grid.height} x {grid.width}"]
        rta = None
        for pl in (lat, ga):
            try:
                p, dt = fastest(lambda: pl.plan(grid, a, b), repeat)  # noqa: B023
                if rta is None:
                    rta = min(route_baseline(grid, p.clearance_radius, a, b) for _ in range(repeat))
                row += [f"{1e3 * dt:.0f}"]
                if pl is lat:
                    row += [str(p.info.get("search"))]
                row += [f"{dt / rta:.2f}"]
            except PlanningError as exc:
                row += [f"{type(exc).__name__}"] + (["-"] if pl is lat else []) + ["-"]
        row += [f"{1e3 * rta:.0f}" if rta is not None else "-"]
        print("| " + " | ".join(row) + " |")
    print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--queries", type=int, default=15)
    ap.add_argument("--repeat", type=int, default=1, help="runs per query and planner; the fastest counts")
    ap.add_argument(
        "--baseline", metavar="REV", help="also time the lattice of this git revision, interleaved"
    )
    ap.add_argument("--costs", action="store_true", help="also compare the paper cost and the default cost")
    ap.add_argument("--large", action="store_true", help="also time post fields and the largest maps")
    ap.add_argument("--no-offices", action="store_true", help="skip the office tables")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        baseline = baseline_lattice(args.baseline, Path(tmp)) if args.baseline else None
        for size in () if args.no_offices else (20.0, 40.0):
            bench_office(size, args.queries, args.repeat, baseline)
    if args.costs:
        bench_costs()
    if args.large:
        bench_large(args.repeat)


if __name__ == "__main__":
    main()
