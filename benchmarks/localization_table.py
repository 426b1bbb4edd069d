"""The particle filter's position and heading error over whole pybullet runs, as a Markdown table.

Every (scene, weight model, particle count, seed) is one closed-loop run (``record=False``) of the scene
with the given stack. The filter is the scene's own ``particle_filter`` built exactly as the runner builds
it (same parameters, ``scene.build("localizer", seed=...)``, i.e. the same RNG stream) and wrapped in a
probe that records the true pose the runner hands it (``observe_truth``) and the estimate it returns, per
control step; the probe's maximum error is checked against the run's own metrics. Per row: the runs'
outcomes, then the error over all control steps of all seeds pooled (RMS, 95th percentile, max; position
in m, heading in deg), the claimed 1-sigma position std (95th percentile, max), the steps flagged lost and
the particles injected.

Run:  python benchmarks/localization_table.py [--scenes scene1 scene2 scene3 house]
          [--seeds 0 1 2] [--particles 500 1000 5000] [--models paper likelihood_field] [--stack paper]

With ``--costs`` it prints instead, per (scene, filter variant): outcomes, the position error (mean, p95,
max), the time to goal, the filter's CPU per call of correct / estimate / predict (time.process_time
around every call the runner makes, in us) and the filter's CPU per simulated second (ms, all its calls:
predict, correct, estimate, health). The variants run interleaved per seed in one process:
``--baseline REF`` adds the filter of git revision REF (its ``gridnav_bullet`` package exported to a
temporary directory under another name, built with the same parameters and RNG stream), and every
``--variant LABEL:key=value,key=value`` the current filter with those ``localizer.*`` overrides (LABEL
``new`` with no overrides is always run).

    python benchmarks/localization_table.py --costs --baseline aafcd0b \
        --scenes scene1 scene2 scene3 house warehouse --seeds 0 1 2 --particles 1000 --models paper

Wall time: about 10-40 s per run on the project's 2-core machine (5000 particles and the house the
slowest).
"""

from __future__ import annotations

import argparse
import importlib
import math
import subprocess
import sys
import tempfile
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
from gridnav_bullet.scene import Scene, load_scene  # noqa: E402


@dataclass
class ErrorProbe:
    """Wraps a ParticleFilter for the runner (Localizer, TruthAware, ParticleSource, MapAware, health) and
    records, per control step, the truth it is shown and the first estimate it returns after it."""

    inner: ParticleFilter
    truth: list[Pose2] = field(default_factory=list)
    estimates: list[Estimate] = field(default_factory=list)
    #: CPU seconds (time.process_time) and number of calls per method, reset excluded
    cpu: Counter = field(default_factory=Counter)
    calls: Counter = field(default_factory=Counter)

    def _timed(self, name: str, fn: Any, *args: Any) -> Any:
        t0 = time.process_time()
        out = fn(*args)
        self.cpu[name] += time.process_time() - t0
        self.calls[name] += 1
        return out

    def reset(self, initial: Pose2, grid: OccupancyGrid, stamp: float = 0.0) -> None:
        self.inner.reset(initial, grid, stamp)

    def predict(self, odom: Odometry) -> None:
        self._timed("predict", self.inner.predict, odom)

    def correct(self, scan: Scan) -> None:
        self._timed("correct", self.inner.correct, scan)

    def estimate(self) -> Estimate:
        est = self._timed("estimate", self.inner.estimate)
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
        return self._timed("health", self.inner.health)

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


def run_one(
    scene_name: str,
    stack: str,
    model: str,
    particles: int,
    seed: int,
    overrides: tuple[str, ...] = (),
    factory: Any = None,
) -> tuple[Any, ErrorProbe]:
    """One closed-loop run; ``factory`` (params, ctx) -> filter replaces the registry's (a baseline)."""
    scene = load_scene(
        scene_name,
        [
            f"stack={stack}",
            "localizer.type=particle_filter",
            f"localizer.model={model}",
            f"localizer.particles={particles}",
            *overrides,
        ],
    )
    probe = ErrorProbe(build_filter(scene, seed, factory))
    result = run(scene, seed=seed, record=False, components={"localizer": probe})
    pos, *_ = probe.errors()
    if not math.isclose(float(pos.max()), result.metrics.loc_error_max, rel_tol=1e-9, abs_tol=1e-12):
        raise RuntimeError(
            f"{scene_name} seed {seed}: the probe saw max error {pos.max()} but the run {result.metrics.loc_error_max}"
        )
    return result, probe


def build_filter(scene: Scene, seed: int, factory: Any) -> Any:
    if factory is None:
        return scene.build("localizer", seed=seed)
    params = {k: v for k, v in scene.component("localizer").items() if k != "type"}
    return factory(params, scene.context("localizer", seed=seed))


