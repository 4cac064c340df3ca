"""A battery of malformed and hostile inputs (issue 15), fast part.

Five areas: configs, CLI, run I/O, localizers, env. Every case asserts

- the exception type (the project's own: ``ConfigError``, ``ConfigTypeError``,
  ``UnknownNameError``, ``SizeLimitError``, ``RunFormatError``, ``RunExistsError``,
  ``RunNotFoundError``; for the CLI, argparse's or the CLI's exit status 2);
- that the message names the field and the valid range or choices (substrings);
- that nothing on disk changed (the sha256 of every file under the watched folder,
  and the list of names, before and after);
- that it ends within a few seconds (``SIGALRM`` timeout, :func:`hostile`).

The slower CLI subprocess and kill-mid-write cases are in
``tests/test_bad_inputs_cli.py``.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from disk_state import tree_hash

from lgpr_common import (
    ConfigError,
    ConfigTypeError,
    RunExistsError,
    RunFormatError,
    RunNotFoundError,
    SizeLimitError,
    UnknownNameError,
    limits,
)
from lgpr_eval.cli import main
from lgpr_eval.commands.evaluate import EvaluationConfig
from lgpr_sim.driving import make_run
from lgpr_sim.driving.odometry import OdometryConfig
from lgpr_sim.driving.plan import DrivePlan, LaneChange, SpeedProfile, constant_speed
from lgpr_sim.driving.sweeps import RecordingConfig
from lgpr_sim.materials import LayerConfig
from lgpr_sim.objects import PipeSpec
from lgpr_sim.radar import RadarConfig
from lgpr_sim.route import RouteConfig, Segment, curved_route, straight_route
from lgpr_sim.run import Run, RunWriter
from lgpr_sim.weather import get_weather
from lgpr_sim.world import WorldConfig, generate_world

TIMEOUT_S = 20
NAN, INF = math.nan, math.inf


@contextmanager
def hostile(seconds: int = TIMEOUT_S) -> Iterator[None]:
    """Fail (instead of hanging) if the block runs longer than ``seconds``."""

    def expire(signum: int, frame: object) -> None:
        raise TimeoutError(f"hostile input did not finish within {seconds} s")

    old = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def refused(
    call: Callable[[], Any], exc: type[BaseException], words: tuple[str, ...], watch: Path
) -> str:
    """Run ``call``; assert it raises ``exc`` naming ``words`` and leaves ``watch`` unchanged."""
    before = tree_hash(watch)
    with hostile(), pytest.raises(exc) as info:
        call()
    message = str(info.value)
    for word in words:
        assert word in message, f"{word!r} not in message {message!r}"
    assert tree_hash(watch) == before, "the bad input changed files on disk"
    return message


# --------------------------------------------------------------------------------------
# configs
# --------------------------------------------------------------------------------------

CE, CT, UN, SL = ConfigError, ConfigTypeError, UnknownNameError, SizeLimitError

CONFIG_CASES: list[tuple[str, Callable[[], Any], type[BaseException], tuple[str, ...]]] = [
    # RadarConfig
    ("radar elements 1", lambda: RadarConfig(elements=1), CE, ("elements", ">= 2")),
    ("radar elements float", lambda: RadarConfig(elements=12.0), CT, ("elements", "int")),
    ("radar elements str", lambda: RadarConfig(elements="12"), CT, ("elements", "int")),
    ("radar elements bool", lambda: RadarConfig(elements=True), CT, ("elements", "int")),
    ("radar elements 1e7", lambda: RadarConfig(elements=10**7), SL, ("channels", "max_bytes")),
    ("radar samples 7", lambda: RadarConfig(samples=7), CE, ("samples", ">= 8")),
    ("radar samples 1e9", lambda: RadarConfig(samples=10**9), SL, ("samples", "GiB")),
    ("radar samples None", lambda: RadarConfig(samples=None), CT, ("samples", "int")),
    ("radar width 0", lambda: RadarConfig(array_width=0.0), CE, ("array_width", "> 0")),
    ("radar width nan", lambda: RadarConfig(array_width=NAN), CE, ("array_width", "finite")),
    ("radar height -1", lambda: RadarConfig(height=-1.0), CE, ("height", ">= 0")),
    ("radar window inf", lambda: RadarConfig(time_window_ns=INF), CE, ("time_window_ns",)),
    ("radar t0 > window", lambda: RadarConfig(time_zero_ns=70.0), CE, ("time_zero_ns", "<")),
    ("radar fc str", lambda: RadarConfig(center_frequency_mhz="250"), CT, ("center_freq",)),
    ("radar rate 1e-9", lambda: RadarConfig(sweep_rate_hz=1e-9), CE, ("sweep_rate_hz", "[1.0")),
    ("radar rate 1e9", lambda: RadarConfig(sweep_rate_hz=1e9), CE, ("sweep_rate_hz", "100000")),
    ("radar rate nan", lambda: RadarConfig(sweep_rate_hz=NAN), CE, ("sweep_rate_hz",)),
    ("radar noise -1", lambda: RadarConfig(noise_std=-1.0), CE, ("noise_std", "[0.0, 10.0]")),
    ("radar noise 1e300", lambda: RadarConfig(noise_std=1e300), CE, ("noise_std", "10.0")),
    ("radar jitter nan", lambda: RadarConfig(gain_jitter=NAN), CE, ("gain_jitter", "[0.0, 1.0]")),
    ("radar t0 jitter", lambda: RadarConfig(time_zero_jitter_ns=1e9), CE, ("time_zero_jit",)),
    ("radar width 1e6", lambda: RadarConfig(array_width=1e6), CE, ("array_width", "10.0")),
    ("radar gain 20", lambda: RadarConfig(range_gain_db_per_ns=20.0), CE, ("range_gain", "240")),
    ("radar gain inf", lambda: RadarConfig(range_gain_db_per_ns=INF), CE, ("range_gain", "fin")),
    ("radar gain nan", lambda: RadarConfig(range_gain_db_per_ns=NAN), CE, ("range_gain", "fin")),
    ("radar gain -20", lambda: RadarConfig(range_gain_db_per_ns=-20.0), CE, ("range_gain",)),
    ("radar band [100]", lambda: RadarConfig(band_mhz=[100]), CT, ("band_mhz", "pair")),
    ("radar band rev", lambda: RadarConfig(band_mhz=(400.0, 100.0)), CE, ("band_mhz", "low <")),
    ("radar band nan", lambda: RadarConfig(band_mhz=(NAN, 100.0)), CE, ("band_mhz", "finite")),
    ("radar band str", lambda: RadarConfig(band_mhz="100-400"), CT, ("band_mhz", "pair")),
    ("radar dtype", lambda: RadarConfig(output_dtype="int8"), UN, ("output_dtype", "'uint8'")),
    ("radar dtype typo", lambda: RadarConfig(output_dtype="unit8"), UN, ("did you mean",)),
    ("radar coarse", lambda: RadarConfig(samples=8), CE, ("sampling interval", "samples")),
    ("radar from_dict key", lambda: RadarConfig.from_dict({"sampels": 9}), CE, ("sampels",)),
    ("radar from_dict list", lambda: RadarConfig.from_dict([1]), CT, ("mapping",)),
    # WorldConfig
    ("world lanes 0", lambda: WorldConfig(lanes=0), CE, ("lanes", ">= 1")),
    ("world lanes 1e6", lambda: WorldConfig(lanes=10**6), CE, ("lanes", "<= 64")),
    ("world lanes 2.5", lambda: WorldConfig(lanes=2.5), CT, ("lanes", "int")),
    ("world lanes str", lambda: WorldConfig(lanes="4"), CT, ("lanes", "int")),
    ("world lane_width 0", lambda: WorldConfig(lane_width=0.0), CE, ("lane_width", "[1.0")),
    ("world lane_width 1e9", lambda: WorldConfig(lane_width=1e9), CE, ("lane_width", "10.0")),
    ("world margin -1", lambda: WorldConfig(margin=-1.0), CE, ("margin", "[0.0")),
    ("world pipes ints", lambda: WorldConfig(pipes=(1, 2)), CT, ("pipes[0]", "PipeSpec")),
    (
        "world pipes list",
        lambda: WorldConfig(pipes=[PipeSpec(s=5.0, u=0.0, depth=1.0, radius=0.1)]),
        CT,
        ("pipes", "tuple"),
    ),
    ("world layers empty", lambda: WorldConfig(layers=()), CE, ("layers", "LayerConfig")),
    ("world layers str", lambda: WorldConfig(layers=("asphalt",)), CT, ("LayerConfig",)),
    ("world backfill dict", lambda: WorldConfig(backfill={}), CT, ("backfill", "LayerConfig")),
    ("world route str", lambda: WorldConfig(route="straight"), CT, ("route", "RouteConfig")),
    ("world pipes nan", lambda: WorldConfig(pipes_per_100m=NAN), CE, ("pipes_per_100m",)),
    ("world long 2", lambda: WorldConfig(longitudinal_fraction=2.0), CE, ("longitudinal", "1.0")),
    ("world trench -1", lambda: WorldConfig(trench_fraction=-0.1), CE, ("trench_fraction",)),
    ("world repairs inf", lambda: WorldConfig(repairs_per_km=INF), CE, ("repairs_per_km",)),
    ("world scat 1e9", lambda: WorldConfig(scatterers_per_m2=1e9), SL, ("scatterers", "max_items")),
    ("world scat -1", lambda: WorldConfig(scatterers_per_m2=-1.0), CE, ("scatterers_per_m2",)),
    ("world texture 0", lambda: WorldConfig(texture_spacing=0.0), CE, ("texture_spacing", "> 0")),
    ("world coarse w 1", lambda: WorldConfig(texture_coarse_weight=1.0), CE, ("coarse_weight",)),
    ("world depth_step", lambda: WorldConfig(depth_step=1e-9), CE, ("depth_step", "0.002")),
    ("world max_depth", lambda: WorldConfig(max_depth=1e6), CE, ("max_depth", "20.0")),
    ("world tile 1e-6", lambda: WorldConfig(tile_length=1e-6), CE, ("tile_length", "[1.0")),
    ("world tile nan", lambda: WorldConfig(tile_length=NAN), CE, ("tile_length",)),
    ("layer key typo", lambda: LayerConfig.from_dict({"thicknes": 1.0}), CE, ("thicknes",)),
    ("world key typo", lambda: WorldConfig.from_dict({"lane": 3}), CE, ("'lane'", "lanes")),
    # route
    ("route 1e12", lambda: straight_route(1e12), SL, ("route polyline", "max_items")),
    ("route res 1e-9", lambda: RouteConfig(resolution=1e-9), SL, ("resolution", "max_items")),
    ("route res 2", lambda: RouteConfig(resolution=2.0), CE, ("resolution", "<= 1.0")),
    ("route res nan", lambda: RouteConfig(resolution=NAN), CE, ("resolution", "finite")),
    ("route no segs", lambda: RouteConfig(segments=()), CE, ("segment",)),
    ("route seg str", lambda: RouteConfig(segments=("straight",)), CT, ("Segment",)),
    ("segment kind", lambda: Segment("zigzag", 10.0), CE, ("kind", "straight")),
    ("segment len -1", lambda: Segment("straight", -1.0), CE, ("length", "> 0")),
    ("segment len inf", lambda: Segment("straight", INF), CE, ("length", "finite")),
    ("segment arc 0", lambda: Segment("arc", 10.0, angle_deg=0.0), CE, ("angle_deg", "180")),
    ("segment arc nan", lambda: Segment("arc", 10.0, angle_deg=NAN), CE, ("angle_deg",)),
    ("segment sine amp", lambda: Segment("sine", 100.0, amplitude=50.0), CE, ("amplitude",)),
    ("segment sine len", lambda: Segment("sine", 150.0), CE, ("whole number", "wavelength")),
    ("curved 100", lambda: curved_route(100.0), CE, ("200",)),
    # drive plan
    ("plan lane -1", lambda: DrivePlan(start_lane=-1), CE, ("start_lane", ">= 0")),
    ("plan lane 1.5", lambda: DrivePlan(start_lane=1.5), CT, ("start_lane", "int")),
    ("plan start nan", lambda: DrivePlan(start_s=NAN), CE, ("start_s", "finite")),
    ("plan distance 0", lambda: DrivePlan(distance=0.0), CE, ("distance", "> 0")),
    ("plan speed float", lambda: DrivePlan(speed=20.0), CT, ("speed", "SpeedProfile")),
    ("plan changes", lambda: DrivePlan(lane_changes=((10, 1),)), CT, ("LaneChange",)),
    ("plan random lc", lambda: DrivePlan(random_lane_changes_per_km=1e9), CE, ("random_lane",)),
    ("plan wander 5", lambda: DrivePlan(wander_std=5.0), CE, ("wander_std", "0.5")),
    ("plan offset nan", lambda: DrivePlan(lane_offset=NAN), CE, ("lane_offset", "2.0")),
    ("plan traffic -1", lambda: DrivePlan(traffic=-1), CE, ("traffic", ">= 0")),
    ("plan traffic 2.0", lambda: DrivePlan(traffic=2.0), CT, ("traffic", "int")),
    ("plan sim rate", lambda: DrivePlan(sim_rate_hz=1e9), CE, ("sim_rate_hz", "2000")),
    ("plan margin inf", lambda: DrivePlan(end_margin=INF), CE, ("end_margin",)),
    ("plan key typo", lambda: DrivePlan.from_dict({"trafic": 2}), CE, ("did you mean 'traffic'",)),
    (
        "plan order",
        lambda: DrivePlan(lane_changes=(LaneChange(50.0, 1), LaneChange(10.0, 0))),
        CE,
        ("order", "'at'"),
    ),
    ("speeds empty", lambda: SpeedProfile(speeds=(), at=()), CE, ("speeds", "non-empty")),
    ("speeds 0", lambda: SpeedProfile(speeds=(0.0,)), CE, ("speeds", "> 0")),
    ("speeds 100", lambda: SpeedProfile(speeds=(100.0,)), CE, ("speeds", "45")),
    ("speeds str", lambda: SpeedProfile(speeds=("20",)), CE, ("speeds", "numbers")),
    ("speed at nan", lambda: SpeedProfile((10.0, 20.0), (0.0, NAN)), CE, ("'at'", "finite")),
    ("speed at dec", lambda: SpeedProfile((10.0, 20.0), (0.0, 0.0)), CE, ("increase",)),
    ("speed accel", lambda: SpeedProfile(accel=100.0), CE, ("accel", "5.0")),
    ("speed var", lambda: SpeedProfile(variation=1.0), CE, ("variation", "0.2")),
    ("constant nan", lambda: constant_speed(NAN), CE, ("speeds", "> 0")),
    ("lc at -1", lambda: LaneChange(at=-1.0, to_lane=1), CE, ("'at'", ">= 0")),
    ("lc lane str", lambda: LaneChange(at=1.0, to_lane="1"), CT, ("to_lane", "int")),
    ("lc duration", lambda: LaneChange(at=1.0, to_lane=1, duration=0.1), CE, ("duration", "1.0")),
    # recording and odometry
    ("rec trigger", lambda: RecordingConfig(trigger="space"), UN, ("trigger", "'distance'")),
    (
        "rec spacing 1e-9",
        lambda: RecordingConfig(trigger="distance", trigger_spacing=1e-9),
        CE,
        ("trigger_spacing", "0.001"),
    ),
    ("rec offset 9", lambda: RecordingConfig(array_offset=9.0), CE, ("array_offset", "5.0")),
    ("rec odometry dict", lambda: RecordingConfig(odometry={}), CT, ("OdometryConfig",)),
    ("odo scale 1", lambda: OdometryConfig(scale_std=1.0), CE, ("scale_std", "0.1")),
    ("odo gnss 1e9 Hz", lambda: OdometryConfig(gnss_rate_hz=1e9), CE, ("gnss_rate_hz", "1000")),
    ("odo gnss nan", lambda: OdometryConfig(gnss_std=NAN), CE, ("gnss_std",)),
    # weather
    ("weather None", lambda: get_weather(None), CT, ("weather", "sunny")),
    ("weather typo", lambda: get_weather("rainny"), UN, ("did you mean 'rainy'", "snowy")),
    ("weather list", lambda: get_weather(["rainy"]), CT, ("weather", "str")),
    ("weather key", lambda: get_weather("rainy", rain=1.0), CE, ("'rain'",)),
    # evaluation
    ("eval step 0", lambda: EvaluationConfig(frame_step=0), CE, ("frame_step", ">= 1")),
    ("eval step 2.5", lambda: EvaluationConfig(frame_step=2.5), CT, ("frame_step", "int")),
    ("eval tol nan", lambda: EvaluationConfig(tolerance_m=NAN), CE, ("tolerance_m",)),
    ("eval desc rwa", lambda: EvaluationConfig(descriptor="rwa"), UN, ("descriptor", "'raw'")),
    ("eval paper 0", lambda: EvaluationConfig(paper_step=0), CE, ("paper_step", ">= 1")),
    # limits
    ("cap unknown", lambda: limits.override(max_rams=1).__enter__(), CE, ("max_rams", "max_bytes")),
    (
        "cap lowered",
        lambda: _with_caps(lambda: straight_route(1000.0), max_items=100),
        SL,
        ("max_items = 100", "LGPR_MAX_ITEMS"),
    ),
]


def _with_caps(call: Callable[[], Any], **caps: float) -> Any:
    with limits.override(**caps):
        return call()


@pytest.mark.parametrize(
    ("call", "exc", "words"), [c[1:] for c in CONFIG_CASES], ids=[c[0] for c in CONFIG_CASES]
)
def test_configs_refuse(tmp_path, monkeypatch, call, exc, words) -> None:
    monkeypatch.chdir(tmp_path)
    refused(call, exc, words, tmp_path)


def test_cap_from_environment(monkeypatch) -> None:
    monkeypatch.setenv("LGPR_MAX_ITEMS", "1e15")
    assert RouteConfig(segments=(Segment("straight", 1e12),)).length == 1e12
    monkeypatch.setenv("LGPR_MAX_ITEMS", "lots")
    with pytest.raises(ConfigError, match="LGPR_MAX_ITEMS must be a number > 0"):
        straight_route(10.0)


# --------------------------------------------------------------------------------------
# make_run boundary: wrong types and work caps (small world, nothing rendered)
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_world():
    return generate_world(
        WorldConfig(route=straight_route(40.0), lanes=2), np.random.default_rng(0)
    )


def _run_args(small, **change):
    args = {
        "world": small,
        "weather": get_weather("sunny"),
        "plan": DrivePlan(start_lane=0, speed=constant_speed(20.0)),
        "radar": RadarConfig(),
        "rng": np.random.default_rng(0),
    }
    args.update(change)
    return args


MAKE_RUN_CASES = [
    ("rng int", {"rng": 1}, CT, ("rng", "Generator", "default_rng")),
    ("rng RandomState", {"rng": np.random.RandomState(0)}, CT, ("rng", "Generator")),
    ("weather str", {"weather": "rainy"}, CT, ("weather", "WeatherConfig", "get_weather")),
    ("radar dict", {"radar": {"samples": 100}}, CT, ("radar", "RadarConfig")),
    ("plan dict", {"plan": {"traffic": 1}}, CT, ("plan", "DrivePlan")),
    ("world config", {"world": WorldConfig()}, CT, ("world", "generate_world")),
    ("recording str", {"recording": "distance"}, CT, ("recording", "RecordingConfig")),
    ("traffic 1e6", {"plan": DrivePlan(traffic=10**6)}, SL, ("traffic", "max_steps")),
    ("speed 0.001", {"plan": DrivePlan(speed=constant_speed(0.001))}, SL, ("speed", "max_")),
    ("lane 5 of 2", {"plan": DrivePlan(start_lane=5)}, CE, ("start_lane", "0..1")),
    ("distance 1e9", {"plan": DrivePlan(distance=1e9)}, CE, ("does not fit", "route")),
    (
        "lane change past end",
        {"plan": DrivePlan(lane_changes=(LaneChange(at=25.0, to_lane=1),))},
        CE,
        ("lane change", "end"),
    ),
    (
        "scans over the byte cap",
        {"radar": RadarConfig(samples=4096, time_window_ns=64.0)},
        SL,
        ("scans of the run", "max_bytes"),
    ),
]


@pytest.mark.parametrize(
    ("change", "exc", "words"), [c[1:] for c in MAKE_RUN_CASES], ids=[c[0] for c in MAKE_RUN_CASES]
)
def test_make_run_refuses(tmp_path, monkeypatch, small_world, change, exc, words) -> None:
    monkeypatch.chdir(tmp_path)
    args = _run_args(small_world, **change)
    if "recording" not in change:
        args["recording"] = None
    caps = {"max_bytes": 1e6} if "scans of the run" in words else {}
    refused(lambda: _with_caps(lambda: make_run(**args), **caps), exc, words, tmp_path)


# --------------------------------------------------------------------------------------
# run I/O
# --------------------------------------------------------------------------------------

N, C, S = 6, 3, 8


def _arrays(n: int = N) -> dict[str, np.ndarray]:
    xy = np.zeros((n, C, 2))
    xy[..., 0] = np.arange(n)[:, None]
    return {
        "scans": np.zeros((n, C, S), np.float32),
        "t": np.arange(n) / 126.0,
        "vehicle_pose": np.zeros((n, 3)),
        "channel_xy": xy,
        "channel_su": xy.copy(),
    }


def _run(**change) -> Run:
    return Run(**{**_arrays(), **change})


@pytest.fixture
def saved_run(tmp_path) -> Path:
    return _run(meta={"name": "r"}).save(tmp_path / "run")


def _nan_scans():
    scans = np.zeros((N, C, S), np.float32)
    scans[2, 1, 3] = np.nan
    return scans


RUN_CASES: list[tuple[str, Callable[[], Any], type[BaseException], tuple[str, ...]]] = [
    ("run scans list", lambda: _run(scans=[[[0.0]]]), RunFormatError, ("scans", "numpy array")),
    ("run scans 2d", lambda: _run(scans=np.zeros((N, C), np.float32)), RunFormatError, ("shape",)),
    (
        "run scans float64",
        lambda: _run(scans=np.zeros((N, C, S))),
        RunFormatError,
        ("scans", "float32 or uint8"),
    ),
    (
        "run scans empty",
        lambda: _run(scans=np.zeros((0, C, S), np.float32)),
        RunFormatError,
        ("all > 0",),
    ),
    ("run t shape", lambda: _run(t=np.zeros(N + 1)), RunFormatError, ("t", "shape (6,)")),
    ("run t nan", lambda: _run(t=np.full(N, np.nan)), RunFormatError, ("t", "NaN")),
    ("run t back", lambda: _run(t=np.arange(N)[::-1] * 1.0), RunFormatError, ("non-decreasing",)),
    ("run t int", lambda: _run(t=np.arange(N)), RunFormatError, ("t", "float64")),
    ("run pose 2", lambda: _run(vehicle_pose=np.zeros((N, 2))), RunFormatError, ("(6, 3)",)),
    ("run xy inf", lambda: _run(channel_xy=np.full((N, C, 2), np.inf)), RunFormatError, ("Inf",)),
    ("run su None", lambda: _run(channel_su=None), RunFormatError, ("channel_su", "required")),
    (
        "run lane -2",
        lambda: _run(lane=np.full(N, -2, np.int16)),
        RunFormatError,
        ("lane", ">= -1"),
    ),
    ("run odo shape", lambda: _run(odometry=np.zeros((N, 3))), RunFormatError, ("odometry",)),
    ("run meta list", lambda: _run(meta=[1]), RunFormatError, ("meta", "dict")),
    ("run meta nan", lambda: _run(meta={"x": NAN}), RunFormatError, ("meta['x']", "NaN")),
    ("run meta key", lambda: _run(meta={1: 2}), RunFormatError, ("keys must be str",)),
    ("run meta obj", lambda: _run(meta={"a": object()}), RunFormatError, ("JSON-ready",)),
    ("run slice empty", lambda: _run().slice(4, 2), RunFormatError, ("slice(4, 2)", "empty")),
    (
        "run check_finite",
        lambda: _run(scans=_nan_scans()).check_finite(),
        RunFormatError,
        ("1 NaN or inf", "scan 2", "channel 1"),
    ),
]


@pytest.mark.parametrize(
    ("call", "exc", "words"), [c[1:] for c in RUN_CASES], ids=[c[0] for c in RUN_CASES]
)
def test_runs_refuse(tmp_path, monkeypatch, call, exc, words) -> None:
    monkeypatch.chdir(tmp_path)
    refused(call, exc, words, tmp_path)


def _writer(tmp: Path, **change):
    args = {"n_scans": N, "channels": C, "samples": S, "dtype": np.float32}
    args.update(change)
    return RunWriter(tmp / "w", args["n_scans"], args["channels"], args["samples"], args["dtype"])


WRITER_CASES = [
    ("writer n 0", {"n_scans": 0}, RunFormatError, ("n_scans", "positive int")),
    ("writer C float", {"channels": 3.0}, RunFormatError, ("channels", "positive int")),
    ("writer S bool", {"samples": True}, RunFormatError, ("samples", "positive int")),
    ("writer dtype", {"dtype": np.float64}, RunFormatError, ("dtype", "float32 or uint8")),
]


@pytest.mark.parametrize(
    ("change", "exc", "words"), [c[1:] for c in WRITER_CASES], ids=[c[0] for c in WRITER_CASES]
)
def test_writer_refuses(tmp_path, change, exc, words) -> None:
    refused(lambda: _writer(tmp_path, **change), exc, words, tmp_path)


def _write_chunk(tmp: Path, chunk: Any, start: int = 0) -> None:
    with RunWriter(tmp / "w", N, C, S, np.float32) as w:
        w.write_scans(start, chunk)


CHUNK_CASES = [
    ("chunk list", [[0.0]], 0, ("chunk", "numpy array")),
    ("chunk shape", np.zeros((2, C, S + 1), np.float32), 0, ("chunk", "shape (k, 3, 8)")),
    ("chunk dtype", np.zeros((2, C, S)), 0, ("chunk dtype", "float32")),
    ("chunk past end", np.zeros((2, C, S), np.float32), 5, ("5:7", "0:6")),
    ("chunk negative", np.zeros((2, C, S), np.float32), -1, ("-1:1", "0:6")),
    ("chunk nan", np.full((2, C, S), np.nan, np.float32), 0, ("NaN or Inf",)),
]


@pytest.mark.parametrize(
    ("chunk", "start", "words"), [c[1:] for c in CHUNK_CASES], ids=[c[0] for c in CHUNK_CASES]
)
def test_writer_chunks_refused_and_nothing_left(tmp_path, chunk, start, words) -> None:
    refused(lambda: _write_chunk(tmp_path, chunk, start), RunFormatError, words, tmp_path)


def _tamper(folder: Path, how: str) -> None:
    manifest = json.loads((folder / "manifest.json").read_text())
    if how == "truncate":
        p = folder / "scans.npy"
        p.write_bytes(p.read_bytes()[:-4])
    elif how == "flip":
        p = folder / "t.npy"
        b = bytearray(p.read_bytes())
        b[-1] ^= 0xFF
        p.write_bytes(bytes(b))
    elif how == "missing":
        (folder / "t.npy").unlink()
    elif how == "version":
        manifest["format_version"] = 2
        (folder / "manifest.json").write_text(json.dumps(manifest))
    elif how == "json":
        (folder / "manifest.json").write_text("{not json")
    elif how == "traversal":
        manifest["arrays"]["t"]["file"] = "../t.npy"
        (folder / "manifest.json").write_text(json.dumps(manifest))
    elif how == "extra key":
        manifest["extra"] = 1
        (folder / "manifest.json").write_text(json.dumps(manifest))
    elif how == "unknown array":
        manifest["arrays"]["ghost"] = manifest["arrays"]["t"]
        (folder / "manifest.json").write_text(json.dumps(manifest))
    elif how == "bool version":
        manifest["format_version"] = True
        (folder / "manifest.json").write_text(json.dumps(manifest))


LOAD_CASES = [
    ("truncate", ("scans.npy", "truncated")),
    ("flip", ("t.npy", "sha256")),
    ("missing", ("t.npy", "missing")),
    ("version", ("format_version 2", "supports 1")),
    ("json", ("manifest.json", "not valid JSON")),
    ("traversal", ("bad entry", "'t'")),
    ("extra key", ("keys must be",)),
    ("unknown array", ("unknown arrays", "ghost")),
    ("bool version", ("format_version True",)),
]


@pytest.mark.parametrize(("how", "words"), LOAD_CASES, ids=[c[0] for c in LOAD_CASES])
def test_tampered_runs_refused_on_load(saved_run, how, words) -> None:
    _tamper(saved_run, how)
    refused(lambda: Run.load(saved_run), RunFormatError, words, saved_run.parent)


def test_load_missing_folder(tmp_path) -> None:
    refused(lambda: Run.load(tmp_path / "nope"), RunNotFoundError, ("no run folder",), tmp_path)


def _foreign(folder: Path, kind: str) -> Path:
    target = folder / "out"
    target.mkdir()
    if kind == "user manifest":
        (target / "manifest.json").write_text('{"project": "mine"}')
        (target / "thesis.tex").write_text("years of work")
    elif kind == "run plus user file":
        shutil.rmtree(target)
        _run().save(target)
        (target / "notes.txt").write_text("mine")
    elif kind == "tampered run":
        shutil.rmtree(target)
        _run().save(target)
        _tamper(target, "flip")
    elif kind == "no manifest":
        (target / "data.csv").write_text("1,2")
    elif kind == "file":
        target.rmdir()
        target.write_text("a file")
    elif kind == "symlink":
        target.rmdir()
        (folder / "elsewhere").mkdir()
        target.symlink_to(folder / "elsewhere")
    elif kind == "fake version":
        (target / "manifest.json").write_text('{"format_version": 1}')
        (target / "keep.bin").write_bytes(b"\0")
    return target


OVERWRITE_CASES = [
    ("user manifest", ("not verifiably", "nothing was deleted")),
    ("run plus user file", ("does not list", "notes.txt")),
    ("tampered run", ("not verifiably", "sha256")),
    ("no manifest", ("without manifest.json",)),
    ("file", ("not a folder",)),
    ("symlink", ("not a folder",)),
    ("fake version", ("not verifiably", "keys must be")),
]


@pytest.mark.parametrize(("kind", "words"), OVERWRITE_CASES, ids=[c[0] for c in OVERWRITE_CASES])
def test_overwrite_refuses_anything_but_our_run(tmp_path, kind, words) -> None:
    target = _foreign(tmp_path, kind)
    refused(lambda: _run().save(target, overwrite=True), RunExistsError, words, tmp_path)


def test_grounded_export_refuses_a_folder_with_other_files(tmp_path) -> None:
    from lgpr_sim.grounded import export_grounded

    target = tmp_path / "g"
    export_grounded(_run(), target)
    (target / "thesis.tex").write_text("mine")
    refused(
        lambda: export_grounded(_run(), target, overwrite=True),
        RunExistsError,
        ("thesis.tex", "nothing was deleted"),
        tmp_path,
    )


def test_existing_run_needs_overwrite(saved_run) -> None:
    refused(lambda: _run().save(saved_run), RunExistsError, ("overwrite=True",), saved_run.parent)


def test_overwrite_of_our_run_works(saved_run) -> None:
    new = _run(meta={"name": "new"})
    new.save(saved_run, overwrite=True)
    assert Run.load(saved_run).meta["name"] == "new"
    assert sorted(p.name for p in saved_run.parent.iterdir()) == ["run"]


def _crash_between_renames(target: Path) -> None:
    """What a kill between an overwrite's two renames leaves: ``.old`` and a finished staging."""
    pid = 2**22 + 12345  # not a running process (pid_max is 2**22 at most)
    os.replace(target, target.parent / f".{target.name}.{pid}.deadbeef.old")
    _run(meta={"name": "staged"}).save(target.parent / "staged")
    os.replace(target.parent / "staged", target.parent / f".{target.name}.{pid}.abc.partial")


