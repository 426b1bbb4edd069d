"""The error models of the ``noisy`` (correlated) and ``noisy_white`` (earlier) localizers, checked on long
simulated runs of the error process alone (no physics): size, autocorrelation, jumps, reported covariance."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gridnav_bullet import registry
from gridnav_bullet.errors import BadInput
from gridnav_bullet.geometry import Pose2, wrap_angle
from gridnav_bullet.interfaces import ComponentContext
from gridnav_bullet.scene import build_scene

TRUTH = Pose2(2.0, -1.0, 0.4)


@dataclass(frozen=True)
class ErrorRun:
    """errors: (n, 3) estimate minus truth (x, y m; heading rad); nees: (n,) e^T P^-1 e with the reported
    covariance; jumps: the localizer's jump counter at the end; dt: s between estimates."""

    errors: np.ndarray
    nees: np.ndarray
    jumps: int
    dt: float

    @property
    def position(self) -> np.ndarray:
        return np.hypot(self.errors[:, 0], self.errors[:, 1])

    def rms(self, column: int | None = None) -> float:
        if column is None:
            return float(np.sqrt(np.mean(self.position**2)))
        return float(np.sqrt(np.mean(self.errors[:, column] ** 2)))

    def autocorrelation(self, lag_s: float, column: int = 0) -> float:
        lag = int(round(lag_s / self.dt))
        x = self.errors[:, column]
        return float(np.mean(x[:-lag] * x[lag:]) / np.mean(x * x))


def simulate(params: Mapping[str, Any], steps: int, dt: float, seed: int = 0) -> ErrorRun:
    """Drive a localizer built from ``params`` (a scene's localizer entry) with a fixed true pose."""
    loc = registry.create("localizer", params, ComponentContext(np.random.default_rng(seed)))
    loc.reset(TRUTH, None, 0.0)  # the error models never look at the map
    errors = np.empty((steps, 3))
    nees = np.empty(steps)
    for k in range(steps):
        loc.observe_truth(TRUTH, (k + 1) * dt)
        est = loc.estimate()
        e = np.array(
            [est.pose.x - TRUTH.x, est.pose.y - TRUTH.y, float(wrap_angle(est.pose.theta - TRUTH.theta))]
        )
        errors[k] = e
        nees[k] = e @ np.linalg.solve(est.covariance, e)
    return ErrorRun(errors, nees, getattr(loc, "jumps", 0), dt)


# 10,000 s of error at 4 Hz (the discretization is exact for any step; 20 Hz is checked separately)
LONG = {"steps": 40_000, "dt": 0.25}


@pytest.mark.parametrize(
    "params",
    [
        {"level": 0.1},
        {"level": 0.3, "tau": 2.0},
        {"level": 0.2, "jump_rate": 0.05},
        {"level": 0.5, "jitter": 0.3, "heading": 0.5},
    ],
    ids=["0.1", "0.3-tau2", "0.2-jumps", "0.5-jitter"],
)
def test_correlated_rms_is_the_level(params: dict[str, Any]) -> None:
    run = simulate({"type": "noisy", **params}, **LONG)
    level = params["level"]
    assert run.rms() == pytest.approx(level, rel=0.10)
    assert run.rms(2) == pytest.approx(params.get("heading", 1.0) * level, rel=0.10)


@pytest.mark.parametrize("tau", [5.0, 2.0])
def test_correlated_autocorrelation_at_tau_is_one_over_e(tau: float) -> None:
    run = simulate({"type": "noisy", "level": 0.2, "tau": tau}, **LONG)
    expected = (1.0 - 0.1**2) / math.e  # the default jitter's 1 % of the variance is white
    for column in (0, 1, 2):
        assert run.autocorrelation(tau, column) == pytest.approx(expected, abs=0.05)
    # and it is a correlated process: consecutive 20 Hz errors are almost the same
    fast = simulate({"type": "noisy", "level": 0.2, "tau": tau}, steps=4000, dt=0.05)
    assert fast.autocorrelation(0.05) > 0.95


def test_correlated_discretization_does_not_depend_on_the_step() -> None:
    """The exact discretization: 20 Hz and 4 Hz steps give the same size and correlation time."""
    coarse = simulate({"type": "noisy", "level": 0.2}, **LONG)
    fine = simulate({"type": "noisy", "level": 0.2}, steps=100_000, dt=0.05, seed=1)
    assert fine.rms() == pytest.approx(coarse.rms(), rel=0.1)
    assert fine.autocorrelation(5.0) == pytest.approx(coarse.autocorrelation(5.0), abs=0.06)


