"""Warm workers: the second point of a structure compiles nothing, results do not depend on the order points
run in (bit for bit, against fresh processes too), a SIGKILLed worker fails only its point, --timeout kills
a point, and the Dask executor keeps a warm engine process."""

from __future__ import annotations

import copy
import json
import signal
import subprocess
import sys
import time

import h5netcdf
import numpy as np
import pandas as pd
import psutil
import pytest
from sweep_helpers import EXPERIMENT, SCENE, env, sweep, write

from experiments.points import read_done


def experiment(values):
    e = copy.deepcopy(EXPERIMENT)
    e["sweep"] = [{"alias": "E", "path": "objects.block.material.E", "values": values}]
    return e


def by_e(out):
    """{E: point dir} of a finished sweep."""
    df = pd.read_csv(out / "summary.csv")
    return {float(e): out / "points" / key for e, key in zip(df["E"], df["point"], strict=True)}


def provenance(pdir):
    return json.loads((pdir / "provenance.json").read_text())


def run_arrays(pdir):
    with h5netcdf.File(pdir / "run.nc", "r") as f:
        return {k: np.asarray(v[...]) for k, v in f.variables.items()}


@pytest.fixture(scope="module")
def three_runs(tmp_path_factory):
    """The same two points run warm in one order, warm in the other, and each in a fresh process; the warm
    ones on two Taichi threads, the fresh ones on one (results must not depend on the thread count either)."""
    tmp = tmp_path_factory.mktemp("warm")
    outs = {}
    for name, values, extra in (("ab", [1.0e3, 3.0e3], ["--jobs", "1", "--threads", "2"]),
                                ("ba", [3.0e3, 1.0e3], ["--jobs", "1", "--threads", "2"]),
                                ("process", [1.0e3, 3.0e3],
                                 ["--jobs", "2", "--threads", "1", "--isolation", "process"])):
        f = write(tmp, experiment(values), name=f"{name}.yaml")
        r = sweep("run", f, "--out", name, *extra, cwd=tmp)
        assert r.returncode == 0, r.stderr
        outs[name] = (tmp / name, r.stderr)
    return outs


def test_second_point_of_a_structure_compiles_nothing(three_runs):
    out, stderr = three_runs["ab"]
    prov = sorted((provenance(d)["worker"] for d in by_e(out).values()), key=lambda w: w["point_in_process"])
    assert [w["point_in_process"] for w in prov] == [1, 2]
    assert prov[0]["pid"] == prov[1]["pid"]  # one warm worker ran both
    assert prov[0]["kernels_compiled"] > 0  # Taichi's own table of compiled kernels grew for the first ...
    assert prov[1]["kernels_compiled"] == 0  # ... and not at all for the second
    fresh = [provenance(d)["worker"] for d in by_e(three_runs["process"][0]).values()]
    assert len({w["pid"] for w in fresh}) == 2 and all(w["point_in_process"] == 1 for w in fresh)
    assert "time:" in stderr and "stepping" in stderr and "overhead" in stderr  # the timing line
    df = pd.read_csv(out / "summary.csv")
    assert (df["step_time"] > 0).all() and (df["step_time"] < df["wall_time"]).all()


def test_results_do_not_depend_on_the_order_points_run_in(three_runs):
    runs = {name: by_e(out) for name, (out, _) in three_runs.items()}
    for e in (1.0e3, 3.0e3):
        ref = run_arrays(runs["process"][e])
        ref_metrics = json.loads((runs["process"][e] / "metrics.json").read_text())["metrics"]
        for name in ("ab", "ba"):
            got = run_arrays(runs[name][e])
            assert got.keys() == ref.keys()
            for k in ref:
                assert np.array_equal(got[k], ref[k], equal_nan=ref[k].dtype.kind == "f"), (name, e, k)
            assert json.loads((runs[name][e] / "metrics.json").read_text())["metrics"] == ref_metrics
    # the two points really differ, so equality above is not trivial
    a, b = run_arrays(runs["ab"][1.0e3]), run_arrays(runs["ab"][3.0e3])
    assert not np.array_equal(a["position"], b["position"])


def _long_scene(duration):
    scene = copy.deepcopy(SCENE)
    scene["time"].update({"duration": duration, "fixed_dt": 1.0e-3})
    return scene