def test_crash_between_renames_is_recovered_on_open(saved_run) -> None:
    _crash_between_renames(saved_run)
    with pytest.warns(RuntimeWarning, match="restored"):
        run = Run.load(saved_run)
    assert run.meta["name"] == "r"
    assert sorted(p.name for p in saved_run.parent.iterdir()) == ["run"]


def test_crash_between_renames_is_recovered_on_write(saved_run) -> None:
    _crash_between_renames(saved_run)
    with pytest.warns(RuntimeWarning, match="restored"):
        with pytest.raises(RunExistsError, match="overwrite=True"):
            _run().save(saved_run)  # recovery first: the old run is back, so it exists
    assert Run.load(saved_run).meta["name"] == "r"


def test_crash_after_second_rename_cleans_old(saved_run) -> None:
    old = saved_run.parent / f".{saved_run.name}.{2**22 + 7}.cafe.old"
    shutil.copytree(saved_run, old)
    with pytest.warns(RuntimeWarning, match="deleted"):
        Run.load(saved_run)
    assert not old.exists()


def test_live_writer_staging_is_left_alone(saved_run) -> None:
    live = saved_run.parent / f".{saved_run.name}.{os.getppid()}.xyz.partial"
    live.mkdir()
    Run.load(saved_run)
    assert live.exists()


