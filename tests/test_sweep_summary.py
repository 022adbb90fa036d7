"""summary.csv / metrics.nc / open_sweep from point directories (written by hand: no simulation here),
and the metrics registry."""

from __future__ import annotations

import copy
import math

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from sweep_helpers import EXPERIMENT, write

from experiments import metrics, open_sweep
from experiments.api import list_points
from experiments.config import load_plan, select
from experiments.errors import ConfigError
from experiments.points import METRICS, point_dir, prepare, write_done
from experiments.storage import write_json_atomic
from experiments.summary import SWEEP_FILE, dataset, write_summary
from experiments.sweep import point_config

E, NU, RHO = "objects.block.material.E", "objects.block.material.nu", "objects.block.material.density"


@pytest.fixture
def fake_sweep(tmp_path):
    e = copy.deepcopy(EXPERIMENT)
    e["sweep"] = [{"alias": "E", "path": E, "values": [1e3, 2e3, 4e3]},
                  {"alias": "nu", "path": NU, "values": [0.2, 0.3], "zip": "m"},
                  {"alias": "rho", "path": RHO, "values": [900, 1100], "zip": "m"}]
    e["metrics"] = [{"name": "max_speed"}, {"name": "final_com", "as": "com"}]
    e["expect_diverged"] = [{"E": 4e3, "nu": 0.3}]
    plan = load_plan(write(tmp_path, e))
    out = tmp_path / "out"
    write_json_atomic(out / SWEEP_FILE, plan.to_dict())
    for i, p in enumerate(plan.points):
        if i == 1:
            continue  # never ran: pending
        pdir = point_dir(out, p.key)
        prepare(pdir, point_config(plan, p, 1))
        status = "diverged" if p.values["E"] == 4e3 else "failed" if i == 2 else "ok"
        div = ({"check": "non_finite", "time": 0.05, "step": 7, "particle": 3, "cfl": {}}
               if status == "diverged" else None)
        m = {"max_speed": p.values["E"] / 1e3, "com.x": 0.5, "com.y": 0.25} if status == "ok" else {}
        write_json_atomic(pdir / METRICS, {"status": status, "metrics": m, "divergence": div})
        write_done(pdir, {"status": status, "wall_time": 1.5, "substeps": 10, "divergence": div, "message": ""})
    return plan, out


def test_summary_csv_and_metrics_nc(fake_sweep):
    plan, out = fake_sweep
    csv, nc = write_summary(out)
    df = pd.read_csv(csv)
    assert list(df.columns) == ["E", "nu", "rho", "status", "wall_time", "step_time", "substeps", "max_speed",
                                "com.x", "com.y", "diverged_check", "diverged_time", "point", "message"]
    assert list(df["status"]) == ["ok", "pending", "failed", "ok", "diverged", "diverged (expected)"]
    ds = xr.open_dataset(nc, engine="h5netcdf")
    assert dict(ds.sizes) == {"E": 3, "nu": 2}  # zip group: first alias is the dimension
    assert ds["rho"].dims == ("nu",) and list(ds["rho"].values) == [900, 1100]
    assert ds["rho"].attrs["units"] == "kg/m^3" and ds["nu"].attrs["units"] == "1"
    assert ds["max_speed"].attrs["units"] == "m/s" and ds["com.x"].attrs["units"] == "m"
    assert ds["max_speed"].sel(E=2e3, nu=0.3) == 2.0 and math.isnan(ds["max_speed"].sel(E=2e3, nu=0.2))
    assert math.isnan(ds["max_speed"].sel(E=1e3, nu=0.3)) and ds["status"].sel(E=1e3, nu=0.3) == "pending"
    assert ds["diverged_time"].sel(E=4e3, nu=0.2) == 0.05
    assert open_sweep(out)["max_speed"].equals(ds["max_speed"])
    pts = list_points(out)
    assert len(pts) == 6 and pts["path"].str.contains("points").all()
    assert dataset(out)["status"].shape == (3, 2)


