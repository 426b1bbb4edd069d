"""The particle filter end to end on synthesized scans (no physics): convergence and tracking, the
teleported robot, resampling, determinism, the occupied-particle rule and bad parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import shared_map_yamls
from test_particle_filter_scenes import (
    RESOLUTION,
    ROOM_RECTS,
    ROUTE,
    drifting_odometry,
    drive,
    errors,
    lidar,
    room,
    roomiest_free_pose,
)

from gridnav_bullet import registry
from gridnav_bullet.errors import BadInput
from gridnav_bullet.geometry import Pose2
from gridnav_bullet.grid import OccupancyGrid, load_ros_map, rasterize_rects
from gridnav_bullet.interfaces import ComponentContext, Localizer, Odometry, ParticleSource
from gridnav_bullet.localization.particle_filter import ParticleFilter, make_particle_filter

#: Measured bounds (docs/localization.md, 4 seeds each, 500 particles): max position error after the
#: first 3 s of the route was 0.046-0.064 m (paper) and 0.031-0.036 m (likelihood_field); heading <= 1.3 deg;
#: paper_hits (the coarse hit count) 0.142-0.163 m (mean 0.079-0.091 m), heading <= 3.2 deg.
TRACKING_BOUND = {
    "paper": (0.10, math.radians(3.0)),
    "likelihood_field": (0.06, math.radians(2.0)),
    "paper_hits": (0.25, math.radians(6.0)),
}


def make(seed: int, **params: object) -> ParticleFilter:
    pf = make_particle_filter(dict(params), ComponentContext(rng=np.random.default_rng(seed)))
    assert isinstance(pf, ParticleFilter)
    return pf


def run_route(
    pf: ParticleFilter, seed: int, start_error: Pose2, world: OccupancyGrid | None = None
) -> np.ndarray:
    """Drive ROUTE with drifting odometry, the filter told a start off by start_error (in the start's
    frame) and given room() as its map; the scans see ``world`` (default: the same room). Returns (T, 3)
    [position error (m), heading error (rad), lost]."""
    grid, truth = room(), drive(ROUTE)
    world = world if world is not None else grid
    rng = np.random.default_rng(seed)
    odom = drifting_odometry(truth, rng)
    pf.reset(truth[0].compose(start_error), grid)
    out = []
    for k, (pose, o) in enumerate(zip(truth, odom, strict=True)):
        pf.predict(o)
        if k % 2 == 0:
            pf.correct(lidar(world, pose, o.stamp, rng))
        e = pf.estimate()
        out.append([*errors(e.pose, pose), float(e.lost)])
    return np.array(out)


@pytest.mark.parametrize("model", ["paper", "likelihood_field", "paper_hits"])
def test_converges_from_the_start_spread_and_tracks_the_route(model: str) -> None:
    # the filter is told a start 0.25 m and 0.1 rad off the truth; its particles spread 0.3 m / 0.15 rad
    pf = make(7, model=model, particles=500)
    trace = run_route(pf, seed=3, start_error=Pose2(0.2, -0.15, 0.1))
    pos_bound, heading_bound = TRACKING_BOUND[model]
    after = trace[60:]  # 3 s: 30 scans
    assert after[:, 0].max() < pos_bound
    assert after[:, 1].max() < heading_bound
    assert not trace[:, 2].any()
    # ordinary scan changes are no divergence: nothing is injected (before the dead band: every run did)
    assert pf.health()["injected_total"] == 0
    # the odometry alone ends 0.8 m off (test_particle_filter_scenes); the filter stays within the bound
    assert trace[-1, 0] < pos_bound


@pytest.mark.parametrize("model", ["paper", "likelihood_field"])
def test_unmapped_obstacles_do_not_lose_the_robot(model: str) -> None:
    # two boxes the map does not hold, 0.4 m beside the route: up to a third of the beams hit them
    world = rasterize_rects(
        [*ROOM_RECTS, (3.0, 0.3, 3.5, 0.6), (0.5, 2.0, 1.0, 2.6)], RESOLUTION, (0, 0, 8, 6)
    )
    pf = make(7, model=model, particles=500)
    trace = run_route(pf, seed=3, start_error=Pose2(0.0, 0.0, 0.0), world=world)
    assert not trace[:, 2].any()
    # measured (3 seeds): max 0.072-0.082 m (paper), 0.063-0.067 m (likelihood_field)
    assert trace[60:, 0].max() < 0.12
    # a third of the beams on unmapped boxes is no divergence either
    assert pf.health()["injected_total"] == 0


def static_robot(pf: ParticleFilter, scans: int = 30) -> tuple[float, list]:
    """The robot standing at (6, 2.2, 2.5), the filter told (6.2, 2.0, 2.6). Returns the initial position
    std and the estimates after each scan."""
    grid = room()
    rng = np.random.default_rng(5)
    pf.reset(Pose2(6.2, 2.0, 2.6), grid)
    odom = Odometry(0.0, Pose2(0.0, 0.0, 0.0), 0.0, 0.0)
    initial_std = pf.estimate().position_std
    out = []
    for k in range(scans):
        pf.predict(odom)
        pf.correct(lidar(grid, STATIC_TRUTH, 0.1 * k, rng))
        out.append(pf.estimate())
    return initial_std, out


STATIC_TRUTH = Pose2(6.0, 2.2, 2.5)


def test_static_robot_converges_and_shrinks_its_covariance() -> None:
    # every scan updates (the gate off): the cloud keeps narrowing
    pf = make(1, particles=1000, update_min_d=0.0)
    initial_std, estimates = static_robot(pf)
    position, heading = errors(estimates[-1].pose, STATIC_TRUTH)
    assert initial_std > 0.25
    assert position < 0.08 and heading < math.radians(3.0)
    assert estimates[-1].position_std < 0.1 * initial_std
    assert pf.health()["skipped"] == 0 and pf.health()["corrections"] == 30


def test_static_robot_behind_the_gate_converges_then_keeps_a_steady_estimate() -> None:
    # defaults: the odometry never moves, so scans update the filter for settle_updates scans and then
    # until it claims at most update_max_std; after that the estimate stays as it is, scan after scan
    pf = make(1, particles=1000)
    _, estimates = static_robot(pf, scans=40)
    position, heading = errors(estimates[-1].pose, STATIC_TRUTH)
    assert position < 0.08 and heading < math.radians(3.0)
    h = pf.health()
    assert pf.params.settle_updates <= h["corrections"] < 40 and h["skipped"] == 40 - h["corrections"]
    last = h["corrections"] - 1  # the index of the last update's estimate
    assert estimates[last].position_std <= pf.params.update_max_std
    for e in estimates[last + 1 :]:
        assert e.pose == estimates[last].pose
        np.testing.assert_array_equal(e.covariance, estimates[last].covariance)


def test_between_updates_the_estimate_follows_the_odometry_and_the_particles_move_without_noise() -> None:
    grid = room()
    pf = make(4, particles=500, update_min_d=0.5, update_min_a=0.5, update_max_std=1.0, settle_updates=1)
    pf.reset(Pose2(2.0, 1.0, 0.3), grid)
    rng = np.random.default_rng(1)
    start = Odometry(0.0, Pose2(5.0, -2.0, 1.0), 0.0, 0.0)
    pf.predict(start)
    pf.correct(lidar(grid, Pose2(2.0, 1.0, 0.3), 0.0, rng))  # the first scan always updates
    before, weights = pf.particles()
    held = pf.estimate()
    state = pf._rng.bit_generator.state
    # 0.2 m and 0.2 rad in the odom frame: below both thresholds
    moved = Pose2(0.15, 0.13, 0.2)
    pf.predict(Odometry(0.05, start.pose.compose(moved), 0.0, 0.0))
    pf.correct(lidar(grid, Pose2(2.0, 1.0, 0.3).compose(moved), 0.1, rng))
    assert pf.health()["skipped"] == 1 and pf.health()["corrections"] == 1
    # the per-scan flags describe the skipped scan
    assert pf.health()["injected"] == 0 and not pf.health()["resampled"] and not pf.health()["diverged"]
    e = pf.estimate()
    expected = held.pose.compose(moved)
    assert e.pose.distance_to(expected) < 1e-12 and abs(e.pose.theta - expected.theta) < 1e-12
    np.testing.assert_array_equal(e.covariance, held.covariance)
    after, w = pf.particles()
    np.testing.assert_array_equal(w, weights)
    oracle = np.array([Pose2.from_array(q).compose(moved).as_array() for q in before])
    np.testing.assert_allclose(after, oracle, atol=1e-12)
    assert pf._rng.bit_generator.state == state  # nothing drawn while skipping


@pytest.mark.parametrize(
    ("sets", "gated"), [({}, True), ({"update_min_d": 0.0}, False), ({"update_min_a": 0.0}, False)]
)
def test_the_update_gate_skips_scans_on_the_route_and_zero_means_every_scan(sets: dict, gated: bool) -> None:
    pf = make(7, particles=300, **sets)
    run_route(pf, seed=3, start_error=Pose2(0.0, 0.0, 0.0))
    h = pf.health()
    scans = h["corrections"] + h["skipped"]
    assert scans == len(drive(ROUTE)[::2])
    if gated:
        # measured: 175 of 245 scans update (the route turns much and drifts; the gate reopens on
        # update_max_std); the rest are skipped
        assert 0.1 * scans < h["skipped"] < 0.9 * scans
    else:
        assert h["skipped"] == 0


@pytest.mark.parametrize(("model", "scans_to_recover"), [("paper", 50), ("likelihood_field", 30)])
def test_teleported_robot_is_lost_then_recovered_by_injection(model: str, scans_to_recover: int) -> None:
    grid = room()
    a, b = Pose2(1.0, 1.0, 0.0), Pose2(4.0, 3.3, 2.0)
    rng = np.random.default_rng(2)
    pf = make(3, model=model, particles=1000)
    pf.reset(Pose2(1.2, 0.8, 0.1), grid)
    odom = Odometry(0.0, Pose2(0.0, 0.0, 0.0), 0.0, 0.0)  # the wheels never turn: odometry cannot tell
    for k in range(20):
        pf.predict(odom)
        pf.correct(lidar(grid, a, 0.1 * k, rng))
        assert not pf.estimate().lost
    assert pf.estimate().pose.distance_to(a) < 0.1
    lost, recovered = [], None
    for k in range(20, 20 + scans_to_recover + 20):
        pf.predict(odom)
        pf.correct(lidar(grid, b, 0.1 * k, rng))
        e, h = pf.estimate(), pf.health()
        lost.append(e.lost)
        if k == 20:
            assert h["diverged"] and e.lost  # the first scan from b gives it away
        if k == 21:
            # the first injected particles were scored by one scan only: they are not in the estimate,
            # which stays where the old cloud is, with its small covariance
            assert h["injected"] > 0
            assert e.pose.distance_to(a) < 0.3 and e.position_std < 0.2
        if recovered is None and not e.lost and e.pose.distance_to(b) < 0.15:
            recovered = k - 20
    assert recovered is not None and recovered <= scans_to_recover
    assert pf.health()["injected_total"] > 0
    assert not lost[-1] and pf.estimate().pose.distance_to(b) < 0.15


def test_resampling_keeps_the_particle_count_and_normalized_weights() -> None:
    grid = room()
    rng = np.random.default_rng(0)
    for resampler in ("systematic", "stratified", "residual", "multinomial"):
        pf = make(0, particles=300, resampler=resampler, resample_threshold=1.0)
        pf.reset(Pose2(1.0, 1.0, 0.0), grid)
        for k in range(5):
            pf.predict(Odometry(0.1 * k, Pose2(0.05 * k, 0.0, 0.0), 0.0, 0.0))
            pf.correct(lidar(grid, Pose2(1.0 + 0.05 * k, 1.0, 0.0), 0.1 * k, rng))
            assert pf.health()["resampled"]
            poses, weights = pf.particles()
            assert poses.shape == (300, 3) and weights.shape == (300,)
            assert weights.sum() == pytest.approx(1.0)
            assert np.all(np.abs(poses[:, 2]) <= math.pi)


def test_same_seed_same_inputs_give_bit_identical_estimates() -> None:
    def trace(seed: int) -> np.ndarray:
        grid, truth = room(), drive(ROUTE)[:80]
        data_rng = np.random.default_rng(42)
        odom = drifting_odometry(truth, data_rng)
        scans = [lidar(grid, p, o.stamp, data_rng) for p, o in zip(truth, odom, strict=True)]
        pf = make(seed, particles=400, model="likelihood_field")
        pf.reset(truth[0], grid)
        rows = []
        for k, (o, s) in enumerate(zip(odom, scans, strict=True)):
            pf.predict(o)
            if k % 2 == 0:
                pf.correct(s)
            e = pf.estimate()
            rows.append([e.pose.x, e.pose.y, e.pose.theta, *e.covariance.ravel()])
        return np.array(rows)

    first, second, other = trace(9), trace(9), trace(10)
    np.testing.assert_array_equal(first, second)
    assert not np.array_equal(first, other)


def test_particles_in_occupied_cells_are_down_weighted_by_the_factor() -> None:
    grid = room()
    scan = lidar(grid, Pose2(2.5, 1.2, 0.0), 0.0, np.random.default_rng(0))

    def weights(occupied_weight: float) -> tuple[np.ndarray, np.ndarray]:
        # a wide spread around a pose 0.3 m below the box at (2, 1.5)-(3, 2.5): many particles land in it
        pf = make(
            4,
            particles=2000,
            init_std=[0.4, 0.4, 0.05],
            occupied_weight=occupied_weight,
            resample_threshold=1e-6,
        )
        pf.reset(Pose2(2.5, 1.2, 0.0), grid)
        before, _ = pf.particles()
        pf.correct(scan)
        after, w = pf.particles()
        assert not pf.health()["resampled"]  # the rule is seen before any resampling
        np.testing.assert_array_equal(before, after)
        return after, w

    poses, w_rule = weights(1e-3)
    _, w_none = weights(1.0)
    rc = grid.world_to_cell(poses[:, :2])
    on_map = grid.in_bounds(rc)
    blocked = ~on_map  # off the map counts as blocked
    blocked[on_map] = grid.occupied()[rc[on_map, 0], rc[on_map, 1]]
    assert 50 < blocked.sum() < 1500
    ratio = w_rule / w_none
    # normalization is shared, so the ratio is constant on free particles and 1e-3 times that in walls
    free_ratio = ratio[~blocked][0]
    np.testing.assert_allclose(ratio[~blocked], free_ratio, rtol=1e-9)
    np.testing.assert_allclose(ratio[blocked], 1e-3 * free_ratio, rtol=1e-9)


def test_implements_the_localizer_and_particle_source_protocols() -> None:
    pf = make(0)
    assert isinstance(pf, Localizer) and isinstance(pf, ParticleSource)
    with pytest.raises(RuntimeError, match="reset"):
        pf.estimate()
    pf.reset(Pose2(1.0, 1.0, 0.0), room(), stamp=2.5)
    e = pf.estimate()
    assert e.stamp == 2.5 and e.covariance.shape == (3, 3) and not e.lost
    # the 0.3 m initial spread: all but its 3-sigma tail (about 0.3 %) lies within the 1 m mode radius
    assert pf.health()["corrections"] == 0 and 0.99 < pf.health()["mode_weight"] < 1.0


def test_registry_builds_it_by_name() -> None:
    ctx = ComponentContext(rng=np.random.default_rng(0))
    pf = registry.create(
        "localizer", {"type": "particle_filter", "particles": 50, "model": "likelihood_field"}, ctx
    )
    assert isinstance(pf, ParticleFilter) and pf.params.particles == 50


@pytest.mark.parametrize(
    ("params", "field"),
    [
        ({"particles": 0}, "localizer.particles"),
        ({"motion": {"alpha3": -0.1}}, "localizer.motion.alpha3"),
        ({"model": "chamfer"}, "localizer.model"),
        ({"resampler": "wheel"}, "localizer.resampler"),
        ({"init_std": [0.1, -0.1, 0.1]}, "localizer.init_std"),
        ({"paper_floor": 0.0}, "localizer.paper_floor"),
        ({"resample_threshold": 1.5}, "localizer.resample_threshold"),
        ({"alpha_slow": 0.5, "alpha_fast": 0.1}, "localizer.alpha_slow"),
        ({"partcles": 10}, "localizer.partcles"),
        ({"injection_ratio": 1.5}, "localizer.injection_ratio"),
        ({"mode_cell": 0.0}, "localizer.mode_cell"),
        ({"mode_radius": -1.0}, "localizer.mode_radius"),
        ({"update_min_d": -0.1}, "localizer.update_min_d"),
        ({"update_min_a": -0.1}, "localizer.update_min_a"),
        ({"update_max_std": -0.1}, "localizer.update_max_std"),
        ({"settle_updates": -1}, "localizer.settle_updates"),
    ],
)
def test_bad_parameters_raise_bad_input_naming_the_field(params: dict, field: str) -> None:
    ctx = ComponentContext(rng=np.random.default_rng(0))
    with pytest.raises(BadInput) as info:
        registry.create("localizer", {"type": "particle_filter", **params}, ctx, source="scene.yaml")
    assert info.value.field == field and info.value.source == "scene.yaml"


@pytest.mark.parametrize("yaml_path", shared_map_yamls(), ids=lambda p: p.parent.name)
def test_converges_on_real_ros_maps(yaml_path) -> None:
    """On the shared ROS maps (binarized as the refined map would be), from the roomiest known-free cell."""
    grid = load_ros_map(yaml_path).binary()
    truth = roomiest_free_pose(grid, 0.7)
    rng = np.random.default_rng(6)
    pf = make(2, particles=1000)
    pf.reset(truth.compose(Pose2(0.15, -0.15, 0.1)), grid)
    odom = Odometry(0.0, Pose2(0.0, 0.0, 0.0), 0.0, 0.0)
    for k in range(30):
        pf.predict(odom)
        pf.correct(lidar(grid, truth, 0.1 * k, rng))
    position, heading = errors(pf.estimate().pose, truth)
    assert position < 0.1 and heading < math.radians(3.0)
    assert not pf.estimate().lost