# suite.json


def _suite(tmp: Path, text: str | None) -> Path:
    folder = tmp / "suite"
    folder.mkdir()
    _run().save(folder / "map")
    _run().save(folder / "q")
    if text is not None:
        (folder / "suite.json").write_text(text)
    return folder


SUITE_CASES = [
    ("no suite.json", None, RunNotFoundError, ("suite.json", "missing")),
    ("corrupt", "{oops", RunFormatError, ("suite.json", "not valid JSON")),
    ("no map_of", "{}", RunFormatError, ("suite.json", "map_of")),
    ("map_of list", '{"map_of": ["q", "map"]}', RunFormatError, ("map_of", "got list")),
    ("map_of empty", '{"map_of": {}}', RunFormatError, ("map_of", "non-empty")),
    ("map_of int", '{"map_of": {"q": 3}}', RunFormatError, ("map_of entries", "3")),
    ("traversal", '{"map_of": {"q": "../map"}}', RunFormatError, ("run folder names",)),
    ("top list", "[1]", RunFormatError, ("map_of",)),
    ("unknown run", '{"map_of": {"q": "nomap"}}', RunNotFoundError, ("nomap",)),
]


@pytest.mark.parametrize(
    ("text", "exc", "words"), [c[1:] for c in SUITE_CASES], ids=[c[0] for c in SUITE_CASES]
)
def test_suite_index_refused(tmp_path, text, exc, words) -> None:
    from lgpr_eval.commands.suite import load_suite

    folder = _suite(tmp_path, text)
    refused(lambda: load_suite(folder), exc, words, tmp_path)


