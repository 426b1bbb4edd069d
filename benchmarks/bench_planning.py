"""Planning benchmark: lattice (all P together) and grid_astar on office maps, against scikit-image baselines.

Usage: /work/venv/bin/python benchmarks/bench_planning.py [--queries N] [--costs]

Prints, per office map (20 x 20 m and 40 x 40 m at 0.05 m, 5 m rooms with 1.0 m doorways): median CPU time of
each planner and of skimage.graph.route_through_array on the same queries, the ratios between them, and the
path length over the geodesic limit (skimage.graph.MCP_Geometric on the cells free for a disk of the path's
clearance radius). With --costs: the paper cost against the default cost on every packaged scene and shared map.
Times are process CPU seconds on whatever machine runs this; the ratios are the portable part.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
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


def bench_office(size: float, n: int) -> None:
    grid = office(size)
    grid.distance_field()  # the runner's refined map arrives with its field cached the same way
    qs = queries(grid, n, np.random.default_rng(7), min_dist=size / 2)
    lat, ga = planner("lattice"), planner("grid_astar")
    t_lat, t_ga, t_rta, ratio_lat, ratio_ga, exp_lat, fails = [], [], [], [], [], [], 0
    for a, b in qs:
        try:
            t0 = time.process_time()
            p = lat.plan(grid, a, b)
            t_lat.append(time.process_time() - t0)
            exp_lat.append(p.expansions)
            ratio_lat.append(p.length / geodesic(grid, p.clearance_radius, a, b))
        except PlanningError:
            fails += 1
        try:
            t0 = time.process_time()
            q = ga.plan(grid, a, b)
            t_ga.append(time.process_time() - t0)
            ratio_ga.append(q.length / geodesic(grid, q.clearance_radius, a, b))
            t_rta.append(route_baseline(grid, q.clearance_radius, a, b))
        except PlanningError:
            pass
    med = statistics.median
    print(
        f"## office {size:g} x {size:g} m ({grid.width} x {grid.height} cells), {n} queries, lattice failures {fails}"
    )
    print("| planner | median time (ms) | time / route_through_array | median length / geodesic | max |")
    print("|---|---|---|---|---|")
    rta = med(t_rta)
    print(
        f"| lattice (all P) | {1e3 * med(t_lat):.1f} | {med(t_lat) / rta:.2f} | {med(ratio_lat):.3f} | {max(ratio_lat):.3f} |"
    )
    print(
        f"| grid_astar | {1e3 * med(t_ga):.1f} | {med(t_ga) / rta:.2f} | {med(ratio_ga):.3f} | {max(ratio_ga):.3f} |"
    )
    print(f"| skimage route_through_array | {1e3 * rta:.1f} | 1.00 | - | - |")
    print(
        f"lattice median expansions (all P): {med(exp_lat):.0f}; lattice / grid_astar time: {med(t_lat) / med(t_ga):.2f}"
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--queries", type=int, default=15)
    ap.add_argument("--costs", action="store_true", help="also compare the paper cost and the default cost")
    args = ap.parse_args()
    for size in (20.0, 40.0):
        bench_office(size, args.queries)
    if args.costs:
        bench_costs()


if __name__ == "__main__":
    main()
