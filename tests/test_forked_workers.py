"""Warm workers forked from the sweep's own process (experiments.forked_workers): the first points run in
them, with the results, to the bit, of workers started as fresh interpreters; a forked worker killed
mid-point fails only its point and is replaced; none is left behind, after the sweep or when the sweep
itself is killed; a process with a second thread does not fork."""

from __future__ import annotations

import copy
import json
import signal
import subprocess
import sys
import threading
import time

import h5netcdf
import numpy as np
import pandas as pd
import psutil
from sweep_helpers import EXPERIMENT, SCENE, env, sweep, write

from experiments.points import read_done


def _experiment(values):
    e = copy.deepcopy(EXPERIMENT)
    e["sweep"] = [{"alias": "E", "path": "objects.block.material.E", "values": values}]
    return e


def _scene(duration):
    scene = copy.deepcopy(SCENE)
    scene["time"].update({"duration": duration, "fixed_dt": 1.0e-3})
    return scene


def _cli(tmp, f, out, fork, *extra):
    """`sweep run` on two jobs (workers prestarted), forking them or not; a running Popen."""
    e = {**env(), "SWEEP_FORK_WORKERS": "1" if fork else "0"}
    return subprocess.Popen([sys.executable, "-m", "experiments.cli", "run", str(f), "--out", out, "--jobs", "2",
                             "--threads", "1", "--no-plot", *extra], cwd=tmp, env=e, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)


def _points(out):
    df = pd.read_csv(out / "summary.csv")
    return {float(e): out / "points" / key for e, key in zip(df["E"], df["point"], strict=True)}


def _worker(pdir):
    return json.loads((pdir / "provenance.json").read_text())["worker"]


def _arrays(pdir):
    with h5netcdf.File(pdir / "run.nc", "r") as f:
        return {k: np.asarray(v[...]) for k, v in f.variables.items()}


def test_forked_workers_run_the_points_with_the_results_of_started_ones(tmp_path):
    f = write(tmp_path, _experiment([1.0e3, 2.0e3, 3.0e3]))
    runs = {}
    for name, fork in (("forked", True), ("started", False)):
        proc = _cli(tmp_path, f, name, fork)
        stderr = proc.communicate(timeout=300)[1].decode()
        assert proc.returncode == 0, stderr[-3000:]
        runs[name] = _points(tmp_path / name)
    forked = [_worker(d) for d in runs["forked"].values()]
    assert {w["origin"] for w in forked} == {"forked"} and len({w["pid"] for w in forked}) == 2
    assert {w["origin"] for w in map(_worker, runs["started"].values())} == {"interpreter"}
    assert max(w["point_in_process"] for w in forked) == 2  # three points, two warm workers
    for e, ref_dir in runs["started"].items():
        ref, got = _arrays(ref_dir), _arrays(runs["forked"][e])
        assert got.keys() == ref.keys()
        for k in ref:
            assert np.array_equal(got[k], ref[k], equal_nan=ref[k].dtype.kind == "f"), (e, k)
        metrics = [json.loads((d / "metrics.json").read_text())["metrics"] for d in (ref_dir, runs["forked"][e])]
        assert metrics[0] == metrics[1]
        if _worker(runs["forked"][e])["point_in_process"] == 1:  # Taichi's start, written into the point's log
            assert "Starting on arch" in (runs["forked"][e] / "log.txt").read_text()
    a, b = _arrays(runs["forked"][1.0e3]), _arrays(runs["forked"][3.0e3])
    assert not np.array_equal(a["position"], b["position"])  # the points differ: equality above means something


def _log(pdir):
    try:
        return (pdir / "log.txt").read_text()
    except OSError:
        return ""


def _children(proc):
    try:
        return [c for c in psutil.Process(proc.pid).children() if c.status() != psutil.STATUS_ZOMBIE]
    except psutil.NoSuchProcess:
        return []


def _alive(pids):
    out = []
    for p in pids:
        try:
            if psutil.Process(p).status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except psutil.NoSuchProcess:
            pass
    return out