# --------------------------------------------------------------------------------------
# CLI (in process; every case exits with status 2 and a one-line message)
# --------------------------------------------------------------------------------------

SIM = ["simulate", "--length", "40", "--lanes", "2"]
CLI_CASES = [
    ("slice nan", ["show", "RUN", "--out", "OUT", "--slice-ns", "nan"], ("--slice-ns", "finite")),
    ("slice inf", ["show", "RUN", "--out", "OUT", "--slice-ns", "inf"], ("--slice-ns", "finite")),
    ("slice 1e9", ["show", "RUN", "--out", "OUT", "--slice-ns", "1e9"], ("time_ns", "must be in")),
    ("slice -50", ["show", "RUN", "--out", "OUT", "--slice-ns", "-50"], ("time_ns", "must be in")),
    ("channel 99", ["show", "RUN", "--out", "OUT", "--channel", "99"], ("channel", "[0, 2]")),
    ("channel -1", ["show", "RUN", "--out", "OUT", "--channel", "-1"], ("--channel", ">= 0")),
    ("show no run", ["show", "NORUN", "--out", "OUT"], ("no run folder",)),
    ("show nan run", ["show", "NANRUN", "--out", "OUT"], ("NaN or inf samples", "scan 2")),
    ("speed 0.001", [*SIM, "--speed", "0.001", "--out", "OUT"], ("drive", "max_")),
    ("speed nan", [*SIM, "--speed", "nan", "--out", "OUT"], ("--speed", "finite")),
    ("speed -2", [*SIM, "--speed", "-2", "--out", "OUT"], ("--speed", "> 0")),
    ("speed text", [*SIM, "--speed", "fast", "--out", "OUT"], ("--speed", "number")),
    ("length 1e9", ["simulate", "--length", "1e9", "--out", "OUT"], ("route polyline",)),
    ("length 0", ["simulate", "--length", "0", "--out", "OUT"], ("--length", "> 0")),
    ("length inf", ["simulate", "--length", "inf", "--out", "OUT"], ("--length", "finite")),
    ("lanes 0", [*SIM[:3], "--lanes", "0", "--out", "OUT"], ("--lanes", ">= 1")),
    ("lanes 1e6", [*SIM[:3], "--lanes", "1000000", "--out", "OUT"], ("lanes", "<= 64")),
    ("seed -1", [*SIM, "--seed", "-1", "--out", "OUT"], ("--seed", ">= 0")),
    ("seed 1.5", [*SIM, "--seed", "1.5", "--out", "OUT"], ("--seed", "integer")),
    ("lane 9", [*SIM, "--lane", "9", "--out", "OUT"], ("start_lane 9", "0..1")),
    ("lane change bad", [*SIM, "--lane-change", "x:y", "--out", "OUT"], ("AT:LANE",)),
    ("lane change nan", [*SIM, "--lane-change", "nan:1", "--out", "OUT"], ("'at'", "finite")),
    ("wander nan", [*SIM, "--wander", "nan", "--out", "OUT"], ("--wander", "finite")),
    ("wander 9", [*SIM, "--wander", "9", "--out", "OUT"], ("wander_std", "0.5")),
    ("traffic -1", [*SIM, "--traffic", "-1", "--out", "OUT"], ("--traffic", ">= 0")),
    ("traffic 1e6", [*SIM, "--traffic", "1000000", "--out", "OUT"], ("traffic", "max_steps")),
    ("weather typo", [*SIM, "--weather", "rainny", "--out", "OUT"], ("did you mean 'rainy'",)),
    ("plan typo", [*SIM, "--plan", "stedy", "--out", "OUT"], ("did you mean 'steady'",)),
    ("offset 5", [*SIM, "--lane-offset", "5", "--out", "OUT"], ("lane_offset", "2.0")),
    ("route bad", [*SIM, "--route", "loop", "--out", "OUT"], ("--route", "straight")),
    ("curved short", [*SIM, "--route", "curved", "--out", "OUT"], ("200",)),
    ("overwrite foreign", [*SIM, "--overwrite", "--out", "FOREIGN"], ("not verifiably",)),
    ("no overwrite", [*SIM, "--out", "SAVED"], ("overwrite",)),
    ("compare no suite", ["compare", "--suite", "NOSUITE", "--out", "OUT"], ("suite.json",)),
    ("compare bad json", ["compare", "--suite", "BADSUITE", "--out", "OUT"], ("not valid JSON",)),
    ("frame step 0", ["compare", "--frame-step", "0", "--out", "OUT"], ("--frame-step", ">= 1")),
    ("tolerance nan", ["compare", "--tolerance", "nan", "--out", "OUT"], ("--tolerance",)),
    ("map speed 0", ["suite", "--map-speed", "0", "--out", "OUT"], ("--map-speed", "> 0")),
    ("suite exists", ["suite", "--out", "SUITE"], ("suite.json", "--overwrite")),
    ("unknown command", ["simulat"], ("invalid choice",)),
]


