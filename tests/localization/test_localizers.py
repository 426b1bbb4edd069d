"""What both map localizers (the EKF, localization/kalman.py, and the particle filter, its three sensor
models) pass end to end on synthesized scans of the test room (no physics): convergence from a wrong start
and tracking of the route, unmapped obstacles, a standing robot that converges and then keeps a steady
estimate behind the update gate, the shared ROS maps, the Localizer protocols, bit-identical replays and
one BadInput naming the field per bad parameter. Each case keeps its localizer's own bounds (measured in
docs/localization.md); what only one localizer does is in test_kalman.py and test_particle_filter.py."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from helpers.localizer_room import (
    RESOLUTION,
    ROOM_RECTS,
    ROUTE,
    drifting_odometry,
    errors,
    lidar,
    room,
    roomiest_free_pose,
    route_poses,
)
from helpers.localizers import STATIC_TRUTH, STILL, make_ekf, make_pf, run_route, static_robot
from helpers.shared import shared_map_yamls

from gridnav_bullet import registry
from gridnav_bullet.errors import BadInput
from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import load_ros_map, rasterize_rects
from gridnav_bullet.interfaces import ComponentContext, Estimate, Localizer, MapAware, ParticleSource

# --- convergence and tracking on the route -------------------------------------------------------------------


def _ekf_update_share(kf: Any) -> None:
    h = kf.health()
    # the update gate skips about half the scans (0.05 m per scan, update_min_d 0.1 m); none rejected
    assert 0.3 < h["updates"] / (h["updates"] + h["skipped"]) < 0.7 and h["rejected"] == 0


def _pf_nothing_injected(pf: Any) -> None:
    # ordinary scan changes are no divergence: nothing is injected (before the dead band: every run did)
    assert pf.health()["injected_total"] == 0


#: (make, (position bound (m), heading bound (rad)), health check). Measured (4 seeds, the start told
#: 0.25 m / 0.1 rad off, docs/localization.md): EKF max position error after the first 3 s of the route
#: 0.046-0.050 m, heading <= 1.5 deg; particle filter (500 particles) 0.046-0.064 m (paper) and
#: 0.031-0.036 m (likelihood_field), heading <= 1.3 deg; paper_hits (the coarse hit count) 0.142-0.163 m
#: (mean 0.079-0.091 m), heading <= 3.2 deg.
TRACKING = [
    pytest.param(make_ekf, (0.08, math.radians(3.0)), _ekf_update_share, id="ekf"),
    pytest.param(
        lambda: make_pf(7, model="paper", particles=500),
        (0.10, math.radians(3.0)),
        _pf_nothing_injected,
        id="pf-paper",
    ),
    pytest.param(
        lambda: make_pf(7, model="likelihood_field", particles=500),
        (0.06, math.radians(2.0)),
        _pf_nothing_injected,
        id="pf-likelihood_field",
    ),
    pytest.param(
        lambda: make_pf(7, model="paper_hits", particles=500),
        (0.25, math.radians(6.0)),
        _pf_nothing_injected,
        id="pf-paper_hits",
    ),
]


@pytest.mark.parametrize(("make", "bound", "check_health"), TRACKING)
def test_converges_from_a_wrong_start_and_tracks_the_route(
    make: Callable[[], Localizer], bound: tuple[float, float], check_health: Callable[[Any], None]
) -> None:
    # told a start 0.25 m and 0.1 rad off the truth (the particles spread 0.3 m / 0.15 rad)
    loc = make()
    trace = run_route(loc, seed=3, start_error=Pose2(0.2, -0.15, 0.1)).trace
    after = trace[60:]  # 3 s: 30 scans
    assert after[:, 0].max() < bound[0]
    assert after[:, 1].max() < bound[1]
    assert not trace[:, 2].any()
    check_health(loc)
    # the odometry alone ends 0.8 m off (test_localizer_room.py); the localizer stays within the bound
    assert trace[-1, 0] < bound[0]


# measured (3 seeds, particle filter): max 0.072-0.082 m (paper), 0.063-0.067 m (likelihood_field)
UNMAPPED = [
    pytest.param(make_ekf, 0.1, lambda kf: None, id="ekf"),
    pytest.param(lambda: make_pf(7, model="paper", particles=500), 0.12, _pf_nothing_injected, id="pf-paper"),
    pytest.param(
        lambda: make_pf(7, model="likelihood_field", particles=500),
        0.12,
        _pf_nothing_injected,
        id="pf-likelihood_field",
    ),
]


@pytest.mark.parametrize(("make", "bound", "check_health"), UNMAPPED)
def test_unmapped_obstacles_do_not_lose_the_robot(
    make: Callable[[], Localizer], bound: float, check_health: Callable[[Any], None]
) -> None:
    # two boxes the map does not hold, 0.4 m beside the route: up to a third of the beams hit them
    world = rasterize_rects(
        [*ROOM_RECTS, (3.0, 0.3, 3.5, 0.6), (0.5, 2.0, 1.0, 2.6)], RESOLUTION, (0, 0, 8, 6)
    )
    loc = make()
    trace = run_route(loc, seed=3, start_error=Pose2(0.0, 0.0, 0.0), world=world).trace
    assert not trace[:, 2].any()
    assert trace[60:, 0].max() < bound
    # a third of the beams on unmapped boxes is no divergence either
    check_health(loc)


# --- a standing robot behind the update gate ----------------------------------------------------------------


def _ekf_gate(kf: Any, initial_std: float, estimates: list[Estimate], scans: int) -> int:
    assert estimates[-1].position_std < 0.3 * initial_std
    h = kf.health()
    # settle_updates scans update; then the gate stays closed: the robot does not move and the scan fits
    assert h["updates"] == kf.params.settle_updates and h["skipped"] == scans - h["updates"]
    return h["updates"] - 1


def _pf_gate(pf: Any, initial_std: float, estimates: list[Estimate], scans: int) -> int:
    # the odometry never moves, so scans update the filter for settle_updates scans and then until it
    # claims at most update_max_std
    h = pf.health()
    assert pf.params.settle_updates <= h["corrections"] < scans and h["skipped"] == scans - h["corrections"]
    last = h["corrections"] - 1
    assert estimates[last].position_std <= pf.params.update_max_std
    return last


#: (make, told pose, scans, (position bound (m), heading bound (rad)), the gate's checks -> the index of
#: the last update's estimate)
STATIC = [
    pytest.param(make_ekf, Pose2(6.1, 2.1, 2.55), 20, (0.04, math.radians(1.5)), _ekf_gate, id="ekf"),
    pytest.param(
        lambda: make_pf(1, particles=1000),
        Pose2(6.2, 2.0, 2.6),
        40,
        (0.08, math.radians(3.0)),
        _pf_gate,
        id="pf",
    ),
]


@pytest.mark.parametrize(("make", "told", "scans", "bound", "check_gate"), STATIC)
def test_static_robot_converges_then_keeps_a_steady_estimate(
    make: Callable[[], Localizer], told: Pose2, scans: int, bound: tuple[float, float], check_gate
) -> None:
    loc = make()
    initial_std, estimates = static_robot(loc, told, STATIC_TRUTH, scans)
    position, heading = errors(estimates[-1].pose, STATIC_TRUTH)
    assert position < bound[0] and heading < bound[1]
    last = check_gate(loc, initial_std, estimates, scans)
    # after the last update the estimate stays as it is, scan after scan
    for e in estimates[last + 1 :]:
        assert e.pose == estimates[last].pose
        np.testing.assert_array_equal(e.covariance, estimates[last].covariance)


# --- the shared ROS maps --------------------------------------------------------------------------------------

#: (make, the start's error, scans, (position bound (m), heading bound (rad)))
REAL_MAPS = [
    pytest.param(make_ekf, Pose2(0.1, -0.1, 0.05), 15, (0.06, math.radians(2.0)), id="ekf"),
    pytest.param(
        lambda: make_pf(2, particles=1000), Pose2(0.15, -0.15, 0.1), 30, (0.1, math.radians(3.0)), id="pf"
    ),
]


@pytest.mark.parametrize("yaml_path", shared_map_yamls(), ids=lambda p: p.parent.name)
@pytest.mark.parametrize(("make", "start_error", "scans", "bound"), REAL_MAPS)
def test_converges_on_real_ros_maps(make, start_error: Pose2, scans: int, bound, yaml_path) -> None:
    """On the shared ROS maps (binarized as the refined map would be), from the roomiest known-free cell."""
    grid = load_ros_map(yaml_path).binary()
    truth = roomiest_free_pose(grid, 0.7)
    rng = np.random.default_rng(6)
    loc = make()
    loc.reset(truth.compose(start_error), grid)
    for k in range(scans):
        loc.predict(STILL)
        loc.correct(lidar(grid, truth, 0.1 * k, rng))
    position, heading = errors(loc.estimate().pose, truth)
    assert position < bound[0] and heading < bound[1]
    assert not loc.estimate().lost


# --- the protocols ----------------------------------------------------------------------------------------------


def _ekf_reset_state(kf: Any, e: Estimate) -> None:
    np.testing.assert_allclose(np.sqrt(np.diag(e.covariance)), kf.params.init_std)
    assert "ekf" in registry.names("localizer")


def _pf_reset_state(pf: Any, e: Estimate) -> None:
    # the 0.3 m initial spread: all but its 3-sigma tail (about 0.3 %) lies within the 1 m mode radius
    assert pf.health()["corrections"] == 0 and 0.99 < pf.health()["mode_weight"] < 1.0


#: (make, a ParticleSource?, the checks of the estimate right after a reset)
PROTOCOLS = [
    pytest.param(make_ekf, False, _ekf_reset_state, id="ekf"),
    pytest.param(lambda: make_pf(0), True, _pf_reset_state, id="pf"),
]


@pytest.mark.parametrize(("make", "particles", "check_reset"), PROTOCOLS)
def test_implements_the_localizer_and_map_aware_protocols(make, particles: bool, check_reset) -> None:
    loc = make()
    assert isinstance(loc, Localizer) and isinstance(loc, MapAware)
    assert isinstance(loc, ParticleSource) == particles
    with pytest.raises(RuntimeError, match="reset"):
        loc.estimate()
    loc.reset(Pose2(1.0, 1.0, 0.0), room(), stamp=2.5)
    e = loc.estimate()
    assert e.stamp == 2.5 and e.covariance.shape == (3, 3) and not e.lost
    check_reset(loc, e)


# --- determinism ------------------------------------------------------------------------------------------------

#: (the registry entry, control steps of the route, the start's error (None: the true start), whether the
#: localizer draws from its rng: then another seed gives another trace, else it draws nothing)
REPLAYS = [
    pytest.param({"type": "ekf"}, 120, Pose2(0.1, 0.05, 0.03), False, id="ekf"),
    pytest.param(
        {"type": "particle_filter", "particles": 400, "model": "likelihood_field"}, 80, None, True, id="pf"
    ),
]


def _replay(entry: dict, steps: int, start_error: Pose2 | None, seed: int) -> tuple[np.ndarray, bool]:
    """The estimates (x, y, theta and the covariance, one row per step) on the first ``steps`` steps of
    the route, the localizer's rng seeded ``seed``; and whether that rng was drawn from."""
    grid, truth = room(), route_poses(ROUTE)[:steps]
    data_rng = np.random.default_rng(42)
    odom = drifting_odometry(truth, data_rng)
    scans = [lidar(grid, p, o.stamp, data_rng) for p, o in zip(truth, odom, strict=True)]
    ctx = ComponentContext(rng=np.random.default_rng(seed))
    loc = registry.create("localizer", entry, ctx)
    state = ctx.rng.bit_generator.state
    loc.reset(truth[0] if start_error is None else truth[0].compose(start_error), grid)
    rows = []
    for k, (o, s) in enumerate(zip(odom, scans, strict=True)):
        loc.predict(o)
        if k % 2 == 0:
            loc.correct(s)
        e = loc.estimate()
        rows.append([e.pose.x, e.pose.y, e.pose.theta, *e.covariance.ravel()])
    return np.array(rows), ctx.rng.bit_generator.state != state