def test_a_forked_worker_killed_mid_point_fails_only_that_point(tmp_path):
    f = write(tmp_path, _experiment([1.0e4, 2.0e4, 3.0e4]), _scene(0.6))
    proc = _cli(tmp_path, f, "out", True)
    pts = tmp_path / "out" / "points"
    victim, deadline, workers = None, time.monotonic() + 120, set()
    while victim is None and time.monotonic() < deadline and proc.poll() is None:
        kids = _children(proc)
        workers |= {k.pid for k in kids}
        running = [d for d in pts.glob("*") if not read_done(d) and (d / "run.nc").exists()] if pts.exists() else []
        if running and len(kids) == 2:
            held = [d for d in running if "Starting on arch" in _log(d)]
            if held:
                victim = held[0]
                kids[0].send_signal(signal.SIGKILL)  # one of the two forked workers, mid-point
        time.sleep(0.02)
    stderr = proc.communicate(timeout=150)[1].decode()
    assert victim is not None, f"never caught a point mid-run: {stderr[-2000:]}"
    assert proc.returncode == 1, stderr[-3000:]  # the sweep went on and ended; one point failed
    done = {d: read_done(d) for d in pts.iterdir()}
    failed = [d for d, v in done.items() if v["status"] == "failed"]
    assert len(failed) == 1 and "SIGKILL" in done[failed[0]]["message"], done
    assert sorted(v["status"] for v in done.values()) == ["failed", "ok", "ok"]
    assert not _alive(workers)  # the killed one reaped, the others stopped at the end
    r = sweep("run", f, "--out", "out", "--retry-failed", "--no-plot", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert all(read_done(d)["status"] == "ok" for d in pts.iterdir())


def test_forked_workers_die_with_a_killed_sweep(tmp_path):
    f = write(tmp_path, _experiment([1.0e4, 2.0e4]), _scene(30.0))
    proc = _cli(tmp_path, f, "out", True)
    deadline, kids = time.monotonic() + 120, []
    while len(kids) < 2 and time.monotonic() < deadline and proc.poll() is None:
        kids = _children(proc)
        time.sleep(0.02)
    assert len(kids) == 2, proc.communicate(timeout=30)[1].decode()[-2000:]
    pids = [k.pid for k in kids]
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    deadline = time.monotonic() + 30
    while _alive(pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(pids)  # PDEATHSIG: no orphan left to race a resumed sweep


def test_a_process_with_another_thread_does_not_fork(monkeypatch):
    from experiments.forked_workers import can_fork

    stop = threading.Event()
    t = threading.Thread(target=stop.wait, daemon=True)
    t.start()
    try:
        assert not can_fork()
    finally:
        stop.set()
        t.join()
    monkeypatch.setenv("SWEEP_FORK_WORKERS", "0")
    assert not can_fork()
    probe = "import json; from experiments.forked_workers import can_fork; print(json.dumps(can_fork()))"
    for value, expected in (("1", "true"), ("0", "false")):
        r = subprocess.run([sys.executable, "-c", probe], env={**env(), "SWEEP_FORK_WORKERS": value},
                           capture_output=True, text=True, timeout=60)
        assert r.stdout.strip() == expected, r.stderr  # a fresh interpreter may, unless told not to


def test_a_fork_that_fails_leaves_the_rest_to_fresh_interpreters(tmp_path):
    """os.fork failing (no memory, the process limit) on the second worker: the first is forked, the second
    starts as a fresh interpreter, and the sweep runs its points in both."""
    probe = f"""
import json, os, sys
sys.argv = ["sweep"]
real, calls = os.fork, []
def fork():
    calls.append(1)
    if len(calls) == 2:
        raise BlockingIOError(11, "Resource temporarily unavailable")
    return real()
os.fork = fork
from experiments.warm import prestart
spares = prestart(2)  # before anything imports numpy (its OpenBLAS thread: no fork then)
kinds = sorted(type(w.proc).__name__ for w in spares)
os.fork = real
from experiments.config import load_plan
from experiments.sweep import run_sweep
code = run_sweep(load_plan({str(write(tmp_path, _experiment([1.0e3, 2.0e3, 3.0e3])))!r}), {str(tmp_path / "out")!r},
                 jobs=2, threads=1, spares=spares, plot=False)
print(json.dumps([kinds, code]))
os._exit(0)
"""
    r = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env(), capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    kinds, code = json.loads(r.stdout.strip().splitlines()[-1])
    assert kinds == ["ForkedProcess", "Popen"] and code == 0
    origins = sorted({_worker(d)["origin"] for d in _points(tmp_path / "out").values()})
    assert origins == ["forked", "interpreter"]