@pytest.fixture
def cli_tree(tmp_path) -> dict[str, str]:
    saved = _run().save(tmp_path / "saved")
    nan_run = tmp_path / "nanrun"
    _run(scans=np.ones((N, C, S), np.float32)).save(nan_run)
    raw = np.lib.format.open_memmap(nan_run / "scans.npy", mode="r+")
    raw[2, 0, 0] = np.nan  # a NaN written behind our back, manifest updated to match
    raw.flush()
    del raw
    from lgpr_sim.atomic_io import file_sha256

    manifest = json.loads((nan_run / "manifest.json").read_text())
    manifest["arrays"]["scans"]["sha256"] = file_sha256(nan_run / "scans.npy")
    (nan_run / "manifest.json").write_text(json.dumps(manifest))
    foreign = _foreign(tmp_path, "user manifest")
    bad = tmp_path / "badsuite"
    bad.mkdir()
    (bad / "suite.json").write_text("{oops")
    suite = tmp_path / "suite"
    suite.mkdir()
    (suite / "suite.json").write_text('{"map_of": {"q": "map"}}')
    return {
        "RUN": str(saved),
        "SAVED": str(saved),
        "NANRUN": str(nan_run),
        "NORUN": str(tmp_path / "norun"),
        "OUT": str(tmp_path / "figs"),
        "FOREIGN": str(foreign),
        "NOSUITE": str(tmp_path / "nosuite"),
        "BADSUITE": str(bad),
        "SUITE": str(suite),
    }


