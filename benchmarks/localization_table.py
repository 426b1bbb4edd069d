"""The localizers' error over whole pybullet runs, as Markdown tables (and figures of error against time).

``--regimes`` (docs/localization.md, "Error regimes"): every named regime (a set of ``--set`` overrides:
the particle filter with each weight model, the ``degraded`` preset, ``noisy`` and ``noisy_white`` levels)
runs closed loop in every scene and seed; any localizer is wrapped in a probe that records the true pose
and the estimate per control step. Per (regime, scene) and per regime over all its runs: outcomes, the
position and heading error (RMS, 95th percentile, max), the autocorrelation time of the position error
vector (the first lag at which sum_k e_k . e_(k+lag) / sum_k e_k . e_k, pooled over the runs, falls below
1/e), the jump rate (control steps at which the position error vector changes by more than
``--jump-threshold`` m, per simulated second) and the mean NEES (e^T P^-1 e with the reported 3 x 3
covariance plus 1e-6 on the diagonal; 3 for a consistent localizer, far above for an overconfident one). ``--figures DIR`` writes one figure per regime (position and
heading error against time, claimed 2-sigma, of the regime's first run):

    python benchmarks/localization_table.py --regimes pf paper_hits degraded noisy0.2 \
        --scenes scene1 scene3 office:1 --seeds 0 1 --figures docs/img

Without ``--regimes``: the particle filter's error per (scene, weight model, particle count).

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
from gridnav_bullet.run.runner import run  # noqa: E402
from gridnav_bullet.scene import Scene, load_scene  # noqa: E402
from gridnav_bullet.scene.refs import load_scene_ref  # noqa: E402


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


# --- error regimes ------------------------------------------------------------------------------------

#: regime label -> the scene overrides that select it
REGIMES: dict[str, tuple[str, ...]] = {
    "pf": ("localizer.type=particle_filter",),
    "pf_likelihood_field": ("localizer.type=particle_filter", "localizer.model=likelihood_field"),
    "paper_hits": ("localizer.type=particle_filter", "localizer.model=paper_hits"),
    "degraded": ("localizer.preset=degraded",),
    **{
        f"noisy{level}": ("localizer.type=noisy", f"localizer.level={level}")
        for level in (0.05, 0.1, 0.2, 0.3, 0.5)
    },
    "noisy0.2_jumps": ("localizer.type=noisy", "localizer.level=0.2", "localizer.jump_rate=0.05"),
    "noisy_white0.2": ("localizer.type=noisy_white", "localizer.level=0.2"),
}


class RegimeProbe:
    """Wraps any localizer for the runner and records, per control step, the truth and the estimate. The
    optional protocols (TruthAware, MapAware, ParticleSource, health) are the inner localizer's: anything
    it has is forwarded, so the runner's isinstance checks see what they would see without the probe."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.truth: list[Pose2] = []
        self.estimates: list[Estimate] = []
        self._truth_aware = hasattr(inner, "observe_truth")

    def __getattr__(self, name: str) -> Any:
        return getattr(self.__dict__["inner"], name)

    def reset(self, initial: Pose2, grid: OccupancyGrid, stamp: float = 0.0) -> None:
        self.inner.reset(initial, grid, stamp)

    def predict(self, odom: Odometry) -> None:
        self.inner.predict(odom)

    def correct(self, scan: Scan) -> None:
        self.inner.correct(scan)

    def observe_truth(self, truth: Pose2, stamp: float) -> None:
        if self._truth_aware:
            self.inner.observe_truth(truth, stamp)
        if len(self.truth) > len(self.estimates):  # reset's observe_truth(truth0, 0) and step 0's: one step
            self.truth[-1] = truth
        else:
            self.truth.append(truth)

    def estimate(self) -> Estimate:
        est = self.inner.estimate()
        if len(self.estimates) < len(self.truth):  # the step's estimate (a replan asks again)
            self.estimates.append(est)
        return est

    def series(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T, 2) position error vector (m), (T,) heading error (rad), (T,) NEES with the reported covariance."""
        n = len(self.estimates)
        truth = np.array([p.as_array() for p in self.truth[:n]]).reshape(-1, 3)
        est = np.array([e.pose.as_array() for e in self.estimates]).reshape(-1, 3)
        e = np.column_stack([est[:, :2] - truth[:, :2], wrap_angle(est[:, 2] - truth[:, 2])])
        # a cloud collapsed onto one particle claims a zero covariance: 1 mm / 1 mrad of floor keeps it finite
        cov = np.array([x.covariance for x in self.estimates]).reshape(-1, 3, 3) + np.eye(3) * 1e-6
        nees = np.einsum("ti,ti->t", e, np.linalg.solve(cov, e[:, :, None])[:, :, 0])
        std = np.array([x.position_std for x in self.estimates])
        return e, nees, std


@dataclass
class RegimeRow:
    """One regime (and scene, or all scenes) over its runs."""

    regime: str
    scene: str
    dt: float
    max_lag: int
    outcomes: Counter = field(default_factory=Counter)
    errors: list[np.ndarray] = field(default_factory=list)  # (T, 3) per run
    nees: list[np.ndarray] = field(default_factory=list)
    lag_num: np.ndarray | None = None
    lag_den: float = 0.0

    def add(self, outcome: str, e: np.ndarray, nees: np.ndarray) -> None:
        self.outcomes[outcome] += 1
        self.errors.append(e)
        self.nees.append(nees)
        num = lag_products(e[:, :2], self.max_lag)
        self.lag_num = num if self.lag_num is None else self.lag_num + num
        self.lag_den += float(np.sum(e[:, :2] ** 2))

    def correlation_time(self) -> float:
        """s: the first lag at which the pooled autocorrelation falls below 1/e (interpolated); inf if never."""
        assert self.lag_num is not None
        rho = self.lag_num / self.lag_den
        below = np.flatnonzero(rho < 1.0 / math.e)
        if below.size == 0:
            return math.inf
        k = int(below[0])
        if k == 0:
            return 0.0
        frac = (rho[k - 1] - 1.0 / math.e) / (rho[k - 1] - rho[k])
        return (k - 1 + frac) * self.dt

    def jump_rate(self, threshold: float) -> float:
        """Jumps per simulated second: steps whose position error vector changes by more than threshold (m)."""
        jumps = sum(int(np.sum(np.hypot(*np.diff(e[:, :2], axis=0).T) > threshold)) for e in self.errors)
        duration = sum(len(e) for e in self.errors) * self.dt
        return jumps / duration

    def line(self, threshold: float) -> str:
        e = np.concatenate(self.errors)
        pos = np.hypot(e[:, 0], e[:, 1])
        deg = np.degrees(np.abs(e[:, 2]))
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(self.outcomes.items()))
        tau = self.correlation_time()
        tau_text = f"> {self.max_lag * self.dt:.0f}" if math.isinf(tau) else f"{tau:.1f}"
        return (
            f"| {self.regime} | {self.scene} | {outcomes} | {math.sqrt(np.mean(pos**2)):.3f} | "
            f"{np.percentile(pos, 95):.3f} | {pos.max():.3f} | {math.sqrt(np.mean(deg**2)):.1f} | "
            f"{np.percentile(deg, 95):.1f} | {deg.max():.1f} | {tau_text} | {self.jump_rate(threshold):.3f} | "
            f"{np.concatenate(self.nees).mean():.1f} |"
        )


REGIME_HEADER = (
    "| regime | scene | outcomes | pos RMS (m) | pos p95 (m) | pos max (m) | head RMS (deg) | head p95 (deg) | "
    "head max (deg) | autocorr. time (s) | jumps / s | NEES |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|"
)


def lag_products(e: np.ndarray, max_lag: int) -> np.ndarray:
    """(max_lag + 1,) sum_k e_k . e_(k+lag) for lag = 0..max_lag of a (T, d) series (FFT, zero padded)."""
    t = e.shape[0]
    size = 1 << int(math.ceil(math.log2(2 * t)))
    f = np.fft.rfft(e, n=size, axis=0)
    full = np.fft.irfft((f * f.conj()).sum(axis=1), n=size)[: max_lag + 1]
    out = np.zeros(max_lag + 1)
    out[: min(max_lag + 1, t)] = full[: min(max_lag + 1, t)]
    return out


def run_regime(scene_ref: str, stack: str, regime: str, seed: int) -> tuple[Any, RegimeProbe]:
    scene = load_scene_ref(scene_ref, [f"stack={stack}", *REGIMES[regime]])
    probe = RegimeProbe(scene.build("localizer", seed=seed))
    result = run(scene, seed=seed, record=False, components={"localizer": probe})
    return result, probe


def regime_figure(path: Path, regime: str, title: str, dt: float, e: np.ndarray, std: np.ndarray) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(len(e)) * dt
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 4.5), sharex=True)
    ax1.plot(t, np.hypot(e[:, 0], e[:, 1]), lw=0.8, label="position error")
    ax1.plot(t, 2 * std, lw=0.8, ls="--", label="claimed 2 sigma (position)")
    ax1.set_ylabel("m")
    ax1.legend(loc="upper right", fontsize=8)
    ax2.plot(t, np.degrees(e[:, 2]), lw=0.8, color="tab:red")
    ax2.set_ylabel("heading error (deg)")
    ax2.set_xlabel("simulated time (s)")
    ax1.set_title(f"{regime}: {title}")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def regimes(args: argparse.Namespace) -> None:
    dt = 0.05  # the runner's control period at the default 20 Hz
    max_lag = int(round(args.max_lag / dt))
    print(
        f"stack {args.stack}, seeds {args.seeds}; errors over all control steps (20 Hz); a jump: the position "
        f"error vector moves more than {args.jump_threshold} m in one step"
    )
    print(REGIME_HEADER, flush=True)
    for regime in args.regimes:
        if regime not in REGIMES:
            raise SystemExit(f"unknown regime {regime!r}; available: {', '.join(REGIMES)}")
        pooled = RegimeRow(regime, "all", dt, max_lag)
        for scene_ref in args.scenes:
            row = RegimeRow(regime, scene_ref, dt, max_lag)
            for seed in args.seeds:
                result, probe = run_regime(scene_ref, args.stack, regime, seed)
                e, nees, std = probe.series()
                row.add(result.outcome, e, nees)
                pooled.add(result.outcome, e, nees)
                if args.figures and len(pooled.errors) == 1:
                    name = f"localization_{regime.replace('.', '_')}.png"
                    title = f"{scene_ref}, seed {seed}, {args.stack} stack ({result.outcome})"
                    regime_figure(Path(args.figures) / name, regime, title, dt, e, std)
            if len(args.scenes) > 1:
                print(row.line(args.jump_threshold), flush=True)
        print(pooled.line(args.jump_threshold), flush=True)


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
    ap.add_argument("--regimes", nargs="+", help=f"error regimes to measure: {', '.join(REGIMES)}")
    ap.add_argument("--jump-threshold", type=float, default=0.1, help="m per control step (--regimes)")
    ap.add_argument(
        "--max-lag", type=float, default=60.0, help="s, the longest autocorrelation lag (--regimes)"
    )
    ap.add_argument("--figures", help="folder for one error-against-time figure per regime (--regimes)")
    args = ap.parse_args()
    if args.regimes:
        regimes(args)
        return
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
