"""The layout of the run file `run.nc`: its variables, units and attributes, and creating it.

Dimensions `frame` and `snapshot` (unlimited: created at the run's planned size, cut when it ends),
`particle` (pool capacity), `axis` (x, y[, z]) and `object`. Every variable carries `units` and
`long_name` (docs/architecture.md, "Run file").

Creating the variables through h5netcdf costs about 0.1 s a file (31 variables, their dimension scales),
paid by every sweep point. The layout depends only on a few numbers (`Shape`: capacity, objects, planned
frames and snapshots, recorded fields, precision), the same for every point of a sweep over material
parameters, so the empty file of a shape is made once per process through h5netcdf and kept as bytes
(`TEMPLATE_BYTES` at most); a run file is that template written out, then filled through h5py (`fill`:
object table, static particle data, global attributes, written the way h5netcdf writes them).
"""

from __future__ import annotations

import datetime as _dt
import json
import os
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")  # shared file systems; one writer per file anyway

import h5netcdf  # noqa: E402
import h5py  # noqa: E402

from engine.materials import KINDS  # noqa: E402

from .json_files import _json_default  # noqa: E402

RUN_FILE = "run.nc"
MAX_PARTICLE_CHUNK = 65536
FRAME_CHUNK = 512
STR = h5py.string_dtype()
COMPRESS = {"compression": "gzip", "compression_opts": 4, "shuffle": True}
TEMPLATE_BYTES = 32 * 2**20  # most data (not holes) of an empty run file kept as a template (bigger: made each time)
TEMPLATES_KEPT = 4

# record field name -> (engine particle array, units, long_name)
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
FRAME_VARIABLES = ("time", *(v for v, _ in SCALAR_DIAGNOSTICS), "momentum", "angular_momentum", "substeps",
                   "dt_min", "dt_max", "cfl_wave", "cfl_advective")  # written per frame (objects: + OBJECT_...)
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


@dataclass(frozen=True)
class Shape:
    """What fixes a run file's variables (everything but their data and the global attributes)."""

    dim: int
    capacity: int
    objects: int
    frames: int  # planned rows along `frame` and `snapshot`
    snapshots: int
    fields: tuple[str, ...]
    precision: str  # of the particle fields: "f32" or "f64"
    static_compressed: bool  # static particle data gzip-compressed (no emitters: written once)

    @property
    def particle_dtype(self) -> type:
        return np.float32 if self.precision != "f64" else np.float64


def h5_name(name: str) -> str:
    """The HDF5 dataset of a variable (h5netcdf renames a variable that shares a dimension's name)."""
    return H5_NAMES.get(name, name)


def set_attr(attrs: Any, key: str, value: Any) -> None:
    """Write an HDF5 attribute as h5netcdf writes it (a non-string scalar as a one-element array)."""
    dtype = value.dtype if hasattr(value, "dtype") else np.asarray(value).dtype
    if np.isscalar(value) and dtype.kind not in "SU":
        value = np.atleast_1d(value)
    attrs[key] = value


# ---------------------------------------------------------------------- creating the file
_TEMPLATES: OrderedDict[Shape, tuple[int, list[tuple[int, bytes]]]] = OrderedDict()  # size, data segments
BLOCK = 4096  # bytes: runs of zero blocks in a template are left as holes (the space of unwritten chunks)


def create(path: Path, shape: Shape) -> None:
    """Write the empty run file of `shape` at `path` (from the process's template when there is one), as
    sparse as h5netcdf leaves it: the allocated, never-filled chunks are holes, not zeros on disk."""
    template = _TEMPLATES.get(shape)
    if template is not None:
        _TEMPLATES.move_to_end(shape)
        size, segments = template
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        try:
            for offset, data in segments:
                os.pwrite(fd, data, offset)
            os.ftruncate(fd, size)
        finally:
            os.close(fd)
        return
    with h5netcdf.File(path, "w") as f:
        _layout(f, shape)
    data = path.read_bytes()
    segments = _data_segments(data)
    if sum(len(d) for _, d in segments) <= TEMPLATE_BYTES:
        _TEMPLATES[shape] = (len(data), segments)
        while len(_TEMPLATES) > TEMPLATES_KEPT:
            _TEMPLATES.popitem(last=False)