@pytest.mark.parametrize("params", [{"level": 0.2}, {"level": 0.3, "jump_rate": 0.05, "jitter": 0.2}])
def test_correlated_reported_covariance_is_consistent(params: dict[str, Any]) -> None:
    """NEES (3 dof) averages 3 and lies below the chi-square 95 % point (7.81) about 95 % of the time."""
    run = simulate({"type": "noisy", **params}, **LONG)
    assert run.nees.mean() == pytest.approx(3.0, rel=0.1)
    assert np.mean(run.nees < 7.815) == pytest.approx(0.95, abs=0.02 if "jump_rate" not in params else 0.04)


def test_correlated_jumps_come_at_the_configured_rate() -> None:
    rate, size, level = 0.05, 2.0, 0.2
    run = simulate({"type": "noisy", "level": level, "jump_rate": rate, "jump_size": size}, **LONG)
    duration = LONG["steps"] * LONG["dt"]
    expected = rate * duration  # 500; Poisson std 22
    assert abs(run.jumps - expected) < 4 * math.sqrt(expected)
    # the jumps are visible in the estimates: a step of 0.4 m against 4 Hz increments of a few cm
    steps = np.hypot(np.diff(run.errors[:, 0]), np.diff(run.errors[:, 1]))
    seen = int(np.sum(steps > 0.5 * size * level))
    assert abs(seen - run.jumps) <= 0.02 * run.jumps
    # without a rate there are none
    assert simulate({"type": "noisy", "level": level}, steps=4000, dt=0.25).jumps == 0


def test_correlated_runs_are_deterministic_from_the_seed() -> None:
    params = {"type": "noisy", "level": 0.2, "jump_rate": 0.05}
    a, b = simulate(params, 2000, 0.05, seed=3), simulate(params, 2000, 0.05, seed=3)
    c = simulate(params, 2000, 0.05, seed=4)
    assert np.array_equal(a.errors, b.errors)
    assert not np.array_equal(a.errors, c.errors)


def test_correlated_zero_level_is_the_truth() -> None:
    run = simulate({"type": "noisy", "level": 0.0, "jump_rate": 0.1, "jump_size": 1.0}, 200, 0.05)
    assert np.all(run.errors == 0.0)


@pytest.mark.parametrize(
    ("key", "value", "field"),
    [
        ("tau", 0.0, "localizer.tau"),
        ("jitter", 1.5, "localizer.jitter"),
        ("jump_rate", 1.0, "localizer.jump_rate"),  # 1/s of 2-level jumps over 5 s: 10 level^2
        ("levle", 0.1, "localizer.levle"),
    ],
)
def test_correlated_bad_parameters_name_the_field(key: str, value: float, field: str) -> None:
    doc = {
        "name": "t",
        "world": {"bounds": [0, 0, 4, 4]},
        "start": [1, 1, 0],
        "goal": [3, 3],
        "localizer": {"type": "noisy", key: value},
    }
    with pytest.raises(BadInput) as exc:
        build_scene(doc, source="t.yaml", base_dir=Path("."))
    assert exc.value.field == field


# --- the earlier model, kept as noisy_white ------------------------------------------------------------


def test_white_model_reproduces_the_earlier_noisy_bit_for_bit() -> None:
    """The first estimates of seed 7 at level 0.2, as the earlier ``noisy`` gave them."""
    loc = registry.create(
        "localizer", {"type": "noisy_white", "level": 0.2}, ComponentContext(np.random.default_rng(7))
    )
    loc.reset(Pose2(1.0, 2.0, 0.3), None, 0.0)
    got = []
    for k in range(3):
        loc.observe_truth(Pose2(1.0, 2.0, 0.3), k * 0.05)
        e = loc.estimate()
        got.append((float(e.pose.x), float(e.pose.y), e.pose.theta))
    assert got == [
        (1.029874553750847, 1.9725862144637782, 0.22875265289941815),
        (1.1238547767251816, 1.9286054570786113, 0.25305171169079665),
        (0.9077396489234275, 1.9828811627927412, 0.363028227764183),
    ]


def test_white_model_figures() -> None:
    """What a ``noisy_white`` level means (docs/localization.md): mean position error about 0.97 L, RMS
    about 1.08 L, consecutive 20 Hz x errors correlated by only about 0.56, consecutive estimates about
    0.89 L apart (half the variance is white jitter), reported covariance consistent (NEES about 3)."""
    level = 0.2
    run = simulate({"type": "noisy_white", "level": level}, steps=40_000, dt=0.05)
    assert run.position.mean() == pytest.approx(0.97 * level, rel=0.05)
    assert run.rms() == pytest.approx(1.08 * level, rel=0.05)
    assert run.autocorrelation(0.05) == pytest.approx(0.56, abs=0.04)
    steps = np.hypot(np.diff(run.errors[:, 0]), np.diff(run.errors[:, 1]))
    assert steps.mean() == pytest.approx(0.89 * level, rel=0.05)
    assert run.nees.mean() == pytest.approx(3.0, rel=0.1)
