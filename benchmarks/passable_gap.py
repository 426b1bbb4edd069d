"""The clearance rule in one figure: the narrowest gap each stack's planner passes, against the localizer's
position std.

Usage: python benchmarks/passable_gap.py [--out docs/img/passable_gap.png]

For each std (0 to 0.3 m) and each stack, plans across the one-gap wall of analysis/gap_maps.gap_map (0.05 m
cells, gaps of whole cells) for growing gaps and records the first that plans at the margins the std asks for
(the lattice's fallback to its configured margins does not count). Prints the table (Markdown) and draws the
figure: the paper stack (lattice, its preset parameters) and the baseline (grid_astar, its preset, which
ignores the std), with the body's width for reference.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from gridnav_bullet import registry  # noqa: E402
from gridnav_bullet.analysis.gap_maps import gap_map, gap_query  # noqa: E402
from gridnav_bullet.interfaces import ComponentContext, PlanningError, RobotGeometry  # noqa: E402
from gridnav_bullet.scene import STACKS  # noqa: E402

RES = 0.05
GAPS = np.round(np.arange(0.40, 1.601, RES), 3)
STDS = np.round(np.arange(0.0, 0.301, 0.025), 3)


def planner(stack: str):
    params = dict(STACKS[stack]["planner"])
    return registry.create(
        "planner", params, ComponentContext(rng=np.random.default_rng(0), robot=RobotGeometry())
    )


def passes(stack: str, gap: float, std: float) -> bool:
    pl = planner(stack)
    if hasattr(pl, "set_uncertainty"):
        pl.set_uncertainty(std, 0.0)
    try:
        path = pl.plan(gap_map(gap, RES), *gap_query())
    except PlanningError:
        return False
    return "fallback" not in path.info


def narrowest(stack: str, std: float) -> float:
    """The narrowest gap (m) of GAPS that plans, nan when none does."""
    for gap in GAPS:
        if passes(stack, float(gap), std):
            return float(gap)
    return float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "docs" / "img" / "passable_gap.png"))
    args = ap.parse_args()
    table = {stack: [narrowest(stack, float(s)) for s in STDS] for stack in ("paper", "baseline")}
    print("| position std (m) | " + " | ".join(f"{s:g}" for s in STDS) + " |")
    print("|---|" + "---|" * len(STDS))
    for stack, gaps in table.items():
        print(f"| {stack} | " + " | ".join(f"{g:.2f}" for g in gaps) + " |")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    ax.step(STDS, table["paper"], where="post", marker="o", label="paper stack (lattice)")
    ax.step(STDS, table["baseline"], where="post", marker="s", label="baseline (grid_astar)")
    body = 2 * min(RobotGeometry().half_extent)
    ax.axhline(body, color="grey", ls=":", label="body width (0.5 m)")
    ax.axhline(body + 0.1, color="grey", ls="--", lw=0.8, label="body + 5 cm each side")
    ax.set_xlabel("localizer position std (m)")
    ax.set_ylabel("narrowest gap planned through (m)")
    ax.set_title("Passable gap on 0.05 m cells (one wall, one gap)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
