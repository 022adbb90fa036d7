"""Batched sweeps (`sweep run --batch N`): each point of a batch is stored as it would be alone (statuses,
metrics and run.nc bit for bit), a world that diverges is recorded and the others go on, a SIGKILLed batch
worker fails only the points it had not finished and a rerun completes them from frame 0, --timeout applies
to the batch, bad --batch values are one clear message, and worlds handed out frame by frame (the batched
solver's order) store the same files as world after world (engine.Batch's order for now)."""

from __future__ import annotations

import copy
import functools
import json
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import psutil
import pytest
import xarray as xr
from sweep_helpers import EXPERIMENT, SCENE, env, sweep, write

from experiments.batching import AUTO, AUTO_MAX, Unit, auto_size, plan_batches
from experiments.cli import main
from experiments.points import read_done

E_VALUES = [1.0e3, 1.0e7, 2.0e3, 3.0e3]  # 1e7 diverges on SCENE's fixed dt; equal costs keep this order


def experiment(values=E_VALUES, **extra):
    e = copy.deepcopy(EXPERIMENT)
    e["sweep"] = [{"alias": "E", "path": "objects.block.material.E", "values": values}]
    e["record"] = {"fields": ["position", "velocity"], "every": 2}
    e.update(extra)
    return e


def point_lines(stderr):
    """The lines `sweep run` prints for finished points (status first)."""
    return [ln for ln in stderr.splitlines() if ln.split("  ")[0] in ("ok", "failed", "diverged")]


def points_by_e(out):
    df = pd.read_csv(out / "summary.csv")
    return {float(e): out / "points" / key for e, key in zip(df["E"], df["point"], strict=True)}


def worker_info(pdir):
    return json.loads((pdir / "provenance.json").read_text())["worker"]