@pytest.mark.parametrize(
    ("argv", "words"), [c[1:] for c in CLI_CASES], ids=[c[0] for c in CLI_CASES]
)
def test_cli_refuses(tmp_path, capsys, cli_tree, argv, words) -> None:
    argv = [cli_tree.get(a, a) for a in argv]
    assert refused(lambda: main(argv), SystemExit, (), tmp_path) == "2"
    err = capsys.readouterr().err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("lgpr-sim"), err
    for word in words:
        assert word in last, f"{word!r} not in {last!r}"


# --------------------------------------------------------------------------------------
# localizers (a tiny map: 30 scans of 3 channels x 16 samples)
# --------------------------------------------------------------------------------------

MAP_N, MAP_C, MAP_S = 30, 3, 16


@pytest.fixture(scope="module")
def tiny_map() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(1)
    return rng.standard_normal((MAP_N, MAP_C, MAP_S)).astype(np.float32), np.arange(MAP_N) * 0.5


def _build(name: str, tiny_map, **settings):
    from localizers.registry import LocalizerSettings, build_localizer

    scans, positions = tiny_map
    return build_localizer(
        name, scans, positions, rng=np.random.default_rng(0), settings=LocalizerSettings(**settings)
    )


def _scan(value: float = 0.0, shape: tuple[int, ...] = (MAP_C, MAP_S)) -> np.ndarray:
    return np.full(shape, value, np.float32)