def test_select_only(fake_sweep):
    plan, _ = fake_sweep
    assert [p.values["E"] for p in select(plan, {"nu": 0.3})] == [1e3, 2e3, 4e3]
    assert len(select(plan, {"E": 2000.0000000001, "nu": 0.2})) == 1
    with pytest.raises(ConfigError, match="values: 1000, 2000, 4000"):
        select(plan, {"E": 3e3})
    with pytest.raises(ConfigError, match="unknown alias"):
        select(plan, {"G": 1})


def _run():
    t = np.array([0.0, 0.1, 0.2])
    return xr.Dataset({
        "time": ("frame", t), "max_speed": ("frame", [0.0, 1.0, 3.0]),
        "total_energy": ("frame", [10.0, 10.5, 9.0]), "kinetic_energy": ("frame", [0.0, 1.0, 2.0]),
        "gravitational_energy": ("frame", [10.0, 9.5, 7.0]), "elastic_energy": ("frame", [0.0, 0.0, 0.0]),
        "substeps": ("frame", [0, 5, 6]), "cfl_wave": ("frame", [0.0, 0.3, 0.4]),
        "cfl_advective": ("frame", [0.0, 0.1, 0.5]),
        "com": (("frame", "object", "axis"), np.arange(12.0).reshape(3, 2, 2)),
        "object_name": ("object", ["a", "b"]), "axis": ("axis", ["x", "y"])})


def test_generic_metrics_and_dict_columns():
    specs = [{"name": "final_time"}, {"name": "max_speed"}, {"name": "energy_drift"},
             {"name": "substeps_total"}, {"name": "max_cfl", "params": {"kind": "wave"}, "as": "cfl"},
             {"name": "final_com", "params": {"object": "b"}}]
    out = metrics.compute(_run(), specs)
    assert out == {"final_time": 0.2, "max_speed": 3.0, "energy_drift": 0.05, "substeps_total": 11.0, "cfl": 0.4,
                   "final_com.x": 10.0, "final_com.y": 11.0}
    assert metrics.units_of(specs, "final_com.y") == "m" and metrics.units_of(specs, "cfl") == "1"


def test_registry_register_and_autoload():
    reg = metrics.load_all()
    assert {"final_time", "max_speed", "energy_drift", "substeps_total", "max_cfl"} <= set(reg)

    @metrics.register("test_only_metric", units="s")
    def _m(run, factor=1.0):
        return float(run["time"].values[-1]) * factor

    try:
        assert metrics.compute(_run(), [{"name": "test_only_metric", "params": {"factor": 2}}]) == {
            "test_only_metric": 0.4}
        with pytest.raises(ConfigError, match="takes no parameter"):
            metrics.check_spec({"name": "test_only_metric", "params": {"nope": 1}})
    finally:
        metrics.REGISTRY.pop("test_only_metric")


def test_coordinate_values_are_storable():
    from experiments.summary import coord_values

    assert np.isnan(coord_values([None, 1e-4])[0]) and coord_values([None, 1e-4])[1] == 1e-4
    assert coord_values([True, False]).dtype == np.uint8
    assert list(coord_values(["a", {"type": "snow"}, None])) == ["a", '{"type":"snow"}', "null"]
    assert coord_values([1, 2]).dtype.kind == "i"


def test_metrics_nc_is_what_to_netcdf_writes(fake_sweep, tmp_path):
    """write_dataset goes through xarray's H5NetCDFStore (no dask scheduler asked for a lock): the file must read
    back as the one Dataset.to_netcdf writes, attributes and types included."""
    from experiments.summary import write_dataset

    plan, out = fake_sweep
    write_summary(out)
    ds = dataset(out)
    write_dataset(ds, tmp_path / "store.nc")
    ds.to_netcdf(tmp_path / "xarray.nc", engine="h5netcdf")
    with xr.open_dataset(tmp_path / "store.nc", engine="h5netcdf") as a, \
            xr.open_dataset(tmp_path / "xarray.nc", engine="h5netcdf") as b:
        xr.testing.assert_identical(a.load(), b.load())
        assert all(a[v].dtype == b[v].dtype for v in a.variables)
        assert a["max_speed"].attrs["units"] == "m/s"
