"""What a newcomer sees: help with defaults, --version, weather on the command line,
flag names in errors, quiet logs, file permissions."""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from lgpr_eval.cli import COMMANDS, build_parser, main
from lgpr_sim.run import Run
from lgpr_sim.weather import get_weather

TINY = ["--seed", "3", "--length", "60", "--lanes", "2"]


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


@pytest.mark.parametrize("command", [c.name for c in COMMANDS])
def test_every_option_has_help_and_shows_its_default(command) -> None:
    sub = _subparsers()[command]
    text = sub.format_help()
    for action in sub._actions:
        assert action.help, f"{command} {action.option_strings or action.dest} has no help"
        default = action.default
        if not action.option_strings or action.required or action.dest == "help":
            continue
        if default is None or default is False or default == [] or default == argparse.SUPPRESS:
            continue
        assert f"(default: {default})" in " ".join(text.split()), (command, action.dest)


def test_help_shows_concrete_defaults() -> None:
    subs = _subparsers()
    flat = {name: " ".join(p.format_help().split()) for name, p in subs.items()}
    assert "lanes of the road (default: 4)" in flat["simulate"]
    assert "world and run seed (default: 0)" in flat["suite"]
    assert "(default: 600.0)" in flat["demo"]  # the demo's own route length
    assert "(default: out/demo)" in flat["demo"]
    assert "--overwrite replace an existing run folder" in flat["simulate"]
    assert "rain_mm=20,hours_since_rain=6" in flat["simulate"]
    # suite/compare/demo build the standard plans: no driving options that they would ignore
    for name in ("suite", "compare", "demo"):
        assert "--plan" not in flat[name] and "--weather" not in flat[name]


def test_version_comes_from_the_package_metadata() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "lgpr_eval.cli", "--version"], capture_output=True, text=True
    )
    assert done.returncode == 0
    assert done.stdout.strip() == f"lgpr-sim {importlib.metadata.version('lgpr-sim')}"


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--set", "rain=20"], "--set: unknown key 'rain' (did you mean 'rain_mm'?)"),
        (["--set", "rain_mm=lots"], "--set rain_mm: expected a number, got 'lots'"),
        (["--set", "rain_mm"], "--set: expected KEY=VALUE, got 'rain_mm'"),
        (["--set", "rain_mm=-1"], "--set: rain_mm must be finite and >= 0"),
        (["--set", "frozen_depth=0.3"], "--set: frozen_depth 0.3 m needs temperature_c <= 0"),
        (["--weather", "rainyy"], "--weather: unknown weather preset 'rainyy'"),
        (["--lane", "7"], "start_lane 7 is out of range: the road has lanes 0..1 (set by --lane"),
        # refused by the option's argparse type, before any config is built
        (["--lanes", "0"], "argument --lanes: expected an integer >= 1, got '0'"),
        (["--length", "-5"], "argument --length: expected a number > 0"),
        (
            ["--lane-offset", "9"],
            "lane_offset [m] must lie in [-2.0, 2.0], got 9.0 (set by --lane-offset)",
        ),
        (["--speed", "-2"], "argument --speed: expected a number > 0"),
    ],
)
def test_bad_weather_and_plan_options_name_their_flag(tmp_path, capsys, extra, message) -> None:
    with pytest.raises(SystemExit) as stop:
        main(["simulate", *TINY, *extra, "--out", str(tmp_path / "x")])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]  # argparse prints its usage line first
    assert last.startswith("lgpr-sim simulate: error: ") and message in last
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ({"rain_mm": 20, "hours_since_rainn": 3}, "unknown key 'hours_since_rainn' (did you mean"),
        ([1, 2], "expected a JSON object, got list"),
        ("{not json", "cannot read a JSON object"),
    ],
)
def test_bad_weather_file_names_the_file(tmp_path, capsys, content, message) -> None:
    path = tmp_path / "w.json"
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    with pytest.raises(SystemExit):
        main(["simulate", *TINY, "--weather-file", str(path), "--out", str(tmp_path / "x")])
    assert f"--weather-file {path}: {message}" in capsys.readouterr().err


def test_weather_preset_then_file_then_set(tmp_path) -> None:
    from lgpr_eval.commands.cli_args import weather_from_args

    path = tmp_path / "w.json"
    path.write_text(json.dumps({"rain_mm": 20, "hours_since_rain": 3}))
    sets = "--set hours_since_rain=6,temperature_c=4 --set surface_water_mm=0.5".split()
    args = _subparsers()["simulate"].parse_args(
        [*TINY, *"--out x --weather rainy --weather-file".split(), str(path), *sets]
    )
    weather = weather_from_args(args)
    rainy = get_weather("rainy")
    assert weather.rain_mm == 20.0 and isinstance(weather.rain_mm, float)  # JSON int -> float
    assert weather.hours_since_rain == 6.0  # --set wins over the file
    assert (weather.temperature_c, weather.surface_water_mm) == (4.0, 0.5)
    assert weather.infiltration_depth == rainy.infiltration_depth  # the rest from the preset
    assert weather.name == "rainy"


