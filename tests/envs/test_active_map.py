"""The partial map of the active-localization task."""

import numpy as np

from envs.active_map import MapSpec, build_partial_map, draw_stretches, survey_lateral
from lgpr_sim.radar import RadarConfig
from lgpr_sim.route import straight_route
from lgpr_sim.world import WorldConfig


def test_stretches_cover_the_road_and_step_to_a_neighbouring_lane():
    for seed in range(5):
        st = draw_stretches(600.0, 3, (150.0, 250.0), np.random.default_rng(seed))
        assert st[0, 0] == 0.0 and st[-1, 1] == 600.0
        assert np.array_equal(st[1:, 0], st[:-1, 1])
        assert np.all(np.abs(np.diff(st[:, 2])) == 1)
        assert np.all((st[:, 2] >= 0) & (st[:, 2] <= 2))
        assert np.all(st[:-1, 1] - st[:-1, 0] >= 150.0 - 1e-9)


def test_survey_path_is_at_lane_centres_between_transitions():
    st = np.array([[0.0, 100.0, 0.0], [100.0, 200.0, 1.0]])
    s = np.array([50.0, 84.0, 100.0, 116.0, 150.0])
    u = survey_lateral(s, st, 4.0, 30.0)
    assert u[0] == 0.0 and u[1] == 0.0 and u[-1] == -4.0 and u[-2] == -4.0
    assert u[2] == -2.0  # half-way through the change at the boundary


def test_partial_map_says_which_lane_is_mapped_and_is_reproducible():
    radar = RadarConfig(samples=48, time_window_ns=16.0)
    spec = MapSpec(
        WorldConfig(route=straight_route(200.0), lanes=3),
        7,
        (60.0, 90.0),
        20.0,
        0.5,
        "sunny",
        radar,
    )
    a, b = build_partial_map(spec), build_partial_map(spec)
    assert a.scans.tobytes() == b.scans.tobytes()
    assert a.scans.shape == (len(a.positions), radar.channels, radar.samples)
    mid = 0.5 * (a.stretches[:, 0] + a.stretches[:, 1])
    flags = a.mapped(mid)
    assert np.array_equal(flags.argmax(axis=1), a.stretches[:, 2].astype(int))
    assert np.all(flags.sum(axis=1) == 1)  # one mapped lane per place
    assert not a.mapped(np.array([-50.0])).any()  # off the map: nothing mapped
