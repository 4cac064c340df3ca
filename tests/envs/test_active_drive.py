"""The active-localization car: meta-action commands and the kinematic driver."""

import itertools

import pytest

from envs.active_drive import CarState, Dynamics, command, simulate_ahead, step_state

DYN = Dynamics(
    dt=0.1,
    accel=1.5,
    decel=3.0,
    lane_change_s=2.0,
    lanes=3,
    speed_step=5.0,
    speed_lo=10.0,
    speed_hi=30.0,
)
START = CarState(s=50.0, lane=1, target=1, tau=None, v=20.0, v_cmd=20.0)


def test_lane_actions_follow_highway_env_and_refuse_missing_lanes():
    assert command(START, "LANE_LEFT", DYN).target == 0
    assert command(START, "LANE_RIGHT", DYN).target == 2
    left = START._replace(lane=0, target=0)
    assert command(left, "LANE_LEFT", DYN) is left  # no lane there
    changing = command(START, "LANE_LEFT", DYN)
    assert command(changing, "LANE_RIGHT", DYN) is changing  # one change at a time
    assert command(START, "IDLE", DYN) is START
    with pytest.raises(ValueError, match="meta-action"):
        command(START, "JUMP", DYN)


def test_speed_commands_are_clipped_and_ramped():
    fast = command(command(command(START, "FASTER", DYN), "FASTER", DYN), "FASTER", DYN)
    assert fast.v_cmd == 30.0
    state, ds = step_state(fast, DYN)
    assert state.v == pytest.approx(20.15)  # 1.5 m/s^2 for 0.1 s
    assert ds == pytest.approx(0.5 * (20.0 + 20.15) * 0.1)
    slow = command(command(START, "SLOWER", DYN), "SLOWER", DYN)
    assert slow.v_cmd == 10.0
    assert step_state(slow, DYN)[0].v == pytest.approx(19.7)  # 3 m/s^2 braking


def test_lane_change_takes_its_duration_and_moves_one_lane_width():
    state = command(START, "LANE_RIGHT", DYN)
    us = [state.lane_u(4.0)]
    for _ in range(20):
        state, _ = step_state(state, DYN)
        us.append(state.lane_u(4.0))
    assert state.tau is None and state.lane == 2
    assert us[0] == -4.0 and us[-1] == pytest.approx(-8.0)
    assert all(b <= a + 1e-12 for a, b in itertools.pairwise(us))  # monotone


def test_simulate_ahead_stops_at_the_end_and_matches_stepping():
    states, dists = simulate_ahead(START, 100, DYN, s_end=60.0)
    assert states[-1].s >= 60.0 > states[-2].s
    state = START
    for expected in states:
        state, _ = step_state(state, DYN)
        assert state == expected
    assert sum(dists) == pytest.approx(states[-1].s - START.s)
