"""The run file `run.nc` (HDF5 through h5netcdf, xarray/CF conventions) and small atomic-file helpers: the
public names, gathered from the modules that hold them.

| module | job |
|---|---|
| `run_file_layout.py` | variables, units, `Record`, creating an empty run file (a cached template per shape) |
| `run_file_writer.py` | `RunWriter`: one run, frame after frame, crash-safe |
| `run_file_reader.py` | `open_run_file` (lazy xarray), `load_run_file` (into memory, fast) |
| `json_files.py` | JSON with NumPy values, atomic text/JSON writes |

    with RunWriter(path, sim, scene=spec.to_dict(), record=Record(("position",), every=2)) as w:
        for frame in sim.frames(duration, fps):
            w.append(frame, sim)
        w.finish("ok")
    ds = open_run_file(path)
"""

from __future__ import annotations

from .json_files import current_umask, fsync_path, read_json, to_json, write_json_atomic, write_text_atomic
from .run_file_layout import LAYOUT_VERSION, PARTICLE_FIELDS, RUN_FILE, Record, color_hex
from .run_file_reader import load_run_file, open_run_file
from .run_file_writer import FLUSH_FRAMES, FLUSH_SECONDS, FSYNC_SECONDS, RunWriter

__all__ = ["FLUSH_FRAMES", "FLUSH_SECONDS", "FSYNC_SECONDS", "LAYOUT_VERSION", "PARTICLE_FIELDS", "RUN_FILE", "Record",
           "RunWriter", "color_hex", "current_umask", "fsync_path", "load_run_file", "open_run_file", "read_json",
           "to_json", "write_json_atomic", "write_text_atomic"]
