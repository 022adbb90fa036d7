"""Writing one run into `run.nc` (layout: experiments.run_file_layout), frame after frame, crash-safe.

    with RunWriter(path, sim, scene=spec.to_dict(), record=Record(("position",), every=2)) as w:
        for frame in sim.frames(duration, fps):
            w.append(frame, sim)
        w.finish("ok")
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import run_file_layout as layout
from .json_files import fsync_path
from .run_file_layout import FRAME_CHUNK, OBJECT_DIAGNOSTICS, PARTICLE_FIELDS, SCALAR_DIAGNOSTICS, Record

h5py = layout.h5py
FLUSH_FRAMES = 200  # diagnostics rows buffered before a write
FLUSH_SECONDS = 2.0  # ... or this much wall time
FSYNC_SECONDS = 10.0  # at most this long between fsyncs of the run file (power loss)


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
        self._pdtype = _particle_dtype(sim)
        self._planned = (max(int(frames), 1), max(int(snapshots if snapshots is not None else frames), 1))
        shape = layout.Shape(dim=self.dim, capacity=int(sim.capacity), objects=len(sim.object_names),
                             frames=self._planned[0], snapshots=self._planned[1], fields=self.record.fields,
                             precision="f64" if self._pdtype is np.float64 else "f32",
                             static_compressed=not sim.emitters)  # an emitter run rewrites them at snapshots
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists():
            self.path.unlink()
        # Laid out under a temporary name, filled, flushed and made durable, then renamed (kept open):
        # `run.nc` never exists half-created.
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            layout.create(tmp, shape)
            self.h5 = h5py.File(tmp, "r+")
            try:
                layout.fill(self.h5, sim, scene=scene or {}, record=self.record, colors=colors, attrs=attrs or {})
                self.h5.flush()
                os.fsync(self.h5.id.get_vfd_handle())
            except BaseException:
                self.h5.close()
                raise
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        os.replace(tmp, self.path)
        self._handles()

    @classmethod
    def resume(cls, path: str | os.PathLike, sim: Any, *, frames: int, snapshots: int) -> RunWriter:
        """Continue an unfinished run file after its first `frames` frames and `snapshots` snapshots (a
        checkpoint's); what the killed run wrote after them is overwritten."""
        self = cls.__new__(cls)
        self.path, self.sim, self.dim = Path(path), sim, int(sim.domain.dim)
        self.closed = False
        self._last_flush = self._last_fsync = time.monotonic()
        self.h5 = h = h5py.File(self.path, "r+")
        self.record = Record.coerce(json.loads(h.attrs["record"]))
        self._handles()
        self._pdtype = _particle_dtype(sim)
        self._planned = (h["time"].shape[0], h["snapshot_time"].shape[0])
        valid = [int(np.ravel(h.attrs.get(k, 0))[0]) for k in ("valid_frames", "valid_snapshots")]  # 1-element
        if valid[0] < frames or valid[1] < snapshots:
            self.h5.close()
            raise ValueError(f"{path}: holds fewer frames than the checkpoint")
        self.n_frames, self.n_snapshots = int(frames), int(snapshots)
        h.attrs["status"] = "running"
        self._mark()
        return self

    def _handles(self) -> None:
        """Dataset handles kept open (a lookup by name costs ~40 us) and the frame columns buffer."""
        names = list(layout.FRAME_VARIABLES)
        if len(self.sim.object_names):
            names += [v for v, _ in OBJECT_DIAGNOSTICS]
        self._ds = {v: self.h5[v] for v in names}
        self._cols = {v: np.empty((FLUSH_FRAMES, *ds.shape[1:]), ds.dtype) for v, ds in self._ds.items()}
        self._snap = {v: self.h5[v] for v in ("snapshot_time", "snapshot_frame", *self.record.fields)}
        # (buffer column, diagnostics name) of each per-frame variable taken from the engine's diagnostics
        self._from_diag = [(self._cols[var], key) for var, key in (*SCALAR_DIAGNOSTICS, ("momentum", "momentum"))]
        if "com" in self._cols:
            self._from_diag += [(self._cols[var], key) for var, key in OBJECT_DIAGNOSTICS]
        self._valid = {k: h5py.h5a.open(self.h5.id, k.encode()) for k in ("valid_frames", "valid_snapshots")}
        self._spaces: dict[str, Any] = {}  # each dataset's file dataspace, for `_write` (reset when one grows)
        self._n_buf = 0
        self._snap_rows: list[tuple[int, float, int]] = []  # (snapshot, time, frame) not yet written

    def _mark(self, fsync: bool = False) -> None:
        """Flush the data written so far, then record how much of it is valid (and flush that)."""
        h = self.h5
        self._write_snapshot_rows()
        h.flush()
        for name, n in (("valid_frames", self.n_frames), ("valid_snapshots", self.n_snapshots)):
            attr = self._valid[name]  # in place: same type and size (h5py's attrs.modify: ~55 us more a call)
            attr.write(np.full(attr.shape, n, np.int64))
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
        s, c = frame.stats, self._cols
        c["time"][i] = frame.time
        cols = getattr(frame, "columns", None)  # a frame of Simulation.frames: its block's diagnostics, by row
        if cols is not None:
            r = frame.row
            for col, key in self._from_diag:
                col[i] = cols[key][r]
            angular = cols["angular_momentum"][r]
        else:
            d = frame.diagnostics
            for col, key in self._from_diag:
                col[i] = d[key]
            angular = d["angular_momentum"]
        c["angular_momentum"][i] = np.asarray(angular).reshape(-1)[-1] if self.dim == 2 else angular
        n = int(s.substeps)
        c["substeps"][i] = n
        c["dt_min"][i] = s.dt_min if n and math.isfinite(s.dt_min) else np.nan
        c["dt_max"][i] = s.dt_max if n else np.nan
        c["cfl_wave"][i], c["cfl_advective"][i] = s.cfl_wave, s.cfl_advective
        self._n_buf = i + 1
        if snapshot is None:
            snapshot = frame.index % self.record.every == 0
        if snapshot and self.record.fields:
            self._snapshot(frame, sim)
        if self._n_buf >= FLUSH_FRAMES or time.monotonic() - self._last_flush > FLUSH_SECONDS:
            self._flush_frames()
            self._mark()

    def _grow(self, dim_index: int, needed: int) -> None:
        """More frames or snapshots than planned: extend (a metadata change, the one unsafe moment)."""
        size = max(needed, 2 * self._planned[dim_index])
        self._planned = (size, self._planned[1]) if dim_index == 0 else (self._planned[0], size)
        layout.resize_dimension(self.h5, ("frame", "snapshot")[dim_index], size)
        self._spaces.clear()

    def _write(self, name: str, ds: Any, start: int, rows: np.ndarray) -> None:
        """`rows` (C-contiguous, the dataset's dtype) into dataset `ds` from row `start` on, through h5py's
        low-level API: h5py's slicing costs about 50 us a write more (its selection and shape checks), some
        20 writes every FLUSH_FRAMES frames and two at every snapshot."""
        space = self._spaces.get(name)
        if space is None:
            space = self._spaces[name] = ds.id.get_space()
        space.select_hyperslab((start,) + (0,) * (rows.ndim - 1), rows.shape)
        ds.id.write(h5py.h5s.create_simple(rows.shape), space, rows)

    def _flush_frames(self) -> None:
        """Write the buffered diagnostics columns as one block along `frame`."""
        n, self._n_buf = self._n_buf, 0
        self._last_flush = time.monotonic()
        if not n:
            return
        i0 = self.n_frames
        if i0 + n > self._planned[0]:
            self._grow(0, i0 + n)
        for var, col in self._cols.items():
            self._write(var, self._ds[var], i0, col[:n])
        self.n_frames += n

    def _snapshot(self, frame: Any, sim: Any) -> None:
        j = self.n_snapshots
        if j + 1 > self._planned[1]:
            self._grow(1, j + 1)
        arrays = sim.particles(tuple(PARTICLE_FIELDS[k][0] for k in self.record.fields))
        ds = self._snap
        self._snap_rows.append((j, float(frame.time), int(frame.index)))
        for field in self.record.fields:
            self._write(field, ds[field], j, arrays[PARTICLE_FIELDS[field][0]].astype(self._pdtype)[None])
        if sim.emitters:
            layout.write_static(self.h5, sim)
        self.n_snapshots += 1

    def _write_snapshot_rows(self) -> None:
        """The times and frame numbers of the snapshots taken since the last mark, as one block (they are
        counted valid only by the mark that follows)."""
        rows, self._snap_rows = self._snap_rows, []
        if rows:
            j0 = rows[0][0]  # the first of consecutive snapshots
            for name, values in (("snapshot_time", [r[1] for r in rows]), ("snapshot_frame", [r[2] for r in rows])):
                ds = self._snap[name]
                self._write(name, ds, j0, np.array(values, dtype=ds.dtype))

    # ------------------------------------------------------------------ end
    def finish(self, status: str, *, complete: bool = True, attrs: Mapping | None = None) -> None:
        """Set the final status and `complete` (1 when the run ended, whatever its status), cut the
        dimensions of an ended run to what was written, and close."""
        if self.closed:
            return
        try:
            self._flush_frames()
            if self.sim.emitters:
                layout.write_static(self.h5, self.sim)
            self._mark()
            h = self.h5
            if complete:  # an unfinished file keeps its planned size for a resume; readers cut it
                layout.resize_dimension(h, "frame", self.n_frames)
                layout.resize_dimension(h, "snapshot", self.n_snapshots)
            for k, v in (("status", status), *(attrs or {}).items(), ("complete", np.int8(1 if complete else 0))):
                layout.set_attr(h.attrs, k, v)
            h.flush()
        finally:
            self.close()
        fsync_path(self.path)

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self.h5.close()

    def __enter__(self) -> RunWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if not self.closed:  # left without finish(): keep the file readable, complete stays 0
            self.finish("interrupted" if exc_type is KeyboardInterrupt else "failed", complete=False)


def _particle_dtype(sim: Any) -> type:
    return np.float32 if getattr(getattr(sim, "numerics", None), "precision", "f32") != "f64" else np.float64