LOCALIZER_NAMES = ("sequence", "particle_filter", "seqslam", "hybrid")
ZERO = np.zeros(2)
BAD_UPDATES = [
    ("scan shape", lambda loc: loc.update(_scan(shape=(MAP_C, MAP_S + 1)), ZERO), ("(3, 16)",)),
    ("scan 1d", lambda loc: loc.update(_scan(shape=(MAP_S,)), ZERO), ("query scan", "(3, 16)")),
    ("odo shape", lambda loc: loc.update(_scan(), np.zeros(3)), ("odometry", "(2,)")),
    ("odo nan", lambda loc: loc.update(_scan(), np.array([np.nan, 0.0])), ("odometry", "finite")),
    (
        "localize 2d",
        lambda loc: loc.localize(_scan(shape=(4, MAP_S))),
        ("query scans", "n_scans"),
    ),
    (
        "localize odo shape",
        lambda loc: loc.localize(_scan(shape=(4, MAP_C, MAP_S)), np.zeros((3, 2))),
        ("odometry", "(4, 2)"),
    ),
]


@pytest.mark.parametrize("name", LOCALIZER_NAMES)
@pytest.mark.parametrize(
    ("call", "words"), [c[1:] for c in BAD_UPDATES], ids=[c[0] for c in BAD_UPDATES]
)
def test_localizers_refuse_bad_queries(tmp_path, tiny_map, name, call, words) -> None:
    loc = _build(name, tiny_map)
    refused(lambda: call(loc), ValueError, words, tmp_path)


@pytest.mark.parametrize("name", ["sequence", "seqslam"])
@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_matchers_refuse_non_finite_scans(tmp_path, tiny_map, name, value) -> None:
    loc = _build(name, tiny_map)
    refused(lambda: loc.update(_scan(value), ZERO), ValueError, ("NaN or Inf",), tmp_path)


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_particle_filter_flags_non_finite_scans(tiny_map, value) -> None:
    """The filter's design (issue 16): such a scan is not used, and the estimate says so."""
    loc = _build("particle_filter", tiny_map)
    with hostile():
        estimate = loc.update(_scan(value), ZERO)
    assert estimate.scan_rejected == "non-finite"


@pytest.mark.parametrize("name", LOCALIZER_NAMES)
def test_batch_localize_refuses_nan_odometry(tmp_path, tiny_map, name) -> None:
    loc = _build(name, tiny_map)
    odo = np.full((4, 2), np.nan)
    call = lambda: loc.localize(_scan(shape=(4, MAP_C, MAP_S)), odo)  # noqa: E731
    refused(call, ValueError, ("odometry", "finite"), tmp_path)


def _seq(**kw):
    from localizers.sequence.matching import SequenceMatchConfig

    return SequenceMatchConfig(**kw)


def _pf(**kw):
    from localizers.particle_filter.config import ParticleFilterConfig

    return ParticleFilterConfig(**kw)


def _prior(**kw):
    from localizers.particle_filter.config import Prior

    return Prior(**{"position_m": 1.0, "std_m": 2.0, **kw})


LOCALIZER_CONFIG_CASES = [
    ("seq causal 'false'", lambda: _seq(causal="false"), CT, ("causal", "bool")),
    ("seq causal 0", lambda: _seq(causal=0), CT, ("causal", "bool")),
    ("seq v_max inf", lambda: _seq(v_max=INF), CE, ("v_max", "finite")),
    ("seq v_min '0.5'", lambda: _seq(v_min="0.5"), CT, ("v_min", "number")),
    ("seq v_min 0", lambda: _seq(v_min=0.0), CE, ("v_min", "> 0")),
    ("seq v_min > v_max", lambda: _seq(v_min=2.0), CE, ("v_min=2.0", "v_max=1.4")),
    ("seq v_step 1e-12", lambda: _seq(v_step=1e-12), SL, ("speed-ratio grid", "max_items")),
    ("seq v_step nan", lambda: _seq(v_step=NAN), CE, ("v_step", "finite")),
    ("seq dl True", lambda: _seq(dl=True), CT, ("dl", "int")),
    ("seq dl 2.5", lambda: _seq(dl=2.5), CT, ("dl", "int")),
    ("seq dl 0", lambda: _seq(dl=0), CE, ("dl", ">= 1")),
    ("seq top_k True", lambda: _seq(top_k=True), CT, ("top_k", "int")),
    ("seq nms -1", lambda: _seq(nms_radius=-1), CE, ("nms_radius", ">= 0")),
    ("seq threads 0", lambda: _seq(threads=0), CE, ("threads", ">= 1")),
    ("seq key typo", lambda: _seq_from({"dll": 3}), CE, ("dll",)),
    ("pf n 2.5", lambda: _pf(n_particles=2.5), CE, ("n_particles", "int >= 2")),
    ("pf n '100'", lambda: _pf(n_particles="100"), CE, ("n_particles", "int >= 2")),
    ("pf n 1e11", lambda: _pf(n_particles=10**11), SL, ("particle state", "max_bytes")),
    ("pf history 2.5", lambda: _pf(history=2.5), CE, ("history", "int >= 1")),
    ("pf temperature inf", lambda: _pf(temperature=INF), CE, ("temperature", "finite")),
    ("pf motion inf", lambda: _pf(motion_noise_frac=INF), CE, ("motion_noise_frac", "finite")),
    ("pf lateral inf", lambda: _pf(max_lateral_m=INF), CE, ("max_lateral_m", "finite")),
    ("pf mode_bin 0", lambda: _pf(mode_bin_m=0.0), CE, ("mode_bin_m", "> 0")),
    ("pf persist -1", lambda: _pf(switch_persist_lengths=-1.0), CE, ("switch_persist_lengths",)),
    ("pf looks 0", lambda: _pf(looks_before_fix=0.0), CE, ("looks_before_fix", "> 0")),
    ("pf looks nan", lambda: _pf(looks_before_fix=NAN), CE, ("looks_before_fix", "finite")),
    ("pf descriptor rwa", lambda: _pf(descriptor="rwa"), UN, ("descriptor", "did you mean 'raw'")),
    ("pf mode 3d", lambda: _pf(mode="3d"), CE, ("mode", "'2d'")),
    ("pf resampler", lambda: _pf(resampler="best"), CE, ("resampler", "systematic")),
    ("prior std inf", lambda: _prior(std_m=INF), CE, ("std_m", "finite")),
    ("prior pos nan", lambda: _prior(position_m=NAN), CE, ("position_m", "finite")),
]


def _seq_from(data):
    from localizers.sequence.matching import SequenceMatchConfig

    return SequenceMatchConfig.from_dict(data)


@pytest.mark.parametrize(
    ("call", "exc", "words"),
    [c[1:] for c in LOCALIZER_CONFIG_CASES],
    ids=[c[0] for c in LOCALIZER_CONFIG_CASES],
)
def test_localizer_configs_refuse(tmp_path, call, exc, words) -> None:
    refused(call, exc, words, tmp_path)


def _metric(name: str):
    from localizers import metrics

    return getattr(metrics, name)


