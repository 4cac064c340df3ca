"""Bad input through the real ``lgpr-sim`` process, and writes killed with SIGKILL (issue 15).

Each case runs a subprocess with a timeout. The kill cases stop a real write
with ``kill -9`` at three moments (while scans stream; between the two renames
of an overwrite; after them, before the old run is deleted) and check that the
next open or write recovers: the old run is back (or the new one is in place)
and no hidden ``.NAME.*`` folder is left.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from disk_state import tree_hash

from lgpr_sim.run import Run

TIMEOUT_S = 120
SMALL = ["--length", "40", "--lanes", "2", "--seed", "3"]
ENV = {**os.environ, "MPLBACKEND": "Agg", "PYTHONWARNINGS": "ignore"}


def lgpr_sim(*argv: str, timeout: float = TIMEOUT_S) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "lgpr_eval.cli", *argv],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=ENV,
    )


def _run(n: int = 6, name: str = "old") -> Run:
    xy = np.zeros((n, 3, 2))
    xy[..., 0] = np.arange(n)[:, None]
    return Run(
        scans=np.ones((n, 3, 8), np.float32),
        t=np.arange(n) / 126.0,
        vehicle_pose=np.zeros((n, 3)),
        channel_xy=xy,
        channel_su=xy.copy(),
        meta={"name": name},
    )


def _one_line_error(proc: subprocess.CompletedProcess, *words: str) -> None:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    for word in words:
        assert word in last, last


def test_overwrite_of_a_user_folder_deletes_nothing(tmp_path) -> None:
    user = tmp_path / "mine"
    user.mkdir()
    (user / "manifest.json").write_text('{"my": "own manifest"}')
    (user / "results.csv").write_text("1,2,3")
    before = tree_hash(tmp_path)
    proc = lgpr_sim("simulate", *SMALL, "--overwrite", "--out", str(user))
    _one_line_error(proc, "not verifiably", "nothing was deleted")
    assert tree_hash(tmp_path) == before


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["simulate", "--length", "1e9", "--out", "X"], ("route polyline", "LGPR_MAX_ITEMS")),
        (["simulate", "--speed", "0.001", "--out", "X"], ("drive", "max_items")),
        (["show", "NANRUN", "--out", "FIGS"], ("NaN or inf samples",)),
        (["show", "RUN", "--out", "FIGS", "--slice-ns", "nan"], ("--slice-ns", "finite")),
    ],
    ids=["length 1e9", "speed 0.001", "nan run", "slice nan"],
)
def test_cli_process_refuses(tmp_path, argv, words) -> None:
    good = _run().save(tmp_path / "run")
    nan_scans = np.ones((6, 3, 8), np.float32)
    nan_scans[2, 1, 1] = np.nan
    bad = Run(
        **{
            **{k: getattr(_run(), k) for k in ("t", "vehicle_pose", "channel_xy")},
            "channel_su": _run().channel_su,
            "scans": nan_scans,
        }
    )
    # RunWriter refuses NaN scans, so write this one by hand, as a foreign tool might.
    from lgpr_sim.atomic_io import canonical_json, file_sha256, write_npy

    folder = tmp_path / "nanrun"
    folder.mkdir()
    arrays = {}
    for name in ("scans", "t", "vehicle_pose", "channel_xy", "channel_su"):
        value = getattr(bad, name)
        path = write_npy(folder / f"{name}.npy", value)
        arrays[name] = {
            "file": path.name,
            "shape": list(value.shape),
            "dtype": value.dtype.str,
            "sha256": file_sha256(path),
            "bytes": path.stat().st_size,
        }
    manifest = {"format_version": 1, "arrays": arrays, "meta": {}}
    (folder / "manifest.json").write_bytes(canonical_json(manifest))
    names = {"RUN": str(good), "NANRUN": str(folder), "FIGS": str(tmp_path / "figs")}
    names["X"] = str(tmp_path / "x")
    before = tree_hash(tmp_path)
    proc = lgpr_sim(*[names.get(a, a) for a in argv])
    _one_line_error(proc, *words)
    assert tree_hash(tmp_path) == before


def test_suite_keeps_the_world_description(tmp_path) -> None:
    from lgpr_eval.cli import main
    from lgpr_sim.driving import build_standard_suite
    from lgpr_sim.radar import RadarConfig
    from lgpr_sim.route import straight_route
    from lgpr_sim.world import World, WorldConfig

    suite = build_standard_suite(
        WorldConfig(route=straight_route(60.0), lanes=1),
        np.random.default_rng(0),
        radar=RadarConfig(samples=64, time_window_ns=16.0),
        speed=20.0,
        curved=False,
    )
    run = suite.runs["map"]
    assert run.meta["suite_world"] == "straight"
    World.from_description(run.meta["world"])  # a description, not a name
    path = run.save(tmp_path / "map")
    assert main(["show", str(path), "--out", str(tmp_path / "figs")]) == 0
    assert (tmp_path / "figs" / "plan_view.png").is_file()


# --------------------------------------------------------------------------------------
# kill -9 mid-write
# --------------------------------------------------------------------------------------

WRITER = """
import os, signal, shutil, sys
import numpy as np
import lgpr_sim.atomic_io as aio
from lgpr_sim.run import Run
moment, target = sys.argv[1], sys.argv[2]
real_replace, real_rmtree = os.replace, shutil.rmtree
def replace(src, dst):
    real_replace(src, dst)
    if moment == "between renames" and str(dst).endswith(".old"):
        os.kill(os.getpid(), signal.SIGKILL)
