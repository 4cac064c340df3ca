"""The env's query car and the batch driver share placement, traffic and lane changes."""

from __future__ import annotations

import numpy as np
import pytest

from envs.car import CarSetup, QueryCar
from lgpr_sim.driving.drive import simulate_drive
from lgpr_sim.driving.plan import DrivePlan, LaneChange, constant_speed
from lgpr_sim.route import straight_route
from lgpr_sim.world import WorldConfig, generate_world


@pytest.fixture(scope="module")
def world():
    return generate_world(
        WorldConfig(route=straight_route(200.0), lanes=3), np.random.default_rng(0)
    )


def _plan(**kw) -> DrivePlan:
    speed = constant_speed(15.0, variation=0.0)
    return DrivePlan(start_lane=1, speed=speed, wander_std=0.0, **kw)


def _car(world, plan: DrivePlan) -> QueryCar:
    setup = CarSetup(
        start_s=plan.start_s,
        start_lane=plan.start_lane,
        plan=plan,
        follow_plan=True,
        speed_step=1.0,
        speed_range=(5.0, 30.0),
        lane_change_duration=3.0,
        dt=1.0 / plan.sim_rate_hz,
        kidnap_sweep=None,
        kidnap_range=(0.0, 200.0),
    )
    return QueryCar(world, setup, np.random.default_rng(1))


@pytest.mark.parametrize("offset", [0.0, 0.3, -0.25])
def test_both_drivers_start_at_the_lane_offset(world, offset: float) -> None:
    plan = _plan(lane_offset=offset)
    traj = simulate_drive(
        world.config.route,
        3,
        world.config.lane_width,
        plan,
        np.random.default_rng(0),
        route_geometry=world.route,
    )
    x, y, _, _ = _car(world, plan).pose()
    u_env = float(world.route.to_route(x, y)[1])
    u_batch = float(world.route.to_route(traj.pose[0, 0], traj.pose[0, 1])[1])
    assert u_batch == pytest.approx(-world.config.lane_width + offset, abs=1e-9)
    assert u_env == pytest.approx(u_batch, abs=1e-9)


def test_same_deterministic_plan_gives_the_same_path(world) -> None:
    """Without random processes both faces step the same dynamics: same poses step by step."""
    plan = _plan(lane_offset=0.3, lane_changes=(LaneChange(at=40.0, to_lane=2),))
    traj = simulate_drive(
        world.config.route,
        3,
        world.config.lane_width,
        plan,
        np.random.default_rng(0),
        route_geometry=world.route,
    )
    car = _car(world, plan)
    n = min(len(traj.t), 900)
    poses = [car.pose()[:3]]
    for _ in range(n - 1):
        car.step()
        poses.append(car.pose()[:3])
    env = np.array(poses)
    np.testing.assert_allclose(env[:, :2], traj.pose[:n, :2], rtol=0, atol=1e-9)
    assert abs(env[-1, 1] - traj.pose[0, 1]) > 3.0  # the lane change happened in both


def test_same_plan_gives_the_same_odometry(world) -> None:
    """Both faces step one Driver: the env's per-step odometry adds up to the batch record."""
    plan = _plan(lane_changes=(LaneChange(at=30.0, to_lane=0),))
    traj = simulate_drive(
        world.config.route,
        3,
        world.config.lane_width,
        plan,
        np.random.default_rng(0),
        route_geometry=world.route,
    )
    car = _car(world, plan)
    n = min(len(traj.t), 600)
    steps = np.array([car.step() for _ in range(n - 1)])
    np.testing.assert_allclose(np.cumsum(steps[:, 0]), traj.distance[1:n], rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        np.cumsum(steps[:, 1]), traj.pose[1:n, 2] - traj.pose[0, 2], rtol=0, atol=1e-9
    )
