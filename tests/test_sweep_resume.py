"""A sweep killed with SIGKILL mid-point resumes: complete points untouched, none lost or duplicated."""

from __future__ import annotations

import copy
import os
import signal
import subprocess
import sys
import time

import h5netcdf
import pandas as pd
from sweep_helpers import EXPERIMENT, SCENE, env, sweep, write

from experiments.points import read_done


def test_kill_9_then_resume(tmp_path):
    scene = copy.deepcopy(SCENE)
    # each point long enough to be caught mid-run: 60,000 substeps, about 0.5 s of stepping (at the 600 of a
    # dt of 1e-3 the second point lived 27 ms, and a poll every 20 ms could find its run already complete)
    scene["time"].update({"duration": 0.6, "fixed_dt": 1.0e-5})
    e = copy.deepcopy(EXPERIMENT)
    e["sweep"] = [{"alias": "E", "path": "objects.block.material.E", "values": [1.0e4, 2.0e4]}]
    f = write(tmp_path, e, scene)
    proc = subprocess.Popen([sys.executable, "-m", "experiments.cli", "run", str(f), "--out", "out", "--jobs", "1"],
                            cwd=tmp_path, env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    pts = tmp_path / "out" / "points"
    partial = None
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            dirs = list(pts.glob("*")) if pts.exists() else []
            done = [d for d in dirs if read_done(d)]
            running = [d for d in dirs if not read_done(d) and (d / "run.nc").exists()]
            if done and running:
                partial = running[0]
                break
            time.sleep(0.02)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its worker, mid-point
        except ProcessLookupError:  # it already ended: the assertion below says why
            pass
        proc.wait()
    assert partial is not None, f"never caught a point mid-run: {proc.stderr.read().decode()[-2000:]}"
    assert not (partial / "DONE").exists()
    with h5netcdf.File(partial / "run.nc", "r") as nc:  # the killed run's file is readable, complete=0
        assert int(nc.attrs["complete"]) == 0
    done_before = {d.name: {p.name: p.stat().st_mtime_ns for p in d.iterdir()} for d in pts.iterdir() if read_done(d)}
    assert len(done_before) == 1

    r = sweep("run", f, "--out", "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "1 already done, 1 to run" in r.stderr, r.stderr
    dirs = sorted(pts.iterdir())
    assert len(dirs) == 2 and all(read_done(d)["status"] == "ok" for d in dirs)
    for name, stamps in done_before.items():  # nothing complete was rewritten
        assert {p.name: p.stat().st_mtime_ns for p in (pts / name).iterdir()} == stamps
    with h5netcdf.File(partial / "run.nc", "r") as nc:
        assert int(nc.attrs["complete"]) == 1
    df = pd.read_csv(tmp_path / "out" / "summary.csv")
    assert list(df["E"]) == [1e4, 2e4] and list(df["status"]) == ["ok"] * 2
