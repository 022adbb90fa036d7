"""Reading `run.nc`: `open_run_file` (lazy xarray through h5netcdf, for notebooks and tools) and
`load_run_file` (the whole file into memory through h5py, for the metrics of a run just written).

Both give the same Dataset (`xr.testing.assert_identical(load_run_file(p), open_run_file(p).load())`, tested):
variables with their dimensions and attributes, `axis` as the coordinate, the global attributes, an
unfinished file (complete=0) cut to the frames and snapshots it marks valid (`valid_frames`,
`valid_snapshots`). xarray's open through h5netcdf costs about 0.1 s a run file (31 variables, their
dimension scales and attributes read through two layers); reading the same datasets with h5py and
decoding them as h5netcdf and xarray do costs a few ms.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .run_file_layout import H5_NAMES, h5py

HIDDEN_ATTRS = frozenset(("REFERENCE_LIST", "CLASS", "DIMENSION_LIST", "NAME", "_Netcdf4Dimid",
                          "_Netcdf4Coordinates", "_nc3_strict", "_NCProperties"))  # h5netcdf's own
PURE_DIMENSION = b"This is a netCDF dimension but not a netCDF variable"
VARIABLE_NAMES = {h5: name for name, h5 in H5_NAMES.items()}
LOAD_BYTES = 256 * 2**20  # read_run_file loads a run file up to this size into memory


def _remember_read_only_dimension_sizes() -> None:
    """h5netcdf works out the size of an unlimited dimension (`frame`, `snapshot`) from every variable that
    uses it, on every shape query, so opening a run file with xarray made O(variables^2) HDF5 reference
    look-ups (~0.4 s a file). A file opened read-only cannot change size under its reader here (a run file
    is only ever appended by its own writer), so each size is kept once read. Files opened for writing are
    left as h5netcdf has them."""
    from h5netcdf.dimensions import Dimension

    if getattr(Dimension, "_size_remembered", False):
        return
    computed = Dimension.size.fget

    def size(self):
        root = self._parent._root
        if root._writable:
            return computed(self)
        known = root.__dict__.setdefault("_read_dimension_sizes", {})  # per open file (h5netcdf makes a new
        if self._h5path not in known:  # Dimension object on many look-ups)
            known[self._h5path] = computed(self)
        return known[self._h5path]

    Dimension.size = property(size, doc=Dimension.size.__doc__)
    Dimension._size_remembered = True


def _cut(ds: Any) -> Any:
    """An unfinished run's Dataset cut to what it marks valid (a finished one as it is)."""
    if int(ds.attrs.get("complete", 1)) or "valid_frames" not in ds.attrs:
        return ds
    return ds.isel(frame=slice(0, int(ds.attrs["valid_frames"])),
                   snapshot=slice(0, int(ds.attrs.get("valid_snapshots", 0))))


def open_run_file(path: str | os.PathLike, **kwargs: Any):
    """The run file as a lazily loaded xarray Dataset; an unfinished file (complete=0) is cut to the frames
    and snapshots it marks valid (attributes `valid_frames`, `valid_snapshots`)."""
    import xarray as xr

    _remember_read_only_dimension_sizes()
    ds = xr.open_dataset(Path(path), engine="h5netcdf", **kwargs)
    cut = _cut(ds)
    if cut is not ds:
        cut.set_close(ds.close)
    return cut


def _attr(attrs: Any, key: str) -> Any:
    """An attribute as h5netcdf returns it: fixed-length strings decoded, one-element arrays as scalars."""
    value = attrs[key]
    info = h5py.check_string_dtype(attrs.get_id(key).dtype)
    if info is not None and info.length is not None and info.length > 1:
        value = value.decode(info.encoding, "surrogateescape") if np.isscalar(value) else \
            [b.decode(info.encoding, "surrogateescape") for b in value.flat]
    elif info is not None and not np.isscalar(value):
        value = value.tolist()
    if isinstance(value, np.ndarray | list) and len(value) == 1:
        return value[0]
    return value


def attribute(attrs: Any, key: str, default: Any = None) -> Any:
    """One HDF5 attribute of a run file as `open_run_file(...).attrs[key]` gives it (`default` if absent)."""
    return _attr(attrs, key) if key in attrs else default


def valid_snapshots(h5: Any) -> int:
    """How many particle snapshots of an open run file (h5py) are valid: all of a finished run's, the
    `valid_snapshots` an unfinished one marks."""
    n = h5["snapshot_time"].shape[0]
    if not int(attribute(h5.attrs, "complete", 1)):
        n = min(n, int(attribute(h5.attrs, "valid_snapshots", n)))
    return n


def _attrs(obj: Any, skip: tuple[str, ...] = ()) -> dict:
    return {k: _attr(obj.attrs, k) for k in obj.attrs if k not in HIDDEN_ATTRS and k not in skip}


def load_run_file(path: str | os.PathLike):
    """The whole run file read into memory through h5py, as `open_run_file(path).load()` gives it."""
    import xarray as xr

    variables, coords = {}, {}
    with h5py.File(Path(path), "r") as h5:
        for h5name, ds in h5.items():
            if ds.attrs.get("CLASS") == b"DIMENSION_SCALE" and bytes(ds.attrs.get("NAME", b"")).startswith(
                    PURE_DIMENSION):
                continue
            if "DIMENSION_LIST" in ds.attrs:
                dims = tuple(h5[refs[0]].name.rsplit("/", 1)[-1] for refs in ds.attrs["DIMENSION_LIST"])
            else:  # a dimension's own coordinate variable
                dims = (h5name,)
            data = ds[()]
            if h5py.check_string_dtype(ds.dtype) is not None:  # xarray decodes them to fixed-width str
                data = np.array([x.decode() if isinstance(x, bytes) else x for x in data.flat],
                                dtype=str).reshape(data.shape)
            var = xr.Variable(dims, data, _attrs(ds, ("_FillValue",)))
            name = VARIABLE_NAMES.get(h5name, h5name)
            (coords if name in dims else variables)[name] = var
        attrs = _attrs(h5)
    return _cut(xr.Dataset(variables, coords=coords, attrs=attrs))


def read_run_file(path: str | os.PathLike):
    """The run file for computing on it: into memory (`load_run_file`) up to LOAD_BYTES, else lazily
    (`open_run_file`, the particle snapshots of a big run read only where a metric asks for them)."""
    path = Path(path)
    return load_run_file(path) if path.stat().st_size <= LOAD_BYTES else open_run_file(path)


def last_snapshot_time(path: str | os.PathLike) -> float | None:
    """Simulation time (s) of the last valid particle-position snapshot of a run file; None when it stored
    no positions or no snapshot, or cannot be read (read through h5py: a few ms, where an xarray open of
    the whole file cost 0.1-1 s on a loaded machine)."""
    try:
        with h5py.File(Path(path), "r") as h5:
            if "position" not in h5 or "snapshot_time" not in h5:
                return None
            n = valid_snapshots(h5)
            return float(h5["snapshot_time"][n - 1]) if n else None
    except (OSError, KeyError, ValueError):
        return None
