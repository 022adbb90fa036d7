"""SIGKILL a quick sweep at random moments, again and again, then let it finish.

After every kill: each unfinished point's run.nc reads back up to its `valid_frames` (every variable,
times increasing), each finished point is intact (full checksums) and untouched by later attempts.
At the end the resumed sweep equals an uninterrupted one, run file variables and metrics, bit for bit.
The full harness (>= 20 kills) is `slow`; a short one (3 kills) runs by default.
"""

from __future__ import annotations

import copy
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from sweep_helpers import EXPERIMENT, SCENE, env, sweep, write

from experiments import points
from experiments.storage import open_run_file


def _setup(tmp: Path, n_points: int, count: int = 400, fixed_dt: float = 5.0e-4) -> Path:
    scene = copy.deepcopy(SCENE)
    scene["time"].update({"duration": 1.0, "fps": 40, "fixed_dt": fixed_dt})
    scene["objects"]["block"]["sampling"]["count"] = count
    e = copy.deepcopy(EXPERIMENT)
    e["sweep"] = [{"alias": "E", "path": "objects.block.material.E",
                   "values": [2.0e4 * (1 + i) for i in range(n_points)]}]
    e["record"] = {"fields": ["position", "velocity"], "every": 2}
    e["checkpoint"] = {"every": 0.3}
    return write(tmp, e, scene)


def _check_partial(pdir: Path) -> int:
    """The unfinished run file reads back up to its last flush; returns how many frames are valid. A file
    whose run ended (complete=1) but whose point has no DONE yet (killed while its metrics were computed)
    reads back whole; the point is redone on resume either way."""
    with open_run_file(pdir / "run.nc") as ds:
        if int(ds.attrs["complete"]) == 1:
            assert ds.attrs["status"] in ("ok", "diverged", "failed")
            assert len(ds["time"]) == ds.sizes["frame"] and np.isfinite(ds["time"].values).all()
        else:
            assert int(ds.attrs["complete"]) == 0
        for name in ds.variables:
            assert ds[name].values.shape == ds[name].shape  # every variable reads
        t = ds["time"].values
        assert len(t) == int(ds.attrs["valid_frames"]) and np.isfinite(t).all() and np.all(np.diff(t) > 0)
        assert np.isfinite(ds["kinetic_energy"].values).all()
        if ds.sizes["snapshot"]:
            assert np.isfinite(ds["position"].values).all()
        return len(t)


def _wait_for_a_running_point(pts: Path, proc: subprocess.Popen, since: float, timeout: float = 120) -> None:
    """Until an unfinished point has a run file written after `since` (or the sweep ended)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        for pdir in pts.glob("*") if pts.exists() else []:
            run = pdir / "run.nc"
            if not (pdir / points.DONE).exists() and run.exists() and run.stat().st_mtime >= since - 1:
                return
        time.sleep(0.05)


def _stamps(pdir: Path) -> dict:
    return {p.name: (p.stat().st_size, p.stat().st_mtime_ns) for p in pdir.iterdir() if p.name != points.LOG}


def _kill_and_check(tmp: Path, f: Path, kills: int, rng: random.Random, window: tuple[float, float]) -> dict:
    pts = tmp / "out" / "points"
    finished: dict[str, dict] = {}
    stats = {"kills": 0, "partial_checked": 0, "frames_seen": 0}
    for _ in range(kills):
        proc = subprocess.Popen([sys.executable, "-m", "experiments.cli", "run", str(f), "--out", "out"], cwd=tmp,
                                env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
        _wait_for_a_running_point(pts, proc, time.time())
        time.sleep(rng.uniform(*window))  # a random moment after a worker started writing
        ended = proc.poll() is not None
        if not ended:
            os.killpg(proc.pid, signal.SIGKILL)
            stats["kills"] += 1
        proc.wait()
        for pdir in sorted(pts.iterdir()) if pts.exists() else []:
            done = points.read_done(pdir)
            if done is not None:
                assert points.damage(pdir, full=True) is None
                stamps = _stamps(pdir)
                assert finished.setdefault(pdir.name, stamps) == stamps  # complete points never rewritten
            elif (pdir / "run.nc").exists():
                stats["frames_seen"] += _check_partial(pdir)
                stats["partial_checked"] += 1
        if ended:
            break
    return stats


def _compare(a: Path, b: Path) -> None:
    keys = sorted(p.name for p in (a / "points").iterdir())
    assert keys == sorted(p.name for p in (b / "points").iterdir())
    for key in keys:
        with open_run_file(a / "points" / key / "run.nc") as x, open_run_file(b / "points" / key / "run.nc") as y:
            assert set(x.variables) == set(y.variables)
            for name in x.variables:
                u, v = x[name].values, y[name].values
                assert u.shape == v.shape and np.array_equal(u, v, equal_nan=u.dtype.kind == "f"), (key, name)
    sa, sb = pd.read_csv(a / "summary.csv"), pd.read_csv(b / "summary.csv")
    cols = [c for c in sa.columns if c not in ("wall_time", "step_time")]
    pd.testing.assert_frame_equal(sa[cols], sb[cols])


def _harness(tmp: Path, n_points: int, kills: int, seed: int, window: tuple[float, float], **scene) -> dict:
    f = _setup(tmp, n_points, **scene)
    rng = random.Random(seed)
    stats = _kill_and_check(tmp, f, kills, rng, window)
    r = sweep("run", f, "--out", "out", cwd=tmp, timeout=600)
    assert r.returncode == 0, r.stderr
    ref = sweep("run", f, "--out", "ref", cwd=tmp, timeout=600)
    assert ref.returncode == 0, ref.stderr
    _compare(tmp / "out", tmp / "ref")
    return stats


def test_short_kill_harness(tmp_path):
    # kills within about a second of the run file's appearing: the point's own life (a warm start leaves it
    # about 1 s; the slow harness below also kills while metrics, the summary and the figures are written)
    stats = _harness(tmp_path, n_points=1, kills=3, seed=13, window=(0.0, 1.0))
    assert stats["kills"] >= 1 and stats["partial_checked"] >= 1, stats


@pytest.mark.slow
def test_kill_harness_twenty_kills(tmp_path):
    # points long enough (about 6 s of stepping each) for 24 kills to come before the sweep can end
    stats = _harness(tmp_path, n_points=4, kills=24, seed=2026, window=(0.0, 3.0), count=1600, fixed_dt=2.0e-5)
    assert stats["kills"] >= 20 and stats["partial_checked"] >= 5, stats
