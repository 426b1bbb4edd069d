"""What the ``hopfield`` refiner does to passages and small obstacles, measured on real and generated maps.

For every map: the thresholded map (p >= 0.1, the baseline) against the refined one, each with the
distance field the planners use (``OccupancyGrid.distance_field``: metres from a cell centre to the
nearest occupied cell centre, the map border counting as occupied).

* Scenes (the shipped scene files and the generated ``office:<seed>`` and ``field:<seed>``, each with
  its own prior map and noise, exactly as a run builds them, and its own ``hopfield`` parameters): the
  **bottleneck** of the start-goal route, i.e. the max-min clearance over all 8-connected cell paths
  from the start cell to the goal cell (the widest route's narrowest point, capped by the clearance at
  the start and the goal, and at LEVEL_CAP).
* ROS maps (every ``*/*.yaml`` of the shared maps folder, no route of their own): ``--pairs`` routes
  between cells where the robot can twist (clearance >= ``PLACE_CLEARANCE``), drawn with a fixed seed
  from the thresholded map; per map the median bottleneck before and after, the largest drop and the
  routes that lost more than one cell.
* Per map, the cells each rule changes: ``removed`` (isolated single-cell speckles), ``blocks`` (cells
  the Hopfield blocks add), ``gaps`` (narrow gaps closed), ``holes`` (free components smaller than the
  footprint filled), and ``posts removed``: removed 8-connected obstacles of 2 cells or more; for the ROS
  maps also the thresholded cells that ``mode: literal`` (the paper's blocks alone) would free.

Run:  python benchmarks/refine_passages.py [--offices 20] [--fields 20] [--pairs 200] [--maps-dir DIR]
          [--scenes REF ...] [--param KEY=VALUE ...]     (e.g. --param block_sides=1)
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout, not installed

from gridnav_bullet.errors import BadInput  # noqa: E402
from gridnav_bullet.grid import OccupancyGrid, load_ros_map  # noqa: E402
from gridnav_bullet.refine import HopfieldParams, HopfieldRefiner, HopfieldResult, make_hopfield  # noqa: E402
from gridnav_bullet.scene import component_rng, parse_override  # noqa: E402
from gridnav_bullet.scene.refs import load_scene_ref  # noqa: E402

SCENES = ("scene1", "scene2", "scene3", "house", "warehouse", "maze", "hall")
SHARED_MAPS = Path(__file__).resolve().parents[2] / "shared" / "maps"
PLACE_CLEARANCE = 0.4  # m: a route end point; the 0.5 m square robot twists within a 0.354 m circle
LEVEL_CAP = 1.5  # m: bottlenecks wider than this are reported as this (no passage of interest)
_EIGHT = np.ones((3, 3), dtype=bool)


def bottlenecks(dist: np.ndarray, starts: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """(K,) max-min clearance (m) over 8-connected paths between K cell pairs, exact up to LEVEL_CAP.

    dist: (H, W) distance field (m). starts, goals: (K, 2) int (row, col). A level t connects a pair when
    both lie in one 8-connected component of {dist >= t}; the bottleneck is the largest such level, found
    by a binary search per pair over the field's distinct values (labelling shared across pairs)."""
    levels = np.unique(dist[(dist > 0) & (dist <= LEVEL_CAP)])
    levels = np.r_[levels, LEVEL_CAP] if levels.size == 0 or levels[-1] < LEVEL_CAP else levels
    lo = np.full(len(starts), -1)  # index of the largest level known to connect (-1: none)
    hi = np.full(len(starts), len(levels))  # index of the smallest level known not to connect
    labels_at: dict[int, np.ndarray] = {}
    while np.any(hi - lo > 1):
        mid = (lo + hi) // 2
        for m in np.unique(mid[hi - lo > 1]):
            if m not in labels_at:
                labels_at[m] = ndimage.label(dist >= levels[m], structure=_EIGHT)[0]
            lab = labels_at[m]
            sel = (mid == m) & (hi - lo > 1)
            a = lab[starts[sel, 0], starts[sel, 1]]
            b = lab[goals[sel, 0], goals[sel, 1]]
            ok = (a > 0) & (a == b)
            lo[np.flatnonzero(sel)[ok]] = m
            hi[np.flatnonzero(sel)[~ok]] = m
    return np.where(lo >= 0, levels[np.clip(lo, 0, None)], 0.0)


@dataclass(frozen=True)
class RuleCounts:
    """Cells each rule of the refiner changes on one map, and the removed obstacles of >= 2 cells."""

    removed: int
    blocks: int
    gaps: int
    holes: int
    posts_removed: int

    @staticmethod
    def of(r: HopfieldResult) -> RuleCounts:
        added = r.refined & ~r.thresholded
        blocks = getattr(r, "blocks", added & r.hopfield)
        gaps = getattr(r, "gaps", np.zeros_like(added))
        holes = getattr(r, "holes", added & ~blocks & ~gaps)
        labels, _ = ndimage.label(r.thresholded, structure=_EIGHT)
        sizes = np.bincount(labels.ravel())
        gone = np.unique(labels[r.removed])
        posts = int(np.sum(sizes[gone[gone > 0]] >= 2))
        return RuleCounts(int(r.removed.sum()), int(blocks.sum()), int(gaps.sum()), int(holes.sum()), posts)

    def cells(self) -> str:
        return f"{self.removed} | {self.blocks} | {self.gaps} | {self.holes} | {self.posts_removed}"


