"""A sweep end to end through the CLI: run, skip-if-done, divergence, summary files, Python API."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from sweep_helpers import EXPERIMENT, sweep, write

from experiments import open_run, open_sweep
from experiments.api import list_points
from experiments.cli import main
from experiments.errors import ConfigError


@pytest.fixture(scope="module")
def done_sweep(tmp_path_factory):
    """A 2-point sweep run once (2 jobs) for the tests of this module."""
    tmp = tmp_path_factory.mktemp("sweep")
    f = write(tmp)
    r = sweep("run", f, "--jobs", "2", cwd=tmp)
    return tmp, f, r


def test_two_point_sweep(done_sweep):
    tmp, _, r = done_sweep
    assert r.returncode == 0, r.stderr
    out = tmp / "results" / "tiny-sweep"
    df = pd.read_csv(out / "summary.csv")
    assert list(df.columns[:6]) == ["E", "status", "wall_time", "step_time", "substeps", "max_speed"]
    assert list(df["status"]) == ["ok", "ok"] and list(df["E"]) == [1e3, 2e3]
    assert (df["substeps"] == 50).all() and np.allclose(df["final_time"], 0.1)
    assert "ok" in r.stderr and "E=1000" in r.stderr  # one line per finished point, final table
    dirs = sorted((out / "points").iterdir())
    assert len(dirs) == 2
    for d in dirs:
        for name in ("config.json", "run.nc", "metrics.json", "provenance.json", "DONE"):
            assert (d / name).is_file(), (d, name)
        assert json.loads((d / "DONE").read_text())["status"] == "ok"
        prov = json.loads((d / "provenance.json").read_text())
        assert prov["threads"] == 1 and prov["substeps_total"] == 50 and prov["git"]["commit"]
        assert {"taichi", "numpy", "xarray"} <= set(prov["packages"]) and prov["cpu_model"]


def test_run_file_contract(done_sweep):
    tmp, _, _ = done_sweep
    with open_run(tmp / "results" / "tiny-sweep", E=1e3) as ds:
        assert ds.attrs["complete"] == 1 and ds.attrs["status"] == "ok" and ds.attrs["dim"] == 2
        assert ds.sizes["frame"] == 3 and ds.sizes["snapshot"] == 3 and ds.sizes["axis"] == 2
        n = ds.sizes["particle"]
        assert 40 <= n <= 60 and ds.sizes["object"] == 1 and np.isfinite(ds["position"].values).all()
        assert list(ds["axis"].values) == ["x", "y"]
        assert "velocity" not in ds and ds["position"].dims == ("snapshot", "particle", "axis")
        for v in ds.variables:
            assert "units" in ds[v].attrs and "long_name" in ds[v].attrs, v
        assert ds["time"].attrs["units"] == "s" and ds["time"].dtype == np.float64
        assert ds["com"].dims == ("frame", "object", "axis") and ds["mass"].attrs["units"] == "kg/m"
        # growing data uncompressed (chunks allocated up front: a killed run stays readable, storage.RunWriter)
        assert ds["position"].encoding["chunksizes"] == (1, n, 2) and not ds["position"].encoding.get("zlib")
        assert ds.attrs["valid_frames"] == 3 and np.isclose(float(ds["mass"].sum()), 1000 * 0.25**2)
        assert json.loads(ds.attrs["scene"])["objects"]["block"]["material"]["E"] == 1e3
        assert str(ds["object_name"].values[0]) == "block"


def test_open_sweep_and_list_points(done_sweep):
    tmp, _, _ = done_sweep
    out = tmp / "results" / "tiny-sweep"
    ds = open_sweep(out)
    assert ds["max_speed"].dims == ("E",) and list(ds["E"].values) == [1e3, 2e3]
    assert ds["E"].attrs["units"] == "Pa" and ds["max_speed"].attrs["units"] == "m/s"
    assert ds["wall_time"].attrs["units"] == "s" and list(ds["status"].values) == ["ok", "ok"]
    (out / "metrics.nc").unlink()  # rebuilt from the points when missing
    assert open_sweep(out)["max_speed"].equals(ds["max_speed"])
    df = list_points(out)
    assert len(df) == 2 and all((out / "points").joinpath(k).is_dir() for k in df["point"])
    with pytest.raises(ConfigError, match="available: 1000.0, 2000.0"):
        open_run(out, E=5e3)
    with pytest.raises(ConfigError, match="unknown alias"):
        open_run(out, G=1)
    assert open_run(out, E=1000.0000001).attrs["complete"] == 1  # nearest within rtol


def test_rerun_skips_done_points(done_sweep, capsys, monkeypatch):
    tmp, f, _ = done_sweep
    out = tmp / "results" / "tiny-sweep"
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("points/*/*") if p.is_file()}
    monkeypatch.chdir(tmp)
    assert main(["run", str(f), "--jobs", "2"]) == 0  # in-process: nothing to run, so Taichi never starts
    err = capsys.readouterr().err
    assert "2 already done, 0 to run" in err, err
    assert stamps == {p: p.stat().st_mtime_ns for p in out.glob("points/*/*") if p.is_file()}
    assert main(["status", str(out)]) == 0
    assert "ok 2" in capsys.readouterr().out
    assert main(["collect", str(out)]) == 0
    assert capsys.readouterr().out.startswith("E,status,wall_time")
    assert main(["collect", str(out), "--format", "parquet", "--output", str(tmp / "m.parquet")]) == 0
    assert len(pd.read_parquet(tmp / "m.parquet")) == 2
    assert main(["collect", str(out), "--format", "netcdf", "--output", str(tmp / "m.nc")]) == 0
    assert xr.open_dataset(tmp / "m.nc", engine="h5netcdf")["max_speed"].shape == (2,)


def test_dask_executor_matches_local(done_sweep):
    """--executor dask (a LocalCluster of 2 workers) gives the local run's summary, wall times aside."""
    pytest.importorskip("distributed")
    tmp, f, _ = done_sweep
    r = sweep("run", f, "--jobs", "2", "--out", "dask", "--executor", "dask", cwd=tmp)
    assert r.returncode == 0, r.stderr
    a = pd.read_csv(tmp / "results" / "tiny-sweep" / "summary.csv").drop(columns=["wall_time", "step_time"])
    b = pd.read_csv(tmp / "dask" / "summary.csv").drop(columns=["wall_time", "step_time"])
    pd.testing.assert_frame_equal(a, b)  # same points, statuses, bit-identical metrics (1 thread each)
    assert sorted(p.name for p in (tmp / "dask" / "points").iterdir()) == sorted(a["point"])


