"""The 100 Hz drive: lane keeping, lane changes, speed profile, curves, determinism."""

import itertools

import numpy as np
import pytest

from lgpr_sim.driving.drive import simulate_drive, smooth_noise
from lgpr_sim.driving.driver import min_jerk
from lgpr_sim.driving.plan import DrivePlan, LaneChange, SpeedProfile, constant_speed
from lgpr_sim.route import Route, RouteConfig, Segment, curved_route, straight_route

W = 4.0
STRAIGHT = straight_route(250.0)
CURVY = RouteConfig(
    segments=(
        Segment("straight", 40.0),
        Segment("arc", 90.0, angle_deg=35.0),
        Segment("arc", 90.0, angle_deg=-35.0),
        Segment("straight", 30.0),
    )
)
STEADY = constant_speed(20.0, variation=0.0)


def _drive(route, plan, seed=0, lanes=3):
    geom = Route(route)
    traj = simulate_drive(route, lanes, W, plan, np.random.default_rng(seed), route_geometry=geom)
    s, u = geom.to_route(traj.pose[:, 0], traj.pose[:, 1])
    return traj, s, u


def _lateral_acceleration(traj, route, s):
    """Lateral acceleration relative to the road [m/s^2], from yaw rate and curvature."""
    dt = traj.t[1] - traj.t[0]
    yaw_rate = np.gradient(traj.pose[:, 2], dt)
    return traj.speed * yaw_rate - traj.speed**2 * Route(route).curvature(s)


def test_stays_on_lane_centre_without_wander():
    _traj, _, u = _drive(STRAIGHT, DrivePlan(start_lane=1, speed=STEADY, wander_std=0.0))
    assert np.max(np.abs(u + 1 * W)) < 0.01  # tolerance: 1 cm


def test_wander_is_a_few_centimetres_to_decimetres():
    plan = DrivePlan(start_lane=2, speed=STEADY, wander_std=0.1, wander_timescale=2.0)
    traj, _, u = _drive(STRAIGHT, plan)
    err = u + 2 * W
    assert 0.03 < err.std() < 0.2
    assert np.max(np.abs(err)) < 0.5  # stays well inside the 4 m lane
    assert np.all(traj.target_lane == 2)


@pytest.mark.parametrize("route", [STRAIGHT, CURVY], ids=["straight", "curvy"])
def test_lane_change_ends_in_target_lane(route):
    change = LaneChange(at=60.0, to_lane=1, duration=3.0)
    plan = DrivePlan(start_lane=0, speed=STEADY, wander_std=0.0, lane_changes=(change,))
    traj, s, u = _drive(route, plan)
    t0 = traj.t[np.argmax(traj.distance >= 60.0)]
    after = traj.t > t0 + change.duration + 1.0
    # In lane 1's centre: within 5 cm on the straight, 20 cm through the S-bend's
    # curvature step (the arcs join without transition curves).
    assert np.max(np.abs(u[after] + W)) < (0.05 if route is STRAIGHT else 0.2)
    moving = (traj.t > t0) & (np.abs(u + W) > 0.2)
    assert 2.0 < traj.t[moving].max() - t0 < 4.0  # the change takes 2-4 s
    assert np.max(np.abs(_lateral_acceleration(traj, route, s))) < 3.5  # m/s^2
    assert traj.lane_changes == (change,)


def test_follows_speed_profile_at_realistic_acceleration():
    profile = SpeedProfile(
        speeds=(14.0, 20.0, 16.0), at=(0.0, 30.0, 200.0), accel=1.0, decel=1.5, variation=0.0
    )
    traj, _, _ = _drive(straight_route(320.0), DrivePlan(speed=profile, wander_std=0.0))
    acc = np.gradient(traj.speed, traj.t)
    assert acc.max() < 1.1 and acc.min() > -1.6
    for d, v in ((25.0, 14.0), (195.0, 20.0), (traj.distance[-1], 16.0)):
        i = np.searchsorted(traj.distance, d)
        assert traj.speed[i] == pytest.approx(v, abs=0.5)


@pytest.mark.parametrize("route", [CURVY, curved_route(1000.0)], ids=["s-bend", "standard"])
def test_curved_route_lane_keeping_and_continuity(route):
    plan = DrivePlan(start_lane=2, speed=constant_speed(22.0), wander_std=0.0)
    traj, s, u = _drive(route, plan)
    # Tolerance: 25 cm where the curvature steps (S-bend of 147 m radii, no
    # transition curve, 22 m/s), 5 cm on average.
    assert np.max(np.abs(u + 2 * W)) < 0.25
    assert np.mean(np.abs(u + 2 * W)) < 0.05
    ds = np.diff(s)
    step = traj.speed[:-1] * np.diff(traj.t)
    assert np.all(ds > 0) and np.all(ds < 1.2 * step)  # no jumps at segment joins


def test_100hz_close_to_1khz():
    change = (LaneChange(at=50.0, to_lane=1),)
    plans = [
        DrivePlan(speed=STEADY, wander_std=0.0, lane_changes=change, sim_rate_hz=r)
        for r in (100.0, 1000.0)
    ]
    (a, _, _), (b, _, _) = (_drive(CURVY, p) for p in plans)
    # Compare positions at the same travelled distance.
    a_d = a.distance[a.distance <= b.distance[-1]]  # where both drives exist
    x = np.interp(a_d, b.distance, b.pose[:, 0])
    y = np.interp(a_d, b.distance, b.pose[:, 1])
    assert np.max(np.hypot(x - a.pose[: len(a_d), 0], y - a.pose[: len(a_d), 1])) < 0.04


def test_same_seed_same_drive():
    plan = DrivePlan(speed=constant_speed(18.0), random_lane_changes_per_km=8.0)
    a, _, _ = _drive(STRAIGHT, plan, seed=5)
    b, _, _ = _drive(STRAIGHT, plan, seed=5)
    c, _, _ = _drive(STRAIGHT, plan, seed=6)
    np.testing.assert_array_equal(a.pose, b.pose)
    assert a.lane_changes == b.lane_changes
    assert not np.array_equal(a.pose[-1], c.pose[-1])


def test_random_lane_changes_are_valid():
    plan = DrivePlan(
        speed=constant_speed(15.0),
        random_lane_changes_per_km=20.0,
        lane_changes=(LaneChange(at=120.0, to_lane=1),),
    )
    for seed in range(5):
        traj, _, _ = _drive(STRAIGHT, plan, seed=seed)
        lanes = [plan.start_lane] + [lc.to_lane for lc in traj.lane_changes]
        assert all(abs(a - b) == 1 for a, b in itertools.pairwise(lanes))
        assert LaneChange(at=120.0, to_lane=1) in traj.lane_changes


def test_traffic_runs():
    plan = DrivePlan(start_lane=1, speed=constant_speed(20.0), traffic=4, distance=120.0)
    traj, _, _u = _drive(STRAIGHT, plan)
    assert traj.distance[-1] >= 120.0
    assert np.all(np.isfinite(traj.pose))


def test_bad_plan_raises_before_driving():
    with pytest.raises(ValueError, match="out of range"):
        _drive(STRAIGHT, DrivePlan(start_lane=3))


def test_smooth_noise_and_min_jerk():
    x = smooth_noise(50_000, 0.01, 1.0, 0.2, np.random.default_rng(1))
    assert x.std() == pytest.approx(0.2, rel=0.2)
    assert np.std(np.diff(x)) < 0.05 * np.std(x)  # white noise: 1.4
    assert min_jerk(0.0) == 0.0 and min_jerk(1.0) == 1.0 and min_jerk(0.5) == 0.5