def refined_fields(
    prior: OccupancyGrid, refiner: HopfieldRefiner
) -> tuple[np.ndarray, np.ndarray, RuleCounts]:
    """Distance fields (m) of the thresholded and the refined map, and the rule counts."""
    r = refiner.refine_detailed(prior)
    before = prior.with_prob(r.thresholded.astype(np.float32)).distance_field(0.5)
    after = prior.with_prob(r.refined.astype(np.float32)).distance_field(0.5)
    return before, after, RuleCounts.of(r)


def scene_rows(refs: list[str], extra: dict[str, Any]) -> Iterator[str]:
    yield "| scene | cells | bottleneck threshold (m) | bottleneck hopfield (m) | change | removed | blocks | gaps | holes | posts removed |"
    yield "|---|---|---|---|---|---|---|---|---|---|"
    for ref in refs:
        scene = load_scene_ref(ref)
        prior = scene.prior_map(component_rng(scene.seed, "prior"))
        spec = scene.component("refiner")
        params = {k: v for k, v in spec.items() if k != "type"} if spec.get("type") == "hopfield" else {}
        refiner = make_hopfield({**params, **extra}, scene.context("refiner"))
        before, after, counts = refined_fields(prior, refiner)
        cells = prior.world_to_cell(np.array([[scene.start.x, scene.start.y], [scene.goal.x, scene.goal.y]]))
        b0, b1 = bottlenecks(before, cells[:1], cells[1:])[0], bottlenecks(after, cells[:1], cells[1:])[0]
        cap = min(before[tuple(cells[0])], before[tuple(cells[1])])
        mark = " (end point)" if np.isclose(b0, cap) else " (cap)" if b0 >= LEVEL_CAP else ""
        yield (
            f"| {ref} | {prior.height} x {prior.width} | {b0:.3f}{mark} | {b1:.3f} | {100 * (b1 - b0):+.1f} cm | "
            f"{counts.cells()} |"
        )


def route_pairs(dist: np.ndarray, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """n (start, goal) cell pairs drawn from the cells with clearance >= PLACE_CLEARANCE."""
    places = np.argwhere(dist >= PLACE_CLEARANCE)
    i = rng.integers(0, len(places), size=(n, 2))
    return places[i[:, 0]], places[i[:, 1]]


def map_rows(maps_dir: Path, pairs: int, extra: dict[str, Any]) -> Iterator[str]:
    yield (
        "| map | cells | resolution (m) | routes | median bottleneck threshold / hopfield (m) | largest drop | "
        "routes narrowed by > 1 cell | removed | blocks | gaps | holes | posts removed | freed by literal |"
    )
    yield "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    for path in sorted(maps_dir.glob("*/*.yaml")):
        grid = load_ros_map(path)
        before, after, counts = refined_fields(grid, make_hopfield(extra, None))
        s, g = route_pairs(before, pairs, np.random.default_rng(0))
        b0, b1 = bottlenecks(before, s, g), bottlenecks(after, s, g)
        drop = b0 - b1
        narrowed = int(np.sum(drop > grid.resolution + 1e-9))
        literal = HopfieldRefiner(HopfieldParams(mode="literal")).refine_detailed(grid)
        freed = int(np.sum(literal.thresholded & ~literal.refined))
        yield (
            f"| {path.parent.name} | {grid.height} x {grid.width} | {grid.resolution:g} | {pairs} | "
            f"{np.median(b0):.3f} / {np.median(b1):.3f} | {100 * drop.max():.1f} cm | {narrowed} | {counts.cells()} | {freed} |"
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--offices", type=int, default=20, help="office:0 .. office:N-1")
    ap.add_argument("--fields", type=int, default=20, help="field:0 .. field:N-1")
    ap.add_argument("--pairs", type=int, default=200, help="routes per ROS map")
    ap.add_argument("--maps-dir", type=Path, default=SHARED_MAPS)
    ap.add_argument(
        "--param", action="append", default=[], help="a hopfield parameter for every map: KEY=VALUE"
    )
    ap.add_argument("--scenes", nargs="*", default=None, help="scene references (default: shipped + offices)")
    args = ap.parse_args()
    generated = [*(f"office:{i}" for i in range(args.offices)), *(f"field:{i}" for i in range(args.fields))]
    refs = args.scenes if args.scenes is not None else [*SCENES, *generated]
    extra = dict(parse_override(text) for text in args.param)
    for line in scene_rows(refs, extra):
        print(line, flush=True)
    print()
    if args.maps_dir.is_dir():
        for line in map_rows(args.maps_dir, args.pairs, extra):
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except BadInput as err:
        print(f"error: {err.line()}", file=sys.stderr)
        raise SystemExit(2) from None