def test_diverging_point_is_isolated(tmp_path):
    e = copy.deepcopy(EXPERIMENT)
    e["sweep"] = [{"alias": "E", "path": "objects.block.material.E", "values": [1.0e3, 1.0e7]}]
    e["record"] = {"fields": [], "every": 1}
    f = write(tmp_path, e)
    r = sweep("run", f, "--jobs", "2", "--out", "out", cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    df = pd.read_csv(tmp_path / "out" / "summary.csv", keep_default_na=False, na_values=[""])  # check "nan"
    assert list(df["status"]) == ["ok", "diverged"]
    bad = df.iloc[1]
    assert bad["diverged_check"] in ("non_finite", "j_range", "cfl", "outside_domain", "energy")
    assert 0 < bad["diverged_time"] < 0.1 and math.isnan(bad["max_speed"])
    key = bad["point"]
    m = json.loads((tmp_path / "out" / "points" / key / "metrics.json").read_text())
    assert m["status"] == "diverged" and {"check", "time", "step", "particle", "cfl"} <= set(m["divergence"])
    with open_run(tmp_path / "out", E=1e7) as ds:  # what ran before the divergence stays readable
        assert ds.attrs["status"] == "diverged"

    e["expect_diverged"] = [{"E": {"gt": 1e6}}]  # declared: ok, and nothing reruns (not part of the hash)
    f = write(tmp_path, e)
    r = sweep("run", f, "--out", "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "2 already done" in r.stderr
    assert list(pd.read_csv(tmp_path / "out" / "summary.csv")["status"]) == ["ok", "diverged (expected)"]
