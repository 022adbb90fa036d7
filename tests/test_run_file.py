"""run.nc made from the per-process layout template and read into memory through h5py: the same file and
the same Dataset as h5netcdf and xarray give, and the crash-safety marks kept."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr
from sweep_helpers import JET, SCENE

from experiments import metrics, run_file_layout
from experiments.run_file_reader import load_run_file, open_run_file
from experiments.run_file_writer import RunWriter
from experiments.runner import run_scene
from experiments.scene import load_scene

RECORD = {"fields": ["position", "velocity"], "every": 2}
METRICS = [{"name": n} for n in ("final_time", "max_speed", "energy_drift", "substeps_total", "max_cfl",
                                 "final_com", "contact_start", "contact_duration", "bounce_height",
                                 "max_compression", "shape_error")]


def _spec(emitter: bool = False, **time):
    scene = copy.deepcopy(SCENE)
    scene["time"].update({"duration": 0.3, "fps": 40, **time})
    scene["objects"]["block"]["material"]["E"] = 3.0e4  # stiff enough to bounce (1e3 is crushed on the floor)
    if emitter:
        scene["emitters"] = {"jet": copy.deepcopy(JET)}
    return load_scene(scene)


class _Stop(KeyboardInterrupt):
    pass


def _stop_at(index):
    def progress(frame):
        if frame.index == index:
            raise _Stop()
    return progress


@pytest.mark.parametrize("emitter", [False, True], ids=["block", "emitter"])
def test_loaded_run_is_the_opened_run(tmp_path, emitter):
    out = run_scene(_spec(emitter), tmp_path, record=RECORD, metrics=METRICS, checkpoint_every=None)
    assert out.status == "ok" and out.frames == 13
    loaded = load_run_file(out.run_path)
    with open_run_file(out.run_path) as ds:
        xr.testing.assert_identical(loaded, ds.load())
        for v in ds.variables:
            assert loaded[v].dtype == ds[v].dtype, v
            assert ds[v].attrs["units"], v
        assert ds.sizes["frame"] == 13 and ds.sizes["snapshot"] == 7  # cut to what was written
        # the metrics the runner computed on the loaded file are those of the file opened by xarray
        again = metrics.compute(ds, METRICS)
    assert again.keys() == out.metrics.keys()
    np.testing.assert_array_equal(np.array(list(again.values())), np.array(list(out.metrics.values())))
    assert np.isfinite(out.metrics["contact_start"])  # the block reached the floor: the metrics measure something


def test_unfinished_run_reads_cut_to_its_valid_frames(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        run_scene(_spec(), tmp_path, record=RECORD, checkpoint_every=None, progress=_stop_at(5))
    path = tmp_path / "run.nc"
    with h5py.File(path, "r") as h5:  # still at its planned size, for a resume
        assert h5["time"].shape == (13,) and int(h5.attrs["complete"][0]) == 0
    with open_run_file(path) as ds:
        assert ds.attrs["status"] == "interrupted" and ds.sizes["frame"] == 6 and ds.sizes["snapshot"] == 3
        xr.testing.assert_identical(load_run_file(path), ds.load())
        np.testing.assert_allclose(ds["time"].values, np.arange(6) / 40)


def test_template_gives_the_file_a_fresh_layout_gives(tmp_path, monkeypatch):
    monkeypatch.setattr(run_file_layout, "_TEMPLATES", type(run_file_layout._TEMPLATES)())
    spec = _spec()
    fresh = run_scene(spec, tmp_path / "fresh", record=RECORD, checkpoint_every=None)
    assert len(run_file_layout._TEMPLATES) == 1  # the first file of this shape was laid out by h5netcdf
    made = []
    create = run_file_layout.create

    def from_template(path, shape):
        made.append(shape in run_file_layout._TEMPLATES)
        create(path, shape)

    monkeypatch.setattr(run_file_layout, "create", from_template)
    copied = run_scene(spec, tmp_path / "copied", record=RECORD, checkpoint_every=None)
    assert made == [True]
    a, b = load_run_file(fresh.run_path), load_run_file(copied.run_path)
    a.attrs.pop("created"), b.attrs.pop("created")
    xr.testing.assert_identical(a, b)
    with h5py.File(fresh.run_path, "r") as fa, h5py.File(copied.run_path, "r") as fb:
        assert list(fa) == list(fb)
        for name in fa:
            da, db = fa[name], fb[name]
            assert (da.shape, da.chunks, da.compression, da.maxshape) == (db.shape, db.chunks, db.compression,
                                                                          db.maxshape), name
            assert da.id.get_create_plist().get_alloc_time() == db.id.get_create_plist().get_alloc_time(), name


def test_writer_past_its_planned_size_and_mid_run_reads(tmp_path):
    spec = _spec(duration=0.2)
    sim = spec.build()
    path = tmp_path / "run.nc"
    w = RunWriter(path, sim, scene=spec.to_dict(), record=RECORD, frames=3, snapshots=1)
    seen = []
    for frame in sim.frames(duration=0.2, fps=40, sync_every=2):
        w.append(frame, sim)
        if frame.index == 5:
            w.sync()  # what a checkpoint does: the frames so far marked valid and durable
            with open_run_file(path) as ds:  # a reader while the writer holds the file (a kill now keeps this)
                seen = list(ds["time"].values)
    w.finish("ok")
    np.testing.assert_allclose(seen, np.arange(6) / 40)
    with open_run_file(path) as ds:
        assert ds.attrs["complete"] == 1 and ds.sizes["frame"] == 9 and ds.sizes["snapshot"] == 5
        np.testing.assert_allclose(ds["time"].values, np.arange(9) / 40)
        np.testing.assert_array_equal(ds["snapshot_frame"].values, [0, 2, 4, 6, 8])
        assert np.isfinite(ds["position"].values).all()


def test_template_keeps_unwritten_snapshots_as_holes(tmp_path, monkeypatch):
    """A planned-size file allocates every snapshot chunk but writes none: the copy of the template leaves
    that space unwritten (sparse) as h5netcdf does, not zeros on disk."""
    monkeypatch.setattr(run_file_layout, "_TEMPLATES", type(run_file_layout._TEMPLATES)())
    spec = _spec()
    sim = spec.build()
    sizes = []
    for name in ("fresh", "copied"):
        w = RunWriter(tmp_path / name / "run.nc", sim, scene=spec.to_dict(), record=RECORD, frames=13,
                      snapshots=4000)
        w.finish("interrupted", complete=False)  # an unfinished file keeps its planned size
        st = (tmp_path / name / "run.nc").stat()
        sizes.append((st.st_size, st.st_blocks * 512))
    (size_a, disk_a), (size_b, disk_b) = sizes
    assert size_a == size_b > 4000 * 48 * 2 * 4 * 2  # both files hold the planned snapshots' space
    assert disk_a < size_a / 2 and disk_b <= disk_a + 64 * 1024


def test_recomputed_metrics_hash_only_the_rewritten_file(tmp_path, monkeypatch):
    """`sweep collect --recompute-metrics` rewrites metrics.json and DONE; the unchanged run.nc keeps the
    checksum it finished with (not read again), and the point stays intact under a full check."""
    from experiments import points, worker
    from experiments.runner import recompute_metrics

    pdir = tmp_path / "point"
    pdir.mkdir()
    (pdir / points.CONFIG).write_text(json.dumps({"key": "p", "scene": SCENE, "record": RECORD, "metrics": METRICS,
                                                  "checkpoint": {"every": None}}))
    assert worker.run_point(pdir)["status"] == "ok"
    done = points.read_done(pdir)
    before = json.loads((pdir / points.METRICS).read_text())["metrics"]
    hashed = []
    sha = points.sha256
    monkeypatch.setattr(points, "sha256", lambda p: (hashed.append(Path(p).name), sha(p))[1])
    assert recompute_metrics(pdir)
    assert hashed == [points.METRICS]
    after = points.read_done(pdir)
    assert after["files"]["run.nc"] == done["files"]["run.nc"]
    assert points.damage(pdir, full=True) is None
    again = json.loads((pdir / points.METRICS).read_text())["metrics"]
    np.testing.assert_array_equal(np.array([again[k] for k in before]), np.array(list(before.values())))


@pytest.mark.parametrize("stopped", [False, True], ids=["finished", "unfinished"])
def test_render_view_of_a_run_is_what_xarray_reads(tmp_path, stopped):
    """`from_run` (h5py, for the figures and renders) gives the snapshots, particle codes, object names and
    colours that the xarray Dataset has; an unfinished run only its valid snapshots."""
    from experiments.render import from_run
    from experiments.render.source import rgb

    if stopped:
        with pytest.raises(KeyboardInterrupt):
            run_scene(_spec(), tmp_path, record=RECORD, checkpoint_every=None, progress=_stop_at(5))
    else:
        run_scene(_spec(), tmp_path, record=RECORD, checkpoint_every=None)
    src = from_run(tmp_path / "run.nc")
    try:
        with open_run_file(tmp_path / "run.nc") as ds:
            assert src.n_frames == ds.sizes["snapshot"] == (3 if stopped else 7)
            np.testing.assert_array_equal(src.times, ds["snapshot_time"].values)
            np.testing.assert_array_equal(src.object, ds["object"].values)
            np.testing.assert_array_equal(src.material, ds["material"].values)
            assert src.names == list(ds["object_name"].values) == ["block"]
            assert src.colors == [rgb(c) for c in ds["object_color"].values]
            assert src.dim == 2 and list(src.size) == list(np.ravel(ds.attrs["domain_size"]))
            for i in (0, src.n_frames - 1, -1):
                np.testing.assert_array_equal(src.position(i), ds["position"][i].values)
                np.testing.assert_array_equal(src.velocity(i), ds["velocity"][i].values)
                assert src.stress(i) is None  # runs store no stress
            with pytest.raises(IndexError):  # past the valid snapshots
                src.position(src.n_frames)
    finally:
        src.close()


def test_frames_by_columns_write_what_their_dicts_write(tmp_path):
    """A frame of Simulation.frames carries its block's diagnostics as columns; the writer takes its values from
    there. The same frames as plain dicts (a Frame made by hand, as frame 0 is) must give the same file."""
    from engine import Frame
    from engine.readout import diagnostics_row

    spec = _spec(duration=0.2)
    paths = [tmp_path / "columns.nc", tmp_path / "dicts.nc"]
    for path in paths:  # one after the other: simulations of one structure share the process's solver
        sim = spec.build()
        w = RunWriter(path, sim, scene=spec.to_dict(), record=RECORD)
        for frame in sim.frames(duration=0.2, fps=40, sync_every=2):
            if path == paths[0]:
                if frame.columns is not None:
                    assert frame.diagnostics is frame.diagnostics  # made when first read, then kept
                    row = diagnostics_row(frame.columns, frame.row)
                    assert list(row) == list(frame.diagnostics)
                    assert all(np.array_equal(row[k], frame.diagnostics[k]) for k in row)
                w.append(frame, sim)
            else:
                w.append(Frame(frame.index, frame.time, frame.stats, dict(frame.diagnostics), frame.current), sim)
        w.finish("ok")
    with h5py.File(paths[0]) as x, h5py.File(paths[1]) as y:
        names = [k for k in x if isinstance(x[k], h5py.Dataset)]
        assert "com" in names and "kinetic_energy" in names and "position" in names
        for k in names:
            assert np.array_equal(x[k][()], y[k][()], equal_nan=x[k].dtype.kind == "f"), k
        assert x["time"].shape[0] == 9
