"""What only the particle filter does, end to end on synthesized scans (no physics): a covariance that
shrinks with the gate off, moves between updates without noise, the update gate on the route, the
teleported robot recovered by injection, resampling, the occupied-particle rule and the registry. What
both map localizers pass (tracking, unmapped obstacles, the standing robot, the shared maps, the
protocols, determinism, bad parameters) is in test_localizers.py."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.localizer_room import ROUTE, errors, lidar, room, route_poses
from helpers.localizers import STATIC_TRUTH, make_pf, run_route, static_robot

from gridnav_bullet import registry
from gridnav_bullet.geometry import Pose2
from gridnav_bullet.interfaces import ComponentContext, Odometry
from gridnav_bullet.localization.particle_filter import ParticleFilter


def test_static_robot_converges_and_shrinks_its_covariance() -> None:
    # every scan updates (the gate off): the cloud keeps narrowing
    pf = make_pf(1, particles=1000, update_min_d=0.0)
    initial_std, estimates = static_robot(pf, Pose2(6.2, 2.0, 2.6), STATIC_TRUTH, 30)
    position, heading = errors(estimates[-1].pose, STATIC_TRUTH)
    assert initial_std > 0.25
    assert position < 0.08 and heading < math.radians(3.0)
    assert estimates[-1].position_std < 0.1 * initial_std
    assert pf.health()["skipped"] == 0 and pf.health()["corrections"] == 30


def test_between_updates_the_estimate_follows_the_odometry_and_the_particles_move_without_noise() -> None:
    grid = room()
    pf = make_pf(4, particles=500, update_min_d=0.5, update_min_a=0.5, update_max_std=1.0, settle_updates=1)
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
    pf = make_pf(7, particles=300, **sets)
    run_route(pf, seed=3, start_error=Pose2(0.0, 0.0, 0.0))
    h = pf.health()
    scans = h["corrections"] + h["skipped"]
    assert scans == len(route_poses(ROUTE)[::2])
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
    pf = make_pf(3, model=model, particles=1000)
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
        pf = make_pf(0, particles=300, resampler=resampler, resample_threshold=1.0)
        pf.reset(Pose2(1.0, 1.0, 0.0), grid)
        for k in range(5):
            pf.predict(Odometry(0.1 * k, Pose2(0.05 * k, 0.0, 0.0), 0.0, 0.0))
            pf.correct(lidar(grid, Pose2(1.0 + 0.05 * k, 1.0, 0.0), 0.1 * k, rng))
            assert pf.health()["resampled"]
            poses, weights = pf.particles()
            assert poses.shape == (300, 3) and weights.shape == (300,)
            assert weights.sum() == pytest.approx(1.0)
            assert np.all(np.abs(poses[:, 2]) <= math.pi)


def test_particles_in_occupied_cells_are_down_weighted_by_the_factor() -> None:
    grid = room()
    scan = lidar(grid, Pose2(2.5, 1.2, 0.0), 0.0, np.random.default_rng(0))

    def weights(occupied_weight: float) -> tuple[np.ndarray, np.ndarray]:
        # a wide spread around a pose 0.3 m below the box at (2, 1.5)-(3, 2.5): many particles land in it
        pf = make_pf(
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


def test_registry_builds_it_by_name() -> None:
    ctx = ComponentContext(rng=np.random.default_rng(0))
    pf = registry.create(
        "localizer", {"type": "particle_filter", "particles": 50, "model": "likelihood_field"}, ctx
    )
    assert isinstance(pf, ParticleFilter) and pf.params.particles == 50