METRIC_CASES = [
    (
        "recall nan truth",
        lambda: _metric("recall_at_k")(np.zeros((2, 3)), np.array([NAN, 0.0]), ks=(1,)),
        ("true positions", "finite"),
    ),
    (
        "recall frames nan",
        lambda: _metric("recall_at_k_frames")(np.zeros((2, 3)), np.array([NAN, 0.0]), ks=(1,)),
        ("true positions", "finite"),
    ),
    (
        "nearest nan truth",
        lambda: _metric("nearest_map_indices")(np.array([NAN, 1.0]), np.arange(5.0)),
        ("true positions", "finite"),
    ),
    (
        "nearest nan map",
        lambda: _metric("nearest_map_indices")(np.array([1.0]), np.array([0.0, NAN])),
        ("map positions", "finite"),
    ),
    (
        "track nan truth",
        lambda: _metric("track_errors")(np.array([1.0, 2.0]), np.array([NAN, 2.0])),
        ("true positions", "finite"),
    ),
    (
        "track inf lateral",
        lambda: _metric("track_errors")(
            np.array([1.0]), np.array([1.0]), true_lateral=np.array([INF])
        ),
        ("true lateral", "finite"),
    ),
    (
        "recall ks 0",
        lambda: _metric("recall_at_k")(np.zeros((2, 3)), np.zeros(2), ks=(0,)),
        ("ks", "[1, K=3]"),
    ),
    (
        "recall shapes",
        lambda: _metric("recall_at_k")(np.zeros((2, 3)), np.zeros(3), ks=(1,)),
        ("candidates must be (n, K)",),
    ),
]


@pytest.mark.parametrize(
    ("call", "words"), [c[1:] for c in METRIC_CASES], ids=[c[0] for c in METRIC_CASES]
)
def test_metrics_refuse(tmp_path, call, words) -> None:
    refused(call, ValueError, words, tmp_path)


BAD_BUILDS = [
    ("unknown localizer", lambda m: _build("sequense", m), UN, ("did you mean 'sequence'",)),
    ("localizer int", lambda m: _build(3, m), CT, ("localizer", "sequence")),
    ("descriptor typo", lambda m: _build("sequence", m, descriptor="rwa"), UN, ("'raw'",)),
    (
        "pf mode_bin 1e-12",
        lambda m: _build("particle_filter", m, configs={"particle_filter": _pf(mode_bin_m=1e-12)}),
        SL,
        ("mode bins", "max_items"),
    ),
    (
        "seq v_step tiny",
        lambda m: _build("sequence", m, configs={"sequence": _seq(v_step=1e-9)}),
        SL,
        ("speed-ratio grid",),
    ),
]


@pytest.mark.parametrize(
    ("call", "exc", "words"), [c[1:] for c in BAD_BUILDS], ids=[c[0] for c in BAD_BUILDS]
)
def test_localizer_builds_refuse(tmp_path, tiny_map, call, exc, words) -> None:
    refused(lambda: call(tiny_map), exc, words, tmp_path)


# --------------------------------------------------------------------------------------
# env
# --------------------------------------------------------------------------------------

ENV_WORLD = {"route": {"segments": [{"kind": "straight", "length": 150.0}]}, "lanes": 3}
ENV_RADAR = {"samples": 96, "time_window_ns": 16.0}


def _env_config(**change):
    from envs.config import LGPREnvConfig

    return LGPREnvConfig.from_dict({"world": ENV_WORLD, "radar": ENV_RADAR, **change})


ENV_CONFIG_CASES = [
    ("world str", {"world": "straight"}, CT, ("WorldConfig",)),
    ("map_lane 9", {"map_lane": 9}, CE, ("map_lane", "[0, 2]")),
    ("map_speed 0", {"map_speed": 0.0}, CE, ("map_speed", "[2.0")),
    ("map weather", {"map_weather": "fogy"}, UN, ("weather", "sunny")),
    ("weather None", {"weather": None}, CT, ("weather", "str")),
    ("query lane", {"query_lane": "sideways"}, CE, ("query_lane", "other")),
    ("query lane 9", {"query_lane": 9}, CE, ("query_lane", "[0, 2]")),
    ("start range", {"start_range": [100.0, 50.0]}, CE, ("start_range",)),
    ("action mode", {"action_mode": "metta"}, UN, ("action_mode", "'meta'")),
    ("speed range", {"speed_range": [0.0, 100.0]}, CE, ("speed_range", "45")),
    ("sweeps/step 0", {"sweeps_per_step": 0}, CE, ("sweeps_per_step", ">= 1")),
    ("sweeps/step 1e9", {"sweeps_per_step": 10**9}, CE, ("sweeps_per_step", "<=")),
    ("min batch", {"min_batch": 500}, CE, ("min_batch", "buffer_size")),
    ("localizer typo", {"localizer": "particle"}, UN, ("localizer", "'particle_filter'")),
    ("samples 1e9", {"radar": {"samples": 10**9}}, SL, ("samples", "max_bytes")),
    (
        "particles 1e10",
        {"particle_filter": {"n_particles": 10**10}},
        SL,
        ("particle", "max_bytes"),
    ),
    ("end margin", {"end_margin": 1.0}, CE, ("end_margin", "must exceed")),
    ("trigger", {"recording": {"trigger": "distance"}}, CE, ("trigger", "'time'")),
    ("unknown key", {"wrold": 1}, CE, ("wrold",)),
]


@pytest.mark.parametrize(
    ("change", "exc", "words"),
    [c[1:] for c in ENV_CONFIG_CASES],
    ids=[c[0] for c in ENV_CONFIG_CASES],
)
def test_env_configs_refuse(tmp_path, monkeypatch, change, exc, words) -> None:
    monkeypatch.chdir(tmp_path)
    refused(lambda: _env_config(**change), exc, words, tmp_path)


@pytest.fixture(scope="module")
def env():
    import warnings

    from envs.lgpr_env import LGPRLocalizationEnv

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        e = LGPRLocalizationEnv(config=_env_config())
        e.reset(seed=0)
    yield e
    e.close()


RESET_CASES = [
    ("options list", [("lane", 1)], CT, ("options", "dict")),
    ("unknown option", {"kidnap": 3}, CE, ("kidnap", "kidnap_at")),
    ("lane 9", {"lane": 9}, CE, ("options['lane']", "[0, 2]")),
    ("lane str", {"lane": "1"}, CT, ("options['lane']", "int")),
    ("start_s nan", {"start_s": NAN}, CE, ("options['start_s']", "must lie")),
    ("start_s 1e9", {"start_s": 1e9}, CE, ("options['start_s']", "must lie")),
    ("start_s str", {"start_s": "10"}, CT, ("options['start_s']", "number")),
    ("kidnap_at 0", {"kidnap_at": 0}, CE, ("options['kidnap_at']", ">= 1")),
    ("kidnap_at 1.5", {"kidnap_at": 1.5}, CT, ("options['kidnap_at']", "int")),
    ("kidnap_at 1e9", {"kidnap_at": 10**9}, CE, ("options['kidnap_at']", "never comes")),
    ("unknown_start", {"unknown_start": "yes"}, CT, ("unknown_start", "bool")),
    ("weather None", {"weather": None}, CT, ("weather", "str")),
    ("weather typo", {"weather": "snowwy"}, UN, ("did you mean 'snowy'",)),
    ("world_seed -1", {"world_seed": -1}, CE, ("world_seed", ">= 0")),
]


@pytest.mark.parametrize(
    ("options", "exc", "words"), [c[1:] for c in RESET_CASES], ids=[c[0] for c in RESET_CASES]
)
def test_env_reset_refuses(tmp_path, env, options, exc, words) -> None:
    refused(lambda: env.reset(seed=1, options=options), exc, words, tmp_path)
