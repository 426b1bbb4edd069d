"""Issue 6: the particle filter's position and heading error over whole pybullet runs, as a Markdown table.

Every (scene, weight model, particle count, seed) is one closed-loop run (``record=False``) of the scene
with the given stack. The filter is the scene's own ``particle_filter`` built exactly as the runner builds
it (same parameters, ``scene.build("localizer", seed=...)``, i.e. the same RNG stream) and wrapped in a
probe that records the true pose the runner hands it (``observe_truth``) and the estimate it returns, per
control step; the probe's maximum error is checked against the run's own metrics. Per row: the runs'
outcomes, then the error over all control steps of all seeds pooled (RMS, 95th percentile, max; position
in m, heading in deg), the claimed 1-sigma position std (95th percentile, max), the steps flagged lost and
the particles injected.

Run:  /work/venv/bin/python benchmarks/localization_table.py [--scenes scene1 scene2 scene3 house]
          [--seeds 0 1 2] [--particles 500 1000 5000] [--models paper likelihood_field] [--stack paper]

Wall time: about 10-40 s per run on the project's 2-core machine (5000 particles and the house the
slowest).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # run from a checkout, not installed

from gridnav_bullet.geometry import Pose2, wrap_angle  # noqa: E402
from gridnav_bullet.grid import OccupancyGrid  # noqa: E402
from gridnav_bullet.interfaces import Estimate, Odometry, Scan  # noqa: E402
from gridnav_bullet.localization.particle_filter import ParticleFilter  # noqa: E402
from gridnav_bullet.runner import run  # noqa: E402
from gridnav_bullet.scene import load_scene  # noqa: E402


@dataclass
class ErrorProbe:
    """Wraps a ParticleFilter for the runner (Localizer, TruthAware, ParticleSource, MapAware, health) and
    records, per control step, the truth it is shown and the first estimate it returns after it."""

    inner: ParticleFilter
    truth: list[Pose2] = field(default_factory=list)
    estimates: list[Estimate] = field(default_factory=list)

    def reset(self, initial: Pose2, grid: OccupancyGrid, stamp: float = 0.0) -> None:
        self.inner.reset(initial, grid, stamp)

    def predict(self, odom: Odometry) -> None:
        self.inner.predict(odom)

    def correct(self, scan: Scan) -> None:
        self.inner.correct(scan)

    def estimate(self) -> Estimate:
        est = self.inner.estimate()
        if len(self.estimates) < len(self.truth):  # the step's estimate (a replan asks again)
            self.estimates.append(est)
        return est

    def observe_truth(self, truth: Pose2, stamp: float) -> None:
        if len(self.truth) > len(self.estimates):  # reset's observe_truth(truth0, 0) and step 0's: one step
            self.truth[-1] = truth
        else:
            self.truth.append(truth)

    def update_map(self, grid: OccupancyGrid) -> None:
        self.inner.update_map(grid)

    def particles(self) -> tuple[np.ndarray, np.ndarray]:
        return self.inner.particles()

    def health(self) -> dict[str, Any]:
        return self.inner.health()

    def errors(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(T,) position error (m), |heading error| (rad), claimed position std (m), lost flags."""
        n = len(self.estimates)
        truth = np.array([p.as_array() for p in self.truth[:n]]).reshape(-1, 3)
        est = np.array([e.pose.as_array() for e in self.estimates]).reshape(-1, 3)
        pos = np.hypot(est[:, 0] - truth[:, 0], est[:, 1] - truth[:, 1])
        head = np.abs(wrap_angle(truth[:, 2] - est[:, 2]))
        std = np.array([e.position_std for e in self.estimates])
        lost = np.array([e.lost for e in self.estimates], dtype=bool)
        return pos, head, std, lost


@dataclass
class Row:
    """The pooled figures of one (scene, model, N) over its seeds."""

    scene: str
    model: str
    particles: int
    outcomes: Counter = field(default_factory=Counter)
    pos: list[np.ndarray] = field(default_factory=list)
    head: list[np.ndarray] = field(default_factory=list)
    std: list[np.ndarray] = field(default_factory=list)
    lost_steps: int = 0
    injected: int = 0
    wall: float = 0.0

    def line(self) -> str:
        pos, head, std = (np.concatenate(a) for a in (self.pos, self.head, self.std))
        deg = np.degrees(head)
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(self.outcomes.items()))
        return (
            f"| {self.scene} | {self.model} | {self.particles} | {outcomes} | "
            f"{math.sqrt(np.mean(pos**2)):.3f} | {np.percentile(pos, 95):.3f} | {pos.max():.3f} | "
            f"{math.sqrt(np.mean(deg**2)):.2f} | {np.percentile(deg, 95):.2f} | {deg.max():.2f} | "
            f"{np.percentile(std, 95):.3f} | {std.max():.3f} | {self.lost_steps} | {self.injected} | "
            f"{self.wall:.0f} |"
        )


HEADER = (
    "| scene | model | N | outcomes | pos RMS (m) | pos p95 (m) | pos max (m) | head RMS (deg) | "
    "head p95 (deg) | head max (deg) | std p95 (m) | std max (m) | lost steps | injected | wall (s) |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
)


def run_one(scene_name: str, stack: str, model: str, particles: int, seed: int) -> tuple[Any, ErrorProbe]:
    scene = load_scene(
        scene_name,
        [
            f"stack={stack}",
            "localizer.type=particle_filter",
            f"localizer.model={model}",
            f"localizer.particles={particles}",
        ],
    )
    probe = ErrorProbe(scene.build("localizer", seed=seed))
    result = run(scene, seed=seed, record=False, components={"localizer": probe})
    pos, *_ = probe.errors()
    if not math.isclose(float(pos.max()), result.metrics.loc_error_max, rel_tol=1e-9, abs_tol=1e-12):
        raise RuntimeError(
            f"{scene_name} seed {seed}: the probe saw max error {pos.max()} but the run {result.metrics.loc_error_max}"
        )
    return result, probe


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=["scene1", "scene2", "scene3", "house"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--particles", nargs="+", type=int, default=[500, 1000, 5000])
    ap.add_argument("--models", nargs="+", default=["paper", "likelihood_field"])
    ap.add_argument("--stack", default="paper")
    args = ap.parse_args()
    print(
        f"stack {args.stack}, seeds {args.seeds}; errors pooled over all control steps (20 Hz) of all seeds"
    )
    print(HEADER, flush=True)
    for scene_name in args.scenes:
        for model in args.models:
            for n in args.particles:
                row = Row(scene_name, model, n)
                for seed in args.seeds:
                    t0 = time.perf_counter()
                    result, probe = run_one(scene_name, args.stack, model, n, seed)
                    row.wall += time.perf_counter() - t0
                    pos, head, std, lost = probe.errors()
                    row.outcomes[result.outcome] += 1
                    row.pos.append(pos)
                    row.head.append(head)
                    row.std.append(std)
                    row.lost_steps += int(lost.sum())
                    row.injected += int(probe.health()["injected_total"])
                print(row.line(), flush=True)


if __name__ == "__main__":
    main()