def _data_segments(data: bytes) -> list[tuple[int, bytes]]:
    """(offset, bytes) of the runs of BLOCK-sized blocks of `data` that are not all zero."""
    n = -(-len(data) // BLOCK)
    blocks = np.zeros(n * BLOCK, np.uint8)
    blocks[:len(data)] = np.frombuffer(data, np.uint8)
    used = np.concatenate([[False], blocks.reshape(n, BLOCK).any(axis=1), [False]])
    edges = np.flatnonzero(used[1:] != used[:-1]).reshape(-1, 2)  # [first, past-last) block of each run
    return [(int(a) * BLOCK, data[a * BLOCK:b * BLOCK]) for a, b in edges]


def _var(f: Any, name: str, dims: tuple[str, ...], dtype: Any, units: str, long_name: str,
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
    v = f.create_variable(name, dims, dtype, **kw)
    v.attrs["units"] = units
    v.attrs["long_name"] = long_name
    for k, a in attrs.items():
        v.attrs[k] = a
    return v


def _layout(f: Any, s: Shape) -> None:
    """Every variable of a run file of shape `s`, with its attributes; no data but the axis names."""
    dim, cap, n_obj = s.dim, s.capacity, s.objects
    f.dimensions = {"particle": cap, "axis": dim, "object": n_obj, "frame": None, "snapshot": None}
    pchunk = min(cap, MAX_PARTICLE_CHUNK)
    depth = " per unit depth" if dim == 2 else ""

    _var(f, "axis", ("axis",), STR, "-", "spatial axis")[:] = np.array(["x", "y", "z"][:dim], dtype=object)
    for name, long_name in (("object_name", "object name"), ("object_kind", "object material family"),
                            ("object_color", "object display colour")):
        _var(f, name, ("object",), STR, "-", long_name)

    static = {"chunks": (pchunk,), "compress": s.static_compressed}
    _var(f, "material", ("particle",), np.int8, "1", f"material kind ({MATERIAL_CODES}; -1 never born)",
         flag_values=np.array(list(KINDS), dtype=np.int8), flag_meanings=" ".join(k.flag for k in KINDS.values()),
         **static)
    _var(f, "object", ("particle",), np.int32, "1", "object index along the object dimension (-1 never born)",
         **static)
    _var(f, "mass", ("particle",), np.float64, "kg/m" if dim == 2 else "kg", "particle mass" + depth, **static)
    _var(f, "birth_time", ("particle",), np.float64, "s", "time the particle was born (NaN never born)", **static)

    fc = (min(FRAME_CHUNK, s.frames),)
    _var(f, "time", ("frame",), np.float64, "s", "simulation time of the frame", chunks=fc)
    energy_units = "J/m" if dim == 2 else "J"
    for name, long_name in (("kinetic_energy", "kinetic energy"), ("gravitational_energy", "gravitational energy"),
                            ("elastic_energy", "elastic (strain) energy"),
                            ("plastic_work", "work dissipated by plasticity"),
                            ("total_energy", "kinetic + gravitational + elastic energy")):
        _var(f, name, ("frame",), np.float64, energy_units, long_name + depth, chunks=fc)
    _var(f, "total_mass", ("frame",), np.float64, "kg", "total particle mass", chunks=fc)
    _var(f, "momentum", ("frame", "axis"), np.float64, "kg m/s", "total linear momentum", chunks=(fc[0], dim))
    if dim == 2:
        _var(f, "angular_momentum", ("frame",), np.float64, "kg m^2/s",
             "total angular momentum about the origin (z component)", chunks=fc)
    else:
        _var(f, "angular_momentum", ("frame", "axis"), np.float64, "kg m^2/s",
             "total angular momentum about the origin", chunks=(fc[0], dim))
    for name, dtype, units, long_name in (
            ("max_speed", np.float64, "m/s", "largest particle speed"),
            ("dt_min", np.float64, "s", "smallest substep since the previous frame"),
            ("dt_max", np.float64, "s", "largest substep since the previous frame"),
            ("substeps", np.int64, "1", "substeps since the previous frame"),
            ("cfl_wave", np.float64, "1", "max wave CFL number c dt / dx since the previous frame"),
            ("cfl_advective", np.float64, "1", "max advective CFL number |v| dt / dx since the previous frame")):
        _var(f, name, ("frame",), dtype, units, long_name, chunks=fc)
    oc = (min(64, fc[0]), max(n_obj, 1), dim)
    for name, units, long_name in (("com", "m", "object centre of mass"),
                                   ("com_velocity", "m/s", "object centre-of-mass velocity"),
                                   ("bbox_min", "m", "object bounding box lower corner"),
                                   ("bbox_max", "m", "object bounding box upper corner")):
        _var(f, name, ("frame", "object", "axis"), np.float64, units, long_name, chunks=oc)

    sc = (min(FRAME_CHUNK, s.snapshots),)
    _var(f, "snapshot_time", ("snapshot",), np.float64, "s", "simulation time of the particle snapshot", chunks=sc)
    _var(f, "snapshot_frame", ("snapshot",), np.int64, "1", "frame index of the particle snapshot", chunks=sc)
    for field in s.fields:
        _, units, long_name = PARTICLE_FIELDS[field]
        _var(f, field, ("snapshot", "particle", "axis"), s.particle_dtype, units, long_name, chunks=(1, pchunk, dim))
    f.resize_dimension("frame", s.frames)
    f.resize_dimension("snapshot", s.snapshots)


def _early_allocation():
    """Dataset creation properties that allocate every chunk when the dataset is created."""
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    return dcpl


# ---------------------------------------------------------------------- filling it
def fill(h5: h5py.File, sim: Any, *, scene: Mapping, record: Record, colors: Sequence | None,
         attrs: Mapping) -> None:
    """A new run file's object table, static particle data and global attributes."""
    n_obj = len(sim.object_names)
    if n_obj:
        colours = [color_hex(c) for c in (colors or [])] or [color_hex(getattr(o, "color", 0xFFFFFF))
                                                              for o in [*sim.objects, *sim.emitters]]
        for name, vals in (("object_name", sim.object_names), ("object_kind", sim.object_kinds),
                           ("object_color", colours)):
            h5[name][:] = np.array([str(x) for x in vals], dtype=object)
    write_static(h5, sim)
    domain = sim.domain
    for key, value in (("Conventions", "CF-1.8"), ("title", f"MPM run {scene.get('name', '')}".strip()),
                       ("complete", np.int8(0)), ("status", "running"), ("valid_frames", np.int64(0)),
                       ("valid_snapshots", np.int64(0)), ("dim", np.int32(domain.dim)), ("dx", float(domain.dx)),
                       ("domain_size", np.asarray(domain.size, dtype=np.float64)),
                       ("engine_version", _engine_version()),
                       ("scene", json.dumps(scene, sort_keys=True, default=_json_default)),
                       ("record", json.dumps(record.to_dict())),
                       ("created", _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")), *attrs.items()):
        set_attr(h5.attrs, key, value)


def write_static(h5: h5py.File, sim: Any) -> None:
    """Kind, object, mass and birth time of every pool particle (-1 / NaN for never-born ones)."""
    st = sim.static_particle_data()
    born = np.isfinite(st["birth"])
    h5["material"][:] = np.where(born, st["kind"], -1).astype(np.int8)
    h5[h5_name("object")][:] = np.where(born, st["object"], -1).astype(np.int32)
    h5["mass"][:] = np.where(born, st["mass"], np.nan)
    h5["birth_time"][:] = st["birth"]


def resize_dimension(h5: h5py.File, dim: str, size: int) -> None:
    """Resize an unlimited dimension and every variable along it, as h5netcdf's `resize_dimension` does
    (the dimension scale, then each dataset in its REFERENCE_LIST)."""
    scale = h5[dim]
    scale.resize((size,))
    for ref, axis in scale.attrs.get("REFERENCE_LIST", []):
        h5[ref].resize(size, axis=int(axis))


def _engine_version() -> str:
    try:
        from engine import ENGINE_VERSION
    except Exception:  # pragma: no cover - engine always importable in this project
        return "unknown"
    return ENGINE_VERSION