def _worker_pids(proc):
    try:
        kids = psutil.Process(proc.pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []
    pids = []
    for k in kids:
        try:  # a child may exit (or be a zombie not yet reaped) between listing and reading its command line
            if "experiments.worker" in " ".join(k.cmdline()):
                pids.append(k.pid)
        except (psutil.NoSuchProcess, psutil.ZombieProcess, psutil.AccessDenied):
            continue
    return pids


def test_sigkilled_worker_fails_only_its_point_and_a_rerun_completes_it(tmp_path):
    f = write(tmp_path, experiment([1.0e4, 2.0e4]), _long_scene(0.6))
    proc = subprocess.Popen([sys.executable, "-m", "experiments.cli", "run", str(f), "--out", "out", "--jobs", "1"],
                            cwd=tmp_path, env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    pts = tmp_path / "out" / "points"
    victim, deadline = None, time.monotonic() + 120
    while victim is None and time.monotonic() < deadline and proc.poll() is None:
        running = [d for d in pts.glob("*") if not read_done(d) and (d / "run.nc").exists()] if pts.exists() else []
        pids = _worker_pids(proc)
        if running and pids:
            victim = running[0]
            psutil.Process(pids[0]).send_signal(signal.SIGKILL)  # the warm worker, mid-point
        time.sleep(0.02)
    stderr = proc.communicate(timeout=150)[1].decode()
    assert victim is not None, f"never caught a point mid-run: {stderr[-2000:]}"
    assert proc.returncode == 1, stderr  # the sweep went on and ended; one point failed
    done = {d: read_done(d) for d in pts.iterdir()}
    assert done[victim]["status"] == "failed" and "SIGKILL" in done[victim]["message"]
    assert [v["status"] for d, v in done.items() if d != victim] == ["ok"]  # the other point, in a new worker
    r = sweep("run", f, "--out", "out", "--retry-failed", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert all(read_done(d)["status"] == "ok" for d in pts.iterdir())


def test_timeout_kills_the_point_and_records_it(tmp_path):
    f = write(tmp_path, experiment([1.0e4]), _long_scene(200.0))
    t0 = time.monotonic()
    r = sweep("run", f, "--out", "out", "--timeout", "3", cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    assert time.monotonic() - t0 < 60  # the 200 s scene did not run to its end
    (pdir,) = (tmp_path / "out" / "points").iterdir()
    done = read_done(pdir)
    assert done["status"] == "failed" and done["message"].startswith("failed (timeout)")
    assert "failed (timeout)" in (pdir / "error.txt").read_text()
    bad = sweep("run", f, "--out", "out2", "--timeout", "0", cwd=tmp_path)
    assert bad.returncode == 2 and "--timeout" in bad.stderr


def test_dask_executor_keeps_a_warm_engine_process(tmp_path):
    f = write(tmp_path, experiment([1.0e3, 2.0e3]))
    r = sweep("run", f, "--out", "dask", "--executor", "dask", "--jobs", "1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    prov = sorted((provenance(d)["worker"] for d in by_e(tmp_path / "dask").values()),
                  key=lambda w: w["point_in_process"])
    assert prov[0]["pid"] == prov[1]["pid"] and [w["point_in_process"] for w in prov] == [1, 2]
    assert prov[1]["kernels_compiled"] == 0


def _sweep_in_process(tmp_path, monkeypatch, values, spares, **options):
    """run_sweep of a quick sweep in this process with the given prestarted workers; {E: pid of its worker}."""
    from sweep_helpers import ROOT

    from experiments.config import load_plan
    from experiments.sweep import run_sweep

    monkeypatch.setenv("PYTHONPATH", str(ROOT))  # the workers import this checkout
    monkeypatch.delenv("MPM_THREADS", raising=False)
    tmp_path.mkdir(exist_ok=True)
    f = write(tmp_path, experiment(values))
    assert run_sweep(load_plan(f), tmp_path / "out", spares=spares, plot=False, **options) == 0
    return {e: provenance(d)["worker"]["pid"] for e, d in by_e(tmp_path / "out").items()}


def _gone(pids):
    return not any(psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE for p in pids)


def test_prestarted_workers_run_the_first_points_and_none_is_left_behind(tmp_path, monkeypatch):
    from experiments.warm import prestart

    spares = prestart(2)
    pids = [w.proc.pid for w in spares]
    ran = _sweep_in_process(tmp_path, monkeypatch, [1.0e3, 3.0e3, 1.0e4], spares, jobs=2, threads=1)
    assert set(ran.values()) == set(pids)  # three points, in the two workers started before the sweep
    assert not spares and _gone(pids)  # both taken, and stopped at the sweep's end


def test_a_prestarted_worker_that_died_is_replaced_and_unfitting_ones_are_stopped(tmp_path, monkeypatch):
    from experiments.warm import prestart

    spares = prestart(2)
    dead, alive = (w.proc.pid for w in spares)
    spares[0].kill()
    ran = _sweep_in_process(tmp_path / "a", monkeypatch, [1.0e3, 3.0e3], spares, jobs=2, threads=1)
    assert alive in ran.values() and dead not in ran.values() and len(set(ran.values())) == 2
    # one job: its worker binds its pool threads to the cores, which a prestarted worker was started not to do
    spares = prestart(2)
    pids = [w.proc.pid for w in spares]
    ran = _sweep_in_process(tmp_path / "b", monkeypatch, [1.0e3], spares, jobs=1, threads=1)
    assert not set(ran.values()) & set(pids) and not spares and _gone(pids)
    for name, count, options in (("c", 3, {"jobs": 2, "threads": 1}), ("d", 2, {"isolation": "process"})):
        spares = prestart(count)  # more than the slots; fresh processes per point
        pids = [w.proc.pid for w in spares]
        ran = _sweep_in_process(tmp_path / name, monkeypatch, [1.0e3, 3.0e3], spares, **options)
        assert _gone(pids) and (name == "c") == bool(set(ran.values()) & set(pids))


def test_workers_leave_their_compiled_kernels_in_the_cache_for_the_next_run(tmp_path):
    """Workers exit without Python's teardown (experiments.worker.leave), but Taichi's program is finalized
    first: its offline cache has the kernels and their index, and a later run in fresh processes loads them
    all (it writes no kernel of its own)."""
    cache = tmp_path / "kernels"
    cache.mkdir()
    e = {**env(), "TI_OFFLINE_CACHE_FILE_PATH": str(cache)}
    f = write(tmp_path, experiment([1.0e3, 3.0e3]))
    for out, isolation in (("first", "warm"), ("again", "process")):
        r = subprocess.run([sys.executable, "-m", "experiments.cli", "run", str(f), "--out", out, "--jobs", "1",
                            "--isolation", isolation, "--no-plot"], cwd=tmp_path, env=e, capture_output=True,
                           text=True, timeout=300)
        assert r.returncode == 0, r.stderr[-3000:]
        kernels = sorted(p.name for p in cache.glob("*.tic"))
        assert (cache / "ticache.tcb").is_file()  # the index, written when the program is finalized
        assert len(kernels) >= 10
        if out == "first":
            first = kernels
    assert kernels == first  # nothing compiled again