def baseline_factory(ref: str, workdir: Path) -> Any:
    """make_particle_filter of git revision ``ref``: its gridnav_bullet package exported into ``workdir``
    as the package ``gridnav_bullet_<ref>``, with the contracts (geometry, grid, interfaces, registry,
    errors) aliased to the current ones so its Pose2 and Estimate are the runner's classes (the
    localization modules import them relatively)."""
    name = "gridnav_bullet_" + "".join(c if c.isalnum() else "_" for c in ref)
    archive = subprocess.run(
        ["git", "-C", str(REPO), "archive", ref, "gridnav_bullet"], check=True, capture_output=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(workdir)], input=archive, check=True)
    (workdir / "gridnav_bullet").rename(workdir / name)
    sys.path.insert(0, str(workdir))
    importlib.import_module(name)
    for contract in ("errors", "geometry", "grid", "interfaces", "registry"):
        sys.modules[f"{name}.{contract}"] = importlib.import_module(f"gridnav_bullet.{contract}")
    return importlib.import_module(f"{name}.localization.particle_filter").make_particle_filter


@dataclass
class CostRow:
    """One (scene, filter variant) over its seeds: accuracy and the filter's CPU."""

    scene: str
    label: str
    outcomes: Counter = field(default_factory=Counter)
    pos: list[np.ndarray] = field(default_factory=list)
    goal_times: list[float] = field(default_factory=list)
    sim_time: float = 0.0
    cpu: Counter = field(default_factory=Counter)
    calls: Counter = field(default_factory=Counter)
    updates: int = 0  # corrections that updated the filter (health()["corrections"]; all, for a baseline)

    def add(self, result: Any, probe: ErrorProbe) -> None:
        self.outcomes[result.outcome] += 1
        self.pos.append(probe.errors()[0])
        if result.reached:
            self.goal_times.append(result.metrics.sim_time)
        self.sim_time += result.metrics.sim_time
        self.cpu.update(probe.cpu)
        self.calls.update(probe.calls)
        self.updates += int(probe.inner.health()["corrections"])

    def per_call_us(self, name: str) -> str:
        n = self.calls[name]
        return f"{1e6 * self.cpu[name] / n:.0f} ({n})" if n else "-"

    def line(self) -> str:
        pos = np.concatenate(self.pos)
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(self.outcomes.items()))
        goal = f"{np.mean(self.goal_times):.1f}" if self.goal_times else "-"
        per_sim_s = 1e3 * sum(self.cpu.values()) / self.sim_time
        return (
            f"| {self.scene} | {self.label} | {outcomes} | {pos.mean():.3f} | {np.percentile(pos, 95):.3f} | "
            f"{pos.max():.3f} | {goal} | {self.updates} / {self.calls['correct']} | "
            f"{self.per_call_us('correct')} | {self.per_call_us('estimate')} | "
            f"{self.per_call_us('predict')} | {per_sim_s:.2f} |"
        )


COST_HEADER = (
    "| scene | filter | outcomes | pos mean (m) | pos p95 (m) | pos max (m) | time to goal (s) | "
    "updates / scans | correct us (calls) | estimate us (calls) | predict us (calls) | PF CPU ms / sim s |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|"
)


def costs(args: argparse.Namespace) -> None:
    """The --costs table: every variant interleaved per seed, in one process."""
    variants: list[tuple[str, tuple[str, ...], Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        if args.baseline:
            variants.append((args.baseline, (), baseline_factory(args.baseline, Path(tmp))))
        variants.append(("new", (), None))
        for spec in args.variant:
            label, _, sets = spec.partition(":")
            variants.append((label, tuple(f"localizer.{kv}" for kv in sets.split(",") if kv), None))
        print(f"stack {args.stack}, seeds {args.seeds}; errors pooled over all control steps (20 Hz)")
        print(COST_HEADER, flush=True)
        for scene_name in args.scenes:
            for model in args.models:
                for n in args.particles:
                    rows = {label: CostRow(scene_name, f"{label} {model} {n}") for label, _, _ in variants}
                    for seed in args.seeds:
                        for label, overrides, factory in variants:
                            result, probe = run_one(
                                scene_name, args.stack, model, n, seed, overrides, factory
                            )
                            rows[label].add(result, probe)
                    for row in rows.values():
                        print(row.line(), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=["scene1", "scene2", "scene3", "house"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--particles", nargs="+", type=int, default=[500, 1000, 5000])
    ap.add_argument("--models", nargs="+", default=["paper", "likelihood_field"])
    ap.add_argument("--stack", default="paper")
    ap.add_argument("--costs", action="store_true", help="accuracy and CPU per call, variants interleaved")
    ap.add_argument("--baseline", help="git revision whose filter runs as a baseline (with --costs)")
    ap.add_argument(
        "--variant", action="append", default=[], help="LABEL:key=value,... localizer overrides (--costs)"
    )
    args = ap.parse_args()
    if args.costs:
        costs(args)
        return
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