@functools.cache
def stored(pdir):
    """What a point stored that must not depend on batching: DONE's status, metrics.json, run.nc's data."""
    done = read_done(pdir)
    m = json.loads((pdir / "metrics.json").read_text())
    with xr.open_dataset(pdir / "run.nc", engine="h5netcdf") as ds:
        data = {k: ds[k].values for k in ds.variables}
        attrs = {k: ds.attrs[k] for k in ("status", "complete", "valid_frames", "valid_snapshots")}
    return done["status"], {k: m[k] for k in ("status", "substeps", "frames", "divergence", "metrics")}, data, attrs


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The same 4 points alone (--batch 1), in a batch of 3 and one alone (--batch 3, warm workers), and the
    same batches in fresh processes (--isolation process)."""
    tmp = tmp_path_factory.mktemp("batch")
    f = write(tmp, experiment())
    out = {}
    for name, extra in (("alone", ["--batch", "1"]), ("batch", ["--batch", "3"]),
                        ("process", ["--batch", "3", "--isolation", "process"])):
        r = sweep("run", f, "--out", name, "--jobs", "1", "--no-plot", *extra, cwd=tmp)
        assert r.returncode == 1, r.stderr  # the E = 1e7 point diverges (not declared expected)
        out[name] = (tmp / name, r.stderr)
    return out


def test_a_batch_stores_each_point_as_it_would_be_alone(runs):
    alone = points_by_e(runs["alone"][0])
    for name in ("batch", "process"):
        got = points_by_e(runs[name][0])
        assert got.keys() == alone.keys()
        for e in E_VALUES:
            want_status, want_m, want_data, want_attrs = stored(alone[e])
            status, m, data, attrs = stored(got[e])
            assert (status, m, attrs) == (want_status, want_m, want_attrs), (name, e)
            assert data.keys() == want_data.keys()
            for k, v in want_data.items():
                assert np.array_equal(data[k], v, equal_nan=v.dtype.kind == "f"), (name, e, k)
        a = pd.read_csv(runs["alone"][0] / "summary.csv").drop(columns=["wall_time", "step_time"])
        b = pd.read_csv(runs[name][0] / "summary.csv").drop(columns=["wall_time", "step_time"])
        pd.testing.assert_frame_equal(a, b)
    # the points really differ, so the equality above is not trivial
    assert not np.array_equal(stored(alone[1.0e3])[2]["position"], stored(alone[2.0e3])[2]["position"])


def test_the_first_three_points_ran_as_one_batch(runs):
    out, stderr = runs["batch"]
    pts = points_by_e(out)
    info = {e: worker_info(pts[e]) for e in E_VALUES}
    batch = [info[e].get("batch") for e in E_VALUES[:3]]
    assert all(b is not None and b["points"] == [pts[e].name for e in E_VALUES[:3]] for b in batch)
    assert [b["index"] for b in batch] == [0, 1, 2]
    assert len({info[e]["pid"] for e in E_VALUES}) == 1  # one warm worker: the batch, then the last point
    assert "batch" not in info[3.0e3]  # the fourth point ran alone
    assert "batch size 3 (2 batch(es) of up to 3 points)" in stderr and "1 at once" in stderr
    assert len(point_lines(stderr)) == 4  # one line per point, each reported once
    fresh = points_by_e(runs["process"][0])
    assert len({worker_info(fresh[e])["pid"] for e in E_VALUES[:3]}) == 1  # one fresh process per batch
    assert worker_info(fresh[3.0e3])["pid"] != worker_info(fresh[1.0e3])["pid"]


def test_the_middle_world_diverges_and_the_others_go_on(runs):
    pts = points_by_e(runs["batch"][0])
    assert worker_info(pts[1.0e7])["batch"]["index"] == 1
    assert [read_done(pts[e])["status"] for e in E_VALUES[:3]] == ["ok", "diverged", "ok"]
    m = json.loads((pts[1.0e7] / "metrics.json").read_text())
    assert m["divergence"]["check"] in ("non_finite", "j_range", "cfl", "outside_domain", "energy")
    assert 0 < m["divergence"]["time"] < 0.1 and m["metrics"] == {}
    with xr.open_dataset(pts[1.0e7] / "run.nc", engine="h5netcdf") as ds:  # the frames before it, readable
        assert ds.attrs["status"] == "diverged" and ds.attrs["complete"] == 1 and 0 < ds.sizes["frame"] < 3
    e = experiment(expect_diverged=[{"E": {"gt": 1e6}}])  # declared: ok, and nothing reruns
    f = write(runs["batch"][0].parent, e, name="expected.yaml")
    r = sweep("run", f, "--out", runs["batch"][0].name, "--batch", "3", "--no-plot", cwd=runs["batch"][0].parent)
    assert r.returncode == 0 and "4 already done" in r.stderr, r.stderr
    df = pd.read_csv(runs["batch"][0] / "summary.csv")
    assert list(df["status"]) == ["ok", "diverged (expected)", "ok", "ok"]


def _long(values, durations, **extra):
    """Points of different durations (zipped with E), so that one ends first whatever order the batch
    steps its worlds in; checkpoints due at every frame (batched points must take none)."""
    scene = copy.deepcopy(SCENE)
    scene["time"]["fixed_dt"] = 1.0e-3
    e = experiment(values, checkpoint={"every": 0.0}, **extra)
    e["sweep"] = [{"alias": "E", "path": "objects.block.material.E", "values": values, "zip": "p"},
                  {"alias": "T", "path": "time.duration", "values": durations, "zip": "p"}]
    return e, scene


def _worker_pid(proc):
    for k in psutil.Process(proc.pid).children(recursive=True):
        try:
            if "experiments.worker" in " ".join(k.cmdline()):
                return k.pid
        except (psutil.NoSuchProcess, psutil.ZombieProcess, psutil.AccessDenied):
            continue
    return None


def test_a_sigkilled_batch_worker_fails_its_unfinished_points_and_a_rerun_completes_them(tmp_path):
    e, scene = _long([1.0e4, 2.0e4, 3.0e4], [1.0, 0.9, 0.05])
    f = write(tmp_path, e, scene)
    proc = subprocess.Popen([sys.executable, "-m", "experiments.cli", "run", str(f), "--out", "out", "--jobs", "1",
                             "--batch", "3", "--no-plot"], cwd=tmp_path, env=env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    pts = tmp_path / "out" / "points"
    killed, checkpoints, deadline = False, set(), time.monotonic() + 120
    while not killed and time.monotonic() < deadline and proc.poll() is None:
        dirs = list(pts.glob("*")) if pts.exists() else []
        checkpoints |= {d for d in dirs if (d / "checkpoint.npz").exists()}
        done = [d for d in dirs if read_done(d)]
        running = [d for d in dirs if not read_done(d) and (d / "run.nc").exists()]
        pid = _worker_pid(proc)
        if done and running and pid:
            psutil.Process(pid).send_signal(signal.SIGKILL)  # the batch's warm worker, mid-batch
            killed = True
        time.sleep(0.02)
    stderr = proc.communicate(timeout=150)[1].decode()
    assert killed, f"never caught the batch mid-run: {stderr[-2000:]}"
    assert proc.returncode == 1, stderr
    done = {d: read_done(d) for d in pts.iterdir()}
    finished = {d for d, v in done.items() if v["status"] == "ok"}
    victims = {d for d, v in done.items() if v["status"] == "failed"}
    assert finished and victims and finished | victims == set(done), done
    assert all("SIGKILL" in done[d]["message"] for d in victims)
    assert not checkpoints  # batched points are not checkpointed, even with checkpoint.every 0
    assert len(point_lines(stderr)) == 3  # every point reported once: the ended ones as they ended
    stamps = {d: {p.name: p.stat().st_mtime_ns for p in d.iterdir()} for d in finished}

    r = sweep("run", f, "--out", "out", "--batch", "3", "--retry-failed", "--no-plot", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert f"{len(finished)} already done, {len(victims)} to run" in r.stderr
    assert all(read_done(d)["status"] == "ok" for d in pts.iterdir())
    assert stamps == {d: {p.name: p.stat().st_mtime_ns for p in d.iterdir()} for d in finished}  # untouched
    for d in victims:  # run again from frame 0: every frame there, the file complete
        with xr.open_dataset(d / "run.nc", engine="h5netcdf") as ds:
            scene_t = json.loads(ds.attrs["scene"])["time"]
            assert ds.attrs["complete"] == 1 and ds.sizes["frame"] == round(scene_t["duration"] * scene_t["fps"]) + 1
        assert not (d / "checkpoint.npz").exists()


def test_timeout_fails_every_point_of_the_batch(tmp_path):
    e, scene = _long([1.0e4, 2.0e4], [200.0, 150.0])
    f = write(tmp_path, e, scene)
    t0 = time.monotonic()
    r = sweep("run", f, "--out", "out", "--batch", "2", "--timeout", "3", "--no-plot", cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    assert time.monotonic() - t0 < 60  # the 200 s scenes did not run to their end
    dirs = list((tmp_path / "out" / "points").iterdir())
    assert len(dirs) == 2
    for d in dirs:
        done = read_done(d)
        assert done["status"] == "failed" and done["message"].startswith("failed (timeout): the batch")
        assert "failed (timeout)" in (d / "error.txt").read_text()


@pytest.mark.parametrize("value", ["0", "-1", "x", "2.5"])
def test_bad_batch_values_are_one_clear_message(tmp_path, capsys, monkeypatch, value):
    f = write(tmp_path, experiment())
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(f), "--out", "out", "--batch", value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sweep run: error: --batch: must be") and value in err[0], err
    assert not (tmp_path / "out").exists()  # nothing written


def test_batches_group_one_structure_longest_first():
    units = [Unit("a", 1.0, 100, "x"), Unit("b", 9.0, 100, "x"), Unit("c", 5.0, 100, "y"),
             Unit("d", 4.0, 100, "x"), Unit("e", 3.0, 100, "x")]
    assert plan_batches(units, 1, slots=2) == [["b"], ["c"], ["d"], ["e"], ["a"]]  # every point alone
    assert plan_batches(units, 3, slots=2) == [["b", "d", "e"], ["c"], ["a"]]  # by summed cost
    assert plan_batches(units, 10, slots=2) == [["b", "d", "e", "a"], ["c"]]


def test_auto_batch_size_rule():
    assert auto_size(particles=1_000) == AUTO_MAX  # 50 worlds of 1k: capped
    assert auto_size(particles=6_400) == 7  # 7 x 6,400 = 44,800 particles
    assert auto_size(particles=60_000) == 1  # one world already fills a batch
    units = [Unit(str(k), 1.0, 1_000, "x") for k in range(17)]
    assert [len(b) for b in plan_batches(units, AUTO, slots=2)] == [9, 8]  # 17 equal points on 2 slots
    assert [len(b) for b in plan_batches(units, AUTO, slots=1)] == [16, 1]  # one slot: the cap of 16
    units = [Unit(str(k), 1.0, 10_000, "x") for k in range(17)]
    assert [len(b) for b in plan_batches(units, AUTO, slots=1)] == [5, 5, 5, 2]  # 5 x 10k particles
    # one point costs as much as the rest together: it runs alone, the others share a batch (2 slots even)
    units = [Unit("big", 10.0, 1_000, "x"), *(Unit(str(k), 2.0, 1_000, "x") for k in range(5))]
    assert plan_batches(units, AUTO, slots=2) == [["big"], ["0", "1", "2", "3", "4"]]
    assert plan_batches(units, 3, slots=2) == [["big", "0", "1"], ["2", "3", "4"]]  # N given: N a batch
    # on a GPU the worlds of a batch run side by side: bigger batches, no cap on a batch's work
    assert auto_size(particles=6_400, arch="cuda") == 64 and auto_size(particles=100_000, arch="cuda") == 20
    assert plan_batches(units, AUTO, slots=2, arch="cuda") == [["big", "0", "1", "2", "3", "4"]]


def test_a_failing_metric_fails_its_point_only(tmp_path):
    """In this process: two worlds of one batch, the second without the object its metric names."""
    from experiments.batch_runner import BatchMember, run_batch
    from experiments.scene import load_scene

    other = copy.deepcopy(SCENE)
    other["objects"] = {"ball": other["objects"]["block"]}
    metric = [{"name": "final_com", "params": {"object": "block"}}]
    members = [BatchMember(load_scene(copy.deepcopy(s)), tmp_path / name, record={"fields": [], "every": 1},
                           metrics=metric) for name, s in (("block", SCENE), ("ball", other))]
    ended = []
    outcomes = run_batch(members, on_end=lambda i, o: ended.append((i, o.status)))  # threads: as this process has them
    assert [o.status for o in outcomes] == ["ok", "failed"]
    assert sorted(ended) == [(0, "ok"), (1, "failed")]
    assert outcomes[1].message.startswith("metrics:") and "block" in outcomes[1].message
    assert outcomes[0].metrics["final_com.y"] < 0.3  # the block fell
    assert outcomes[1].run_path.is_file() and outcomes[1].frames == outcomes[0].frames == 3


class InterleavedBatch:
    """A stand-in for the batched solver's order: frame k of every world before frame k + 1, each world
    on a solver of its own (engine.Batch for now steps one world after the other on a shared one)."""

    def __init__(self, sims):
        self.sims = list(sims)

    def frames(self, duration, fps, *, sync_every):
        from engine import SimulationDiverged
        from engine.solver import Solver, bucketed, get_solver

        streams = {}
        for i, sim in enumerate(self.sims):  # the first on the process's cached solver, the others on new ones
            solver = get_solver(sim.structure, sim.sizes) if i == 0 else Solver(sim.structure, bucketed(sim.sizes))
            sim.attach(solver, 0)
            streams[i] = sim.frames(duration[i], fps[i], sync_every=sync_every[i])
        while streams:
            for i in list(streams):
                try:
                    yield i, next(streams[i])
                except StopIteration:
                    del streams[i]
                except SimulationDiverged as err:
                    yield i, err
                    del streams[i]


def test_worlds_handed_out_frame_by_frame_store_what_each_run_stores_alone(tmp_path, monkeypatch):
    """In this process: three worlds (the middle one diverges, the last runs twice as long) interleaved
    frame by frame give, point by point, the files of run_scene alone."""
    import engine
    from experiments.batch_runner import BatchMember, run_batch
    from experiments.runner import run_scene
    from experiments.scene import load_scene

    record = {"fields": ["position", "velocity"], "every": 2}
    metrics = [{"name": "max_speed"}, {"name": "energy_drift"}]
    sets = [{"objects.block.material.E": 1.0e3}, {"objects.block.material.E": 1.0e7},
            {"objects.block.material.E": 2.0e3, "time.duration": 0.2}]
    specs = [load_scene(copy.deepcopy(SCENE), sets=s) for s in sets]
    alone = [run_scene(s, tmp_path / f"alone{k}", record=record, metrics=metrics, checkpoint_every=None)
             for k, s in enumerate(specs)]
    monkeypatch.setattr(engine, "Batch", InterleavedBatch)
    order = []
    members = [BatchMember(s, tmp_path / f"batch{k}", record=record, metrics=metrics) for k, s in enumerate(specs)]
    batched = run_batch(members, on_end=lambda i, o: order.append(i))
    assert [o.status for o in batched] == [o.status for o in alone] == ["ok", "diverged", "ok"]
    assert order == [1, 0, 2]  # each point ended (and could be written) when its world did
    for a, b in zip(alone, batched, strict=True):
        assert (b.metrics, b.divergence, b.substeps, b.frames) == (a.metrics, a.divergence, a.substeps, a.frames)
        with xr.open_dataset(a.run_path, engine="h5netcdf") as da, xr.open_dataset(b.run_path, engine="h5netcdf") as db:
            assert set(da.variables) == set(db.variables) and da.attrs["status"] == db.attrs["status"]
            for k in da.variables:
                assert np.array_equal(da[k].values, db[k].values, equal_nan=da[k].dtype.kind == "f"), k