def rmtree(path, *a, **k):
    if moment == "before delete" and str(path).endswith(".old"):
        os.kill(os.getpid(), signal.SIGKILL)
    real_rmtree(path, *a, **k)
aio.os.replace, aio.shutil.rmtree = replace, rmtree
n = 6
xy = np.zeros((n, 3, 2)); xy[..., 0] = np.arange(n)[:, None]
run = Run(scans=np.full((n, 3, 8), 2.0, np.float32), t=np.arange(n) / 126.0,
          vehicle_pose=np.zeros((n, 3)), channel_xy=xy, channel_su=xy.copy(), meta={"name": "new"})
run.save(target, overwrite=True)
"""


def _group_alive(pgid: int, wait_s: float) -> list[str]:
    """Processes still in group ``pgid`` after up to ``wait_s`` seconds (zombies excluded)."""
    deadline = time.monotonic() + wait_s
    while True:
        alive = []
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit():
                continue
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                alive.append(f"{entry.name} ({fields[0]})")
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.2)


def _hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


@pytest.mark.parametrize(
    ("moment", "survivor"), [("between renames", "old"), ("before delete", "new")]
)
def test_overwrite_killed_mid_commit_is_recovered(tmp_path, moment, survivor) -> None:
    target = _run().save(tmp_path / "run")
    proc = subprocess.run(
        [sys.executable, "-c", WRITER, moment, str(target)], timeout=TIMEOUT_S, env=ENV
    )
    assert proc.returncode == -signal.SIGKILL
    assert _hidden(tmp_path), "the kill should have left a hidden folder to recover"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run = Run.load(target)
    assert run.meta["name"] == survivor
    assert any("restored" in str(w.message) or "deleted" in str(w.message) for w in caught)
    assert _hidden(tmp_path) == []
    # and the next write works as usual
    _run(name="third").save(target, overwrite=True)
    assert Run.load(target).meta["name"] == "third"


def test_simulate_killed_while_streaming_leaves_old_run_and_is_cleaned(tmp_path) -> None:
    target = _run().save(tmp_path / "run")
    before = tree_hash(target)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lgpr_eval.cli",
            "simulate",
            "--length",
            "3000",
            "--lanes",
            "2",
            "--overwrite",
            "--out",
            str(target),
        ],
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + TIMEOUT_S
    staged = []
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            staged = [p for p in tmp_path.iterdir() if p.name.endswith(".partial")]
            if staged and (staged[0] / "scans.npy").exists():
                break
            time.sleep(0.05)
        assert staged, "the writer never started streaming"
        time.sleep(0.3)
        assert proc.poll() is None, "the writer finished before it could be killed"
    finally:
        proc.kill()  # SIGKILL to the writer only; its render workers die with it
        proc.wait(timeout=30)
        leftover = _group_alive(proc.pid, wait_s=15.0)
        if leftover:  # clean up the whole group before failing
            os.killpg(proc.pid, signal.SIGKILL)
    assert not leftover, f"render workers outlived their killed parent: {leftover}"
    assert tree_hash(target) == before  # the old run is untouched
    assert _hidden(tmp_path)  # the dead writer's staging folder is still there
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        assert Run.load(target).meta["name"] == "old"
    assert _hidden(tmp_path) == []