def test_simulate_records_the_set_weather_with_normal_permissions(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    old = os.umask(0o022)
    try:
        assert main(["simulate", *TINY, "--set", "rain_mm=12.5", "--out", str(out)]) == 0
    finally:
        os.umask(old)
    assert Run.load(out).meta["weather"]["rain_mm"] == 12.5
    assert out.stat().st_mode & 0o777 == 0o755  # not mkdtemp's 0o700
    with pytest.raises(SystemExit):
        main(["simulate", *TINY, "--out", str(out)])
    assert "already holds a run; pass --overwrite to replace it" in capsys.readouterr().err


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_committed_folders_follow_the_umask(tmp_path, umask) -> None:
    from lgpr_sim.atomic_io import AtomicFolder

    old = os.umask(umask)
    try:
        with AtomicFolder(tmp_path / "f", overwrite=False, marker="m") as folder:
            (folder.staging / "m").write_text("x")
            folder.commit()
    finally:
        os.umask(old)
    assert (tmp_path / "f").stat().st_mode & 0o777 == 0o777 & ~umask


def test_progress_bars_in_a_log_are_overall_only(capsys) -> None:
    from lgpr_common.progress import label, progress_bar

    assert label(False, "x") is None and label(True, "x") == "x" and label("rainy", "x") == "rainy"
    assert not sys.stderr.isatty()  # pytest captures stderr: the non-terminal case
    for _ in progress_bar(range(50), progress="rainy: sequence", default="x", unit="scan"):
        pass
    assert capsys.readouterr().err == ""  # per-run bars stay silent in a log
    for _ in progress_bar(range(3), progress=True, default="compare", overall=True):
        pass
    err = capsys.readouterr().err
    assert "compare" in err and "3/3" in err and len(err) < 300


def test_demo_in_a_log_prints_the_table_then_the_paths(tmp_path) -> None:
    out = tmp_path / "demo"
    done = subprocess.run(
        [
            sys.executable,
            *"-m lgpr_eval.cli demo --length 80 --lanes 2 --no-curved".split(),
            *"--frame-step 10 --out".split(),
            str(out),
        ],
        capture_output=True,
        text=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert done.returncode == 0, done.stderr
    assert len(done.stderr) < 2000, done.stderr  # a few bar lines, no redraw flood
    assert "suite: 100%" in done.stderr and "compare: 100%" in done.stderr
    lines = done.stdout.splitlines()
    head = next(i for i, line in enumerate(lines) if line.startswith("query "))
    assert "chance" in lines[head] and lines[head - 1].startswith("R@1: every 10th scan")
    tail = lines[lines.index("wrote:") + 1 :]
    assert len(tail) >= 10 and all(Path(p.strip()).is_file() for p in tail)
    assert {"plan_view.png", "summary.json", "comparison.md"} <= {Path(p).name for p in tail}


@pytest.mark.parametrize(
    ("command", "extra", "flag"),
    [
        ("compare", ["--frame-step", "0"], "--frame-step"),
        ("demo", ["--tolerance", "-1"], "--tolerance"),
        ("suite", ["--map-speed", "-3"], "--map-speed"),
    ],
)
def test_bad_evaluation_options_fail_before_any_run_is_built(
    tmp_path, capsys, monkeypatch, command, extra, flag
) -> None:
    import lgpr_sim.driving.recording as recording

    def no_runs(*args, **kwargs):
        raise AssertionError("a run was rendered before the options were checked")

    monkeypatch.setattr(recording, "make_run", no_runs)
    with pytest.raises(SystemExit) as stop:
        main([command, *extra, "--length", "60", "--out", str(tmp_path / "x")])
    assert stop.value.code == 2
    err = capsys.readouterr().err  # argparse's type or a project check: either names the flag
    assert f"argument {flag}:" in err or f"(set by {flag})" in err


def test_chance_levels_and_table(capsys) -> None:
    from types import SimpleNamespace

    import numpy as np

    from lgpr_eval.report.cli_output import chance_levels, print_table

    su = np.stack([np.linspace(10.0, 110.0, 400), np.zeros(400)], axis=1)
    runs = {"map": SimpleNamespace(n_scans=400, array_su=su)}
    levels = chance_levels(runs, {"q": "map"}, tolerance_m=2.0)
    assert levels["map"] == pytest.approx((11 / 20, 4.0 / 100.0))
    row = {
        "recall_at_1": 0.5,
        "median_error_m": 1.0,
        "p95_error_m": 3.0,
        "first_fix_s": None,
        "recovery_s": 2.5,
        "latency_median_ms": 0.4,
    }
    table = {
        "queries": {
            "q": {
                "map": "map",
                "paper_single_scan_recall_at_1": {"raw": 0.7},
                "localizers": {"sequence": row},
            }
        }
    }
    print_table(table, levels)
    head, line = capsys.readouterr().out.splitlines()
    assert head.split()[:4] == ["query", "sim", "R@1*", "chance"]
    assert line.split() == [
        "q",
        "0.70",
        "0.550",
        "sequence",
        "0.50",
        "0.040",
        "1.00",
        "3.00",
        "-",
        "2.5",
        "0.40",
    ]
