"""The run file `run.nc` (HDF5 through h5netcdf, xarray/CF conventions) and small atomic-file helpers.

Layout (docs/architecture.md, "Run file"): dimensions `frame` and `snapshot` (both unlimited, appended
as the run goes), `particle` (pool capacity), `axis` (x, y[, z]) and `object`. Every variable carries
`units` and `long_name`. The global attribute `complete` is 0 until `RunWriter.finish` sets it to 1;
frames are written and marked valid in blocks, so a run killed mid-way leaves a readable file with
complete=0.

    with RunWriter(path, sim, scene=spec.to_dict(), record=Record(("position",), every=2)) as w:
        for frame in sim.frames(duration, fps):
            w.append(frame, sim)
        w.finish("ok")

Read it back with `open_run_file(path)` (lazy `xr.open_dataset(..., engine="h5netcdf")`).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")  # shared file systems; one writer per file anyway

import h5netcdf  # noqa: E402
import h5py  # noqa: E402

from engine.materials import KINDS  # noqa: E402

RUN_FILE = "run.nc"
MAX_PARTICLE_CHUNK = 65536
FRAME_CHUNK = 512
STR = h5py.string_dtype()
COMPRESS = {"compression": "gzip", "compression_opts": 4, "shuffle": True}

# record field name -> (engine particle array, units, long_name)
FLUSH_FRAMES = 200  # diagnostics rows buffered before a write
FLUSH_SECONDS = 2.0  # ... or this much wall time
FSYNC_SECONDS = 10.0  # at most this long between fsyncs of the run file (power loss)
PARTICLE_FIELDS: dict[str, tuple[str, str, str]] = {
    "position": ("x", "m", "particle position"),
    "velocity": ("v", "m/s", "particle velocity"),
}
# frame variable <- diagnostics key (engine.Simulation.diagnostics)
SCALAR_DIAGNOSTICS = (("kinetic_energy", "kinetic"), ("gravitational_energy", "gravitational"),
                      ("elastic_energy", "elastic"), ("plastic_work", "plastic"), ("total_energy", "total"),
                      ("total_mass", "mass"), ("max_speed", "max_speed"))
OBJECT_DIAGNOSTICS = (("com", "object_com"), ("com_velocity", "object_velocity"), ("bbox_min", "object_bbox_min"),
                      ("bbox_max", "object_bbox_max"))
LAYOUT_VERSION = 1  # of run.nc's variables and their meaning: bump on a change (part of experiments.code_digest)
H5_NAMES = {"object": "_nc4_non_coord_object"}  # variable -> HDF5 dataset, where h5netcdf renames it
MATERIAL_CODES = ", ".join(f"{k} {s.flag}" for k, s in KINDS.items())  # from the engine's material registry


@dataclass(frozen=True)
class Record:
    """Which particle fields go into `run.nc`, and how often: frames 0, every, 2*every, ... and the last."""

    fields: tuple[str, ...] = ("position", "velocity")
    every: int = 1

    def __post_init__(self) -> None:
        unknown = [f for f in self.fields if f not in PARTICLE_FIELDS]
        if unknown:
            raise ValueError(f"record.fields: unknown field(s) {unknown}; choose from {sorted(PARTICLE_FIELDS)}")
        if int(self.every) < 1:
            raise ValueError(f"record.every: must be >= 1, got {self.every}")
        object.__setattr__(self, "fields", tuple(self.fields))
        object.__setattr__(self, "every", int(self.every))

    @classmethod
    def coerce(cls, value: Record | Mapping | None) -> Record:
        if value is None:
            return cls()
        if isinstance(value, Record):
            return value
        return cls(fields=tuple(value.get("fields", cls.fields)), every=int(value.get("every", cls.every)))

    def to_dict(self) -> dict:
        return {"fields": list(self.fields), "every": self.every}


def _units(dim: int, three_d: str, two_d: str) -> str:
    return two_d if dim == 2 else three_d


def color_hex(c: Any) -> str:
    """An object colour as '#rrggbb' (from an int 0xRRGGBB, an (r, g, b) in 0-1 or 0-255, or a string)."""
    if isinstance(c, str):
        return c
    if isinstance(c, int | np.integer):
        return f"#{int(c) & 0xFFFFFF:06x}"
    if isinstance(c, Sequence) and len(c) >= 3:
        rgb = [float(v) for v in c[:3]]
        scale = 255.0 if max(rgb) <= 1.0 else 1.0
        return "#" + "".join(f"{int(round(min(max(v * scale, 0), 255))):02x}" for v in rgb)
    return str(c)


class RunWriter:
    """Writes one run: layout, static particle data and object table up front, then one frame at a time.

    Crash safety: the whole layout is created and flushed before the first frame, at its planned size
    (`frames` rows along `frame`, `snapshots` along `snapshot`), uncompressed and with every chunk
    allocated, so writing a frame changes no HDF5 metadata, only data in place and the attributes
    `valid_frames` / `valid_snapshots`, set after the data they count is flushed. A run killed at any
    moment (SIGKILL, out of memory, power loss after the last fsync) leaves a file whose first
    `valid_frames` frames read back; `open_run_file` cuts an unfinished file there. `finish` shrinks the
    dimensions to what was written."""

    def __init__(self, path: str | os.PathLike, sim: Any, *, scene: Mapping | None = None,
                 record: Record | Mapping | None = None, colors: Sequence | None = None,
                 attrs: Mapping | None = None, frames: int = FRAME_CHUNK, snapshots: int | None = None):
        self.path = Path(path)
        self.record = Record.coerce(record)
        self.sim = sim
        self.dim = int(sim.domain.dim)
        self.n_frames = 0
        self._last_flush = self._last_fsync = time.monotonic()
        self.n_snapshots = 0
        self.closed = False
        single = getattr(getattr(sim, "numerics", None), "precision", "f32") != "f64"
        self._pdtype = np.float32 if single else np.float64
        self._planned = (max(int(frames), 1), max(int(snapshots if snapshots is not None else frames), 1))
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists():
            self.path.unlink()
        # Laid out under a temporary name, flushed, then renamed: `run.nc` never exists half-created.
        tmp = self.path.with_name(self.path.name + ".tmp")
        f = h5netcdf.File(tmp, "w")
        try:
            self.f = f
            self._create(scene or {}, colors, attrs or {})
            f.close()
            _fsync_path(tmp)
        except BaseException:
            f.close()
            tmp.unlink(missing_ok=True)
            raise
        os.replace(tmp, self.path)
        self._open()

    @classmethod
    def resume(cls, path: str | os.PathLike, sim: Any, *, frames: int, snapshots: int) -> RunWriter:
        """Continue an unfinished run file after its first `frames` frames and `snapshots` snapshots (a
        checkpoint's); what the killed run wrote after them is overwritten."""
        self = cls.__new__(cls)
        self.path, self.sim, self.dim = Path(path), sim, int(sim.domain.dim)
        self.closed = False
        self._last_flush = self._last_fsync = time.monotonic()
        self._open()
        h = self.h5
        self.record = Record.coerce(json.loads(h.attrs["record"]))
        self._pdtype = np.float32 if getattr(sim.numerics, "precision", "f32") != "f64" else np.float64
        self._planned = (h["time"].shape[0], h["snapshot_time"].shape[0])
        if int(h.attrs.get("valid_frames", 0)) < frames or int(h.attrs.get("valid_snapshots", 0)) < snapshots:
            self.h5.close()
            raise ValueError(f"{path}: holds fewer frames than the checkpoint")
        self.n_frames, self.n_snapshots = int(frames), int(snapshots)
        h.attrs["status"] = "running"
        self._mark()
        return self

    def _open(self) -> None:
        self.h5 = h5py.File(self.path, "r+")
        names = ["time", *(v for v, _ in SCALAR_DIAGNOSTICS), "momentum", "angular_momentum", "substeps",
                 "dt_min", "dt_max", "cfl_wave", "cfl_advective"]
        if len(self.sim.object_names):
            names += [v for v, _ in OBJECT_DIAGNOSTICS]
        self._ds = {v: self._h5(v) for v in names}  # dataset handles: a lookup by name costs ~40 us
        self._cols = {v: np.empty((FLUSH_FRAMES, *ds.shape[1:]), ds.dtype) for v, ds in self._ds.items()}
        self._n_buf = 0

    # ------------------------------------------------------------------ layout
    def _var(self, name: str, dims: tuple[str, ...], dtype: Any, units: str, long_name: str,
             chunks: tuple[int, ...] | None = None, compress: bool = False, **attrs: Any):
        kw: dict[str, Any] = {}
        if chunks is not None:
            kw["chunks"] = chunks
        if compress and dtype is not STR:
            kw.update(COMPRESS)
        elif dtype is not STR and chunks is not None:
            kw["dcpl"] = _early_allocation()
        if dtype is not STR and np.dtype(dtype).kind == "f":
            kw["fillvalue"] = np.nan
        if "snapshot" in dims:  # big: allocated (sparse), never filled; past valid_snapshots means nothing
            kw["fill_time"] = "never"
        v = self.f.create_variable(name, dims, dtype, **kw)
        v.attrs["units"] = units
        v.attrs["long_name"] = long_name
        for k, a in attrs.items():
            v.attrs[k] = a
        return v

    def _create(self, scene: Mapping, colors: Sequence | None, attrs: Mapping) -> None:
        f, sim, dim = self.f, self.sim, self.dim
        cap = int(sim.capacity)
        names = list(sim.object_names)
        n_obj = len(names)
        f.dimensions = {"particle": cap, "axis": dim, "object": n_obj, "frame": None, "snapshot": None}
        pchunk = min(cap, MAX_PARTICLE_CHUNK)
        per_depth = dim == 2
        static_compressed = not sim.emitters  # written once; an emitter run rewrites them at snapshots

        ax = self._var("axis", ("axis",), STR, "-", "spatial axis")
        ax[:] = np.array(["x", "y", "z"][:dim], dtype=object)
        for name, vals, long_name in (("object_name", names, "object name"),
                                      ("object_kind", list(sim.object_kinds), "object material family"),
                                      ("object_color", [color_hex(c) for c in (colors or [])] or
                                       [color_hex(getattr(o, "color", 0xFFFFFF))
                                        for o in [*sim.objects, *sim.emitters]], "object display colour")):
            v = self._var(name, ("object",), STR, "-", long_name)
            if n_obj:
                v[:] = np.array([str(x) for x in vals], dtype=object)

        self._var("material", ("particle",), np.int8, "1", f"material kind ({MATERIAL_CODES}; -1 never born)",
                  chunks=(pchunk,), compress=static_compressed, flag_values=np.array(list(KINDS), dtype=np.int8),
                  flag_meanings=" ".join(s.flag for s in KINDS.values()))
        self._var("object", ("particle",), np.int32, "1", "object index along the object dimension (-1 never born)",
                  chunks=(pchunk,), compress=static_compressed)
        self._var("mass", ("particle",), np.float64, _units(dim, "kg", "kg/m"),
                  "particle mass" + (" per unit depth" if per_depth else ""), chunks=(pchunk,),
                  compress=static_compressed)
        self._var("birth_time", ("particle",), np.float64, "s", "time the particle was born (NaN never born)",
                  chunks=(pchunk,), compress=static_compressed)
        self._write_static(self.f.variables.__getitem__)

        fc = (min(FRAME_CHUNK, self._planned[0]),)
        self._var("time", ("frame",), np.float64, "s", "simulation time of the frame", chunks=fc)
        energy_units = _units(dim, "J", "J/m")
        for name, long_name in (("kinetic_energy", "kinetic energy"), ("gravitational_energy", "gravitational energy"),
                                ("elastic_energy", "elastic (strain) energy"),
                                ("plastic_work", "work dissipated by plasticity"),
                                ("total_energy", "kinetic + gravitational + elastic energy")):
            self._var(name, ("frame",), np.float64, energy_units,
                      long_name + (" per unit depth" if per_depth else ""), chunks=fc)
        self._var("total_mass", ("frame",), np.float64, "kg", "total particle mass", chunks=fc)
        self._var("momentum", ("frame", "axis"), np.float64, "kg m/s", "total linear momentum",
                  chunks=(fc[0], dim))
        if dim == 2:
            self._var("angular_momentum", ("frame",), np.float64, "kg m^2/s",
                      "total angular momentum about the origin (z component)", chunks=fc)
        else:
            self._var("angular_momentum", ("frame", "axis"), np.float64, "kg m^2/s",
                      "total angular momentum about the origin", chunks=(fc[0], dim))
        self._var("max_speed", ("frame",), np.float64, "m/s", "largest particle speed", chunks=fc)
        self._var("dt_min", ("frame",), np.float64, "s", "smallest substep since the previous frame", chunks=fc)
        self._var("dt_max", ("frame",), np.float64, "s", "largest substep since the previous frame", chunks=fc)
        self._var("substeps", ("frame",), np.int64, "1", "substeps since the previous frame", chunks=fc)
        self._var("cfl_wave", ("frame",), np.float64, "1", "max wave CFL number c dt / dx since the previous frame",
                  chunks=fc)
        self._var("cfl_advective", ("frame",), np.float64, "1",
                  "max advective CFL number |v| dt / dx since the previous frame", chunks=fc)
        oc = (min(64, fc[0]), max(n_obj, 1), dim)
        for name, units, long_name in (("com", "m", "object centre of mass"),
                                       ("com_velocity", "m/s", "object centre-of-mass velocity"),
                                       ("bbox_min", "m", "object bounding box lower corner"),
                                       ("bbox_max", "m", "object bounding box upper corner")):
            self._var(name, ("frame", "object", "axis"), np.float64, units, long_name, chunks=oc)

        sc = (min(FRAME_CHUNK, self._planned[1]),)
        self._var("snapshot_time", ("snapshot",), np.float64, "s", "simulation time of the particle snapshot",
                  chunks=sc)
        self._var("snapshot_frame", ("snapshot",), np.int64, "1", "frame index of the particle snapshot",
                  chunks=sc)
        for field in self.record.fields:
            _, units, long_name = PARTICLE_FIELDS[field]
            self._var(field, ("snapshot", "particle", "axis"), self._pdtype, units, long_name,
                      chunks=(1, pchunk, dim))
        f.resize_dimension("frame", self._planned[0])
        f.resize_dimension("snapshot", self._planned[1])

        domain = sim.domain
        f.attrs["Conventions"] = "CF-1.8"
        f.attrs["title"] = f"MPM run {scene.get('name', '')}".strip()
        f.attrs["complete"] = np.int8(0)
        f.attrs["status"] = "running"
        f.attrs["valid_frames"] = np.int64(0)
        f.attrs["valid_snapshots"] = np.int64(0)
        f.attrs["dim"] = np.int32(dim)
        f.attrs["dx"] = float(domain.dx)
        f.attrs["domain_size"] = np.asarray(domain.size, dtype=np.float64)
        f.attrs["engine_version"] = _engine_version()
        f.attrs["scene"] = json.dumps(scene, sort_keys=True, default=_json_default)
        f.attrs["record"] = json.dumps(self.record.to_dict())
        f.attrs["created"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        for k, v in attrs.items():
            f.attrs[k] = v

    def _h5(self, name: str) -> Any:
        """The HDF5 dataset of a variable (h5netcdf renames a variable that shares a dimension's name)."""
        return self.h5[H5_NAMES.get(name, name)]

    def _write_static(self, v: Any) -> None:
        st = self.sim.static_particle_data()
        born = np.isfinite(st["birth"])
        v("material")[:] = np.where(born, st["kind"], -1).astype(np.int8)
        v("object")[:] = np.where(born, st["object"], -1).astype(np.int32)
        v("mass")[:] = np.where(born, st["mass"], np.nan)
        v("birth_time")[:] = st["birth"]

    def _mark(self, fsync: bool = False) -> None:
        """Flush the data written so far, then record how much of it is valid (and flush that)."""
        h = self.h5
        h.flush()
        h.attrs.modify("valid_frames", np.int64(self.n_frames))  # in place: same type and size
        h.attrs.modify("valid_snapshots", np.int64(self.n_snapshots))
        h.flush()
        if fsync or time.monotonic() - self._last_fsync > FSYNC_SECONDS:
            os.fsync(h.id.get_vfd_handle())
            self._last_fsync = time.monotonic()

    def sync(self) -> None:
        """Write everything buffered and make it durable (before a checkpoint)."""
        self._flush_frames()
        self._mark(fsync=True)

    # ------------------------------------------------------------------ frames
    def append(self, frame: Any, sim: Any | None = None, *, snapshot: bool | None = None) -> None:
        """Append one frame of diagnostics; also a particle snapshot every `record.every` frames (or if
        `snapshot` is True). Diagnostics are buffered in columns and written in blocks, and what was written
        is marked valid, every FLUSH_FRAMES frames or FLUSH_SECONDS of wall time and at the end, so a
        killed run loses at most that much of its tail and the file stays readable. A snapshot is written
        when it is taken and counted valid at the next mark."""
        sim = sim or self.sim
        i = self._n_buf
        if i == FLUSH_FRAMES:
            self._flush_frames()
            i = 0
        d, s, c = frame.diagnostics, frame.stats, self._cols
        c["time"][i] = frame.time
        for var, key in SCALAR_DIAGNOSTICS:
            c[var][i] = d[key]
        c["momentum"][i] = d["momentum"]
        c["angular_momentum"][i] = np.asarray(d["angular_momentum"]).reshape(-1)[-1] if self.dim == 2 \
            else d["angular_momentum"]
        n = int(s.substeps)
        c["substeps"][i] = n
        c["dt_min"][i] = s.dt_min if n and math.isfinite(s.dt_min) else np.nan
        c["dt_max"][i] = s.dt_max if n else np.nan
        c["cfl_wave"][i], c["cfl_advective"][i] = s.cfl_wave, s.cfl_advective
        if "com" in c:
            for var, key in OBJECT_DIAGNOSTICS:
                c[var][i] = d[key]
        self._n_buf = i + 1
        if snapshot is None:
            snapshot = frame.index % self.record.every == 0
        if snapshot and self.record.fields:
            self._snapshot(frame, sim)
        if self._n_buf >= FLUSH_FRAMES or time.monotonic() - self._last_flush > FLUSH_SECONDS:
            self._flush_frames()
            self._mark()

    def _grow(self, name: str, dim_index: int, needed: int) -> None:
        """More frames or snapshots than planned: extend (a metadata change, the one unsafe moment)."""
        size = max(needed, 2 * self._planned[dim_index])
        self._planned = (size, self._planned[1]) if dim_index == 0 else (self._planned[0], size)
        dim = ("frame", "snapshot")[dim_index]
        for name, ds in self.h5.items():
            dims = [d[0].name.rsplit("/", 1)[-1] if len(d) else None for d in ds.dims]
            if dim in dims:
                ds.resize(size, axis=dims.index(dim))
            elif name == dim:
                ds.resize((size,))

    def _flush_frames(self) -> None:
        """Write the buffered diagnostics columns as one block along `frame`."""
        n, self._n_buf = self._n_buf, 0
        self._last_flush = time.monotonic()
        if not n:
            return
        i0 = self.n_frames
        if i0 + n > self._planned[0]:
            self._grow("frame", 0, i0 + n)
        for var, col in self._cols.items():
            self._ds[var][i0:i0 + n] = col[:n]
        self.n_frames += n

    def _snapshot(self, frame: Any, sim: Any) -> None:
        h, j = self.h5, self.n_snapshots
        if j + 1 > self._planned[1]:
            self._grow("snapshot", 1, j + 1)
        arrays = sim.particles(tuple(PARTICLE_FIELDS[k][0] for k in self.record.fields))
        h["snapshot_time"][j] = float(frame.time)
        h["snapshot_frame"][j] = int(frame.index)
        for field in self.record.fields:
            h[field][j] = arrays[PARTICLE_FIELDS[field][0]].astype(self._pdtype)
        if sim.emitters:
            self._write_static(self._h5)
        self.n_snapshots += 1

    # ------------------------------------------------------------------ end
    def finish(self, status: str, *, complete: bool = True, attrs: Mapping | None = None) -> None:
        """Set the final status and `complete` (1 when the run ended, whatever its status), cut the
        dimensions of an ended run to what was written, and close."""
        if self.closed:
            return
        try:
            self._flush_frames()
            if self.sim.emitters:
                self._write_static(self._h5)
            self._mark()
        finally:
            self.close()
        with h5netcdf.File(self.path, "r+") as f:
            if complete:  # an unfinished file keeps its planned size for a resume; readers cut it
                f.resize_dimension("frame", self.n_frames)
                f.resize_dimension("snapshot", self.n_snapshots)
            f.attrs["status"] = status
            for k, v in (attrs or {}).items():
                f.attrs[k] = v
            f.attrs["complete"] = np.int8(1 if complete else 0)
        _fsync_path(self.path)

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self.h5.close()

    def __enter__(self) -> RunWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if not self.closed:  # left without finish(): keep the file readable, complete stays 0
            self.finish("interrupted" if exc_type is KeyboardInterrupt else "failed", complete=False)


def _early_allocation():
    """Dataset creation properties that allocate every chunk when the dataset is created."""
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    return dcpl


def _fsync_path(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _remember_read_only_dimension_sizes() -> None:
    """h5netcdf works out the size of an unlimited dimension (`frame`, `snapshot`) from every variable that
    uses it, on every shape query, so opening a run file with xarray made O(variables^2) HDF5 reference
    look-ups (~0.4 s a file, paid by every point's metrics). A file opened read-only cannot change size
    under its reader here (a run file is only ever appended by its own writer), so each size is kept once
    read. Files opened for writing are left as h5netcdf has them."""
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


def open_run_file(path: str | os.PathLike, **kwargs: Any):
    """The run file as a lazily loaded xarray Dataset; an unfinished file (complete=0) is cut to the frames
    and snapshots it marks valid (attributes `valid_frames`, `valid_snapshots`)."""
    import xarray as xr

    _remember_read_only_dimension_sizes()

    ds = xr.open_dataset(Path(path), engine="h5netcdf", **kwargs)
    if int(ds.attrs.get("complete", 1)) or "valid_frames" not in ds.attrs:
        return ds
    cut = ds.isel(frame=slice(0, int(ds.attrs["valid_frames"])),
                  snapshot=slice(0, int(ds.attrs.get("valid_snapshots", 0))))
    cut.set_close(ds.close)
    return cut


def _engine_version() -> str:
    try:
        from engine import ENGINE_VERSION
    except Exception:  # pragma: no cover - engine always importable in this project
        return "unknown"
    return ENGINE_VERSION


# ---------------------------------------------------------------------- JSON helpers
def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    if isinstance(o, tuple | set):
        return list(o)
    if hasattr(o, "model_dump"):
        return o.model_dump()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def to_json(obj: Any, **kw: Any) -> str:
    """JSON with numpy scalars/arrays allowed; NaN/inf written as null-free JSON extensions (allow_nan)."""
    return json.dumps(obj, default=_json_default, **kw)


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Write to a temporary name in the same folder, fsync, then os.replace into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~current_umask())  # mkstemp makes 0600; a result file follows the umask
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_json_atomic(path: str | os.PathLike, obj: Any) -> None:
    write_text_atomic(path, to_json(obj, indent=2, sort_keys=True) + "\n")


def read_json(path: str | os.PathLike) -> Any:
    with open(path) as fh:
        return json.load(fh)