@pytest.mark.parametrize(("entry", "steps", "start_error", "draws"), REPLAYS)
def test_same_inputs_give_bit_identical_estimates(
    entry: dict, steps: int, start_error: Pose2 | None, draws: bool
) -> None:
    (first, drew_first), (second, drew_second) = (_replay(entry, steps, start_error, 9) for _ in range(2))
    np.testing.assert_array_equal(first, second)
    if draws:
        other, _ = _replay(entry, steps, start_error, 10)
        assert not np.array_equal(first, other)
    else:
        assert not drew_first and not drew_second


# --- bad parameters ---------------------------------------------------------------------------------------------

BAD_PARAMETERS = [
    ("ekf", {"init_std": [0.1, 0.0, 0.1]}, "localizer.init_std"),
    ("ekf", {"motion": {"alpha2": -1.0}}, "localizer.motion.alpha2"),
    ("ekf", {"match": {"fine_step": 0.0}}, "localizer.match.fine_step"),
    ("ekf", {"match": {"reach_max": 0.01}}, "localizer.match.reach_max"),
    ("ekf", {"surface_scale": 0.0}, "localizer.surface_scale"),
    ("ekf", {"map_bias_length": -1.0}, "localizer.map_bias_length"),
    ("ekf", {"flat_share": 1.0}, "localizer.flat_share"),
    ("ekf", {"gate_probability": 1.0}, "localizer.gate_probability"),
    ("ekf", {"lost_distance": 0.0}, "localizer.lost_distance"),
    ("ekf", {"lost_after": 0}, "localizer.lost_after"),
    ("ekf", {"update_min_d": -0.1}, "localizer.update_min_d"),
    ("ekf", {"update_min_a": -0.1}, "localizer.update_min_a"),
    ("ekf", {"settle_updates": -1}, "localizer.settle_updates"),
    ("ekf", {"surfce_scale": 0.1}, "localizer.surfce_scale"),
    ("ekf", {"lost_after": 2.5}, "localizer.lost_after"),
    ("particle_filter", {"particles": 0}, "localizer.particles"),
    ("particle_filter", {"motion": {"alpha3": -0.1}}, "localizer.motion.alpha3"),
    ("particle_filter", {"model": "chamfer"}, "localizer.model"),
    ("particle_filter", {"resampler": "wheel"}, "localizer.resampler"),
    ("particle_filter", {"init_std": [0.1, -0.1, 0.1]}, "localizer.init_std"),
    ("particle_filter", {"paper_floor": 0.0}, "localizer.paper_floor"),
    ("particle_filter", {"resample_threshold": 1.5}, "localizer.resample_threshold"),
    ("particle_filter", {"alpha_slow": 0.5, "alpha_fast": 0.1}, "localizer.alpha_slow"),
    ("particle_filter", {"partcles": 10}, "localizer.partcles"),
    ("particle_filter", {"injection_ratio": 1.5}, "localizer.injection_ratio"),
    ("particle_filter", {"mode_cell": 0.0}, "localizer.mode_cell"),
    ("particle_filter", {"mode_radius": -1.0}, "localizer.mode_radius"),
    ("particle_filter", {"update_min_d": -0.1}, "localizer.update_min_d"),
    ("particle_filter", {"update_min_a": -0.1}, "localizer.update_min_a"),
    ("particle_filter", {"update_max_std": -0.1}, "localizer.update_max_std"),
    ("particle_filter", {"settle_updates": -1}, "localizer.settle_updates"),
]


@pytest.mark.parametrize(
    ("kind", "params", "field"),
    BAD_PARAMETERS,
    ids=[f"{k}-{f.removeprefix('localizer.')}" for k, _, f in BAD_PARAMETERS],
)
def test_bad_parameters_raise_bad_input_naming_the_field(kind: str, params: dict, field: str) -> None:
    ctx = ComponentContext(rng=np.random.default_rng(0))
    with pytest.raises(BadInput) as info:
        registry.create("localizer", {"type": kind, **params}, ctx, source="scene.yaml")
    assert info.value.field == field and info.value.source == "scene.yaml"
