"""Drive plans: validation against the road and presets."""

import pytest

from lgpr_sim.driving.plan import (
    PLANS,
    DrivePlan,
    LaneChange,
    SpeedProfile,
    constant_speed,
    lane_change_plan,
)


def test_lane_out_of_range():
    with pytest.raises(ValueError, match="start_lane 3 is out of range"):
        DrivePlan(start_lane=3).check_road(lanes=3, route_length=200.0)
    plan = DrivePlan(lane_changes=(LaneChange(at=50.0, to_lane=5),))
    with pytest.raises(ValueError, match="lane change to lane 5 is out of range"):
        plan.check_road(lanes=3, route_length=200.0)


def test_negative_speed():
    with pytest.raises(ValueError, match="target speeds must be numbers > 0"):
        constant_speed(-5.0)
    with pytest.raises(ValueError, match="distances must increase"):
        SpeedProfile(speeds=(10.0, 12.0), at=(0.0, 0.0))


def test_lane_change_past_the_end():
    plan = DrivePlan(speed=constant_speed(20.0), lane_changes=(LaneChange(at=170.0, to_lane=1),))
    with pytest.raises(ValueError, match="ends past the end of the drive"):
        plan.check_road(lanes=2, route_length=200.0)


def test_lane_change_to_current_lane():
    plan = DrivePlan(start_lane=1, lane_changes=(LaneChange(at=10.0, to_lane=1),))
    with pytest.raises(ValueError, match="already in it"):
        plan.check_road(lanes=2, route_length=200.0)


def test_drive_longer_than_route():
    with pytest.raises(ValueError, match="does not fit"):
        DrivePlan(start_s=50.0, distance=300.0).check_road(lanes=1, route_length=200.0)


def test_config_errors_name_the_value():
    with pytest.raises(ValueError, match="wander_std"):
        DrivePlan(wander_std=2.0)
    with pytest.raises(ValueError, match="unknown key 'start_lan'"):
        DrivePlan.from_dict({"start_lan": 1})
    with pytest.raises(ValueError, match="did you mean 'steady'"):
        PLANS.get("stady")
    with pytest.raises(ValueError, match="in order"):
        DrivePlan(lane_changes=(LaneChange(50.0, 1), LaneChange(10.0, 0)))


def test_from_dict_nested():
    plan = DrivePlan.from_dict(
        {
            "start_lane": 1,
            "speed": {"speeds": [10, 20], "at": [0, 50]},
            "lane_changes": [{"at": 80.0, "to_lane": 0}],
        }
    )
    assert plan.speed.speeds == (10, 20)
    assert plan.lane_changes == (LaneChange(at=80.0, to_lane=0),)


def test_lane_change_plan_fits():
    plan = lane_change_plan(300.0, lanes=3, start_lane=2)
    plan.check_road(lanes=3, route_length=300.0)
    assert plan.lane_changes[0].to_lane == 1
