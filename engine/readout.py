"""What the host reads back from a solver: diagnostics rows as dicts, particle arrays."""

from collections.abc import Sequence

import numpy as np
import taichi as ti

from .diagnostics import DI
from .launch import fast
from .materials import AUX_STATES

PARTICLE_ARRAYS = ("x", "v", "F", "C", "J", *AUX_STATES)


SCALARS = ("kinetic", "gravitational", "elastic", "plastic", "mass", "max_speed", "min_J", "max_J", "total")
ARRAYS = ("momentum", "angular_momentum", "object_mass", "object_com", "object_velocity", "object_bbox_min",
          "object_bbox_max")


def diagnostics_columns(bufs: np.ndarray, dim: int, n_objects: int, n_compiled: int) -> dict[str, np.ndarray]:
    """The diagnostics of every row of `bufs` (rows of engine.diagnostics' layout for `n_compiled` object
    slots, of which the first `n_objects` are used) as columns, one array per name (rows first): what a
    block of frames is pulled as, read by row (`diagnostics_row`) or by column (the run file's writer)."""
    d = bufs[:, :len(DI)]
    per = bufs[:, len(DI):].reshape(len(bufs), n_compiled, 1 + 4 * dim)[:, :n_objects]
    om = per[:, :, 0]
    safe = np.where(om > 0, om, np.nan)[:, :, None]
    lo, hi = per[:, :, 1 + 2 * dim:1 + 3 * dim].copy(), per[:, :, 1 + 3 * dim:].copy()
    lo[om == 0] = np.nan
    hi[om == 0] = np.nan
    cols = {k: d[:, DI[k]].copy() for k in SCALARS[:-1]}
    cols["total"] = d[:, DI["kinetic"]] + d[:, DI["gravitational"]] + d[:, DI["elastic"]]
    cols.update(momentum=d[:, DI["px"]:DI["px"] + dim].copy(),
                angular_momentum=d[:, DI["lz"]].copy() if dim == 2 else d[:, DI["lx"]:DI["lz"] + 1].copy(),
                object_mass=om, object_com=per[:, :, 1:1 + dim] / safe,
                object_velocity=per[:, :, 1 + dim:1 + 2 * dim] / safe, object_bbox_min=lo, object_bbox_max=hi)
    return cols


def diagnostics_row(cols: dict[str, np.ndarray], k: int) -> dict:
    """Row k of `diagnostics_columns` as one frame's diagnostics dict: the scalars as Python floats, the
    rest as arrays (views into the columns)."""
    row = {name: float(cols[name][k]) for name in SCALARS}
    row.update((name, cols[name][k]) for name in ARRAYS)
    return row


class ParticleGather:
    """Per-field kernels that copy one world's active particles into a host array in particle order
    (row pid[p] <- slot p), compiled at a field's first read and launched through engine.launch: a snapshot
    of x and v of 6,400 particles costs ~0.05 ms instead of ~0.5 ms through Taichi's to_numpy, the pid
    array and NumPy's reordering."""

    def __init__(self, s):
        self.s = s
        self._kernels: dict[str, tuple] = {}

    def _kernel(self, name: str, f) -> tuple:
        if name not in self._kernels:
            s = self.s
            pid, sel, serial = s.pid, s.sel, s.serial
            shape = () if not hasattr(f, "n") else (f.n,) if f.ndim == 1 else (f.n, f.m)  # of one particle

            @ti.kernel
            def gather(w: ti.i32, n: ti.i32, out: ti.types.ndarray()):
                ti.loop_config(serialize=serial)
                for q in range(n):
                    p = sel.start(w) + q
                    i = pid[p]
                    if ti.static(len(shape) == 0):
                        out[i] = ti.cast(f[p], ti.f64)
                    elif ti.static(len(shape) == 1):
                        for d in ti.static(range(shape[0])):
                            out[i, d] = ti.cast(f[p][d], ti.f64)
                    else:
                        for d, e in ti.static(ti.ndrange(shape[0], shape[1])):
                            out[i, d, e] = ti.cast(f[p][d, e], ti.f64)

            self._kernels[name] = (fast(gather), np.zeros((s.stride, *shape), np.float64))
        return self._kernels[name]

    def static(self, w: int, n: int, capacity: int) -> np.ndarray:
        """The STATIC fields of world w's first `capacity` rows as columns (f64), in particle order: slot q's
        values in row pid[q] for the `n` active particles, in row q past them."""
        if "static" not in self._kernels:
            s = self.s
            pid, sel, serial = s.pid, s.sel, s.serial
            fields = [getattr(s, name) for name in STATIC]

            @ti.kernel
            def gather_static(w: ti.i32, n: ti.i32, capacity: ti.i32, out: ti.types.ndarray()):
                ti.loop_config(serialize=serial)
                for q in range(capacity):
                    p = sel.start(w) + q
                    i = q
                    if q < n:
                        i = pid[p]
                    for c in ti.static(range(len(fields))):
                        out[i, c] = ti.cast(fields[c][p], ti.f64)

            self._kernels["static"] = (fast(gather_static), np.zeros((s.stride, len(STATIC)), np.float64))
        gather, buf = self._kernels["static"]
        gather(w, n, capacity, buf)
        return buf[:capacity].copy()

    def read(self, name: str, f, w: int, n: int, capacity: int) -> np.ndarray:
        """Field f of world w over `capacity` rows in particle order, NaN past the `n` active particles."""
        gather, buf = self._kernel(name, f)
        gather(w, n, buf)
        a = buf[:capacity].copy()
        a[n:] = np.nan
        return a


def particle_arrays(s, w: int, names: Sequence[str], n: int, capacity: int) -> dict[str, np.ndarray]:
    """Arrays of world w of solver `s` over its `capacity` rows in particle order, NaN past the `n` active
    particles; names the structure does not hold (F in an all-water scene, ...) are left out."""
    out = {}
    for name in names:
        if name == "stress":
            s.particle_stress(w)
            f = s.stress_out
        elif name in PARTICLE_ARRAYS:
            f = getattr(s, name)
        else:
            raise KeyError(name)
        if f is None:
            continue
        out[name] = s.gather.read(name, f, w, n, capacity)
    return out


STATIC = ("kind", "obj", "mass", "vol", "birth")  # static_particle_data's columns, as the solver names them


def static_particle_data(s, w: int, n: int, capacity: int) -> dict[str, np.ndarray]:
    """World w's per-particle material kind, object id, mass (kg), volume and birth time (s; NaN if
    unborn), in particle order (the unborn particles past the `n` active ones as their slots hold them).
    One kernel for the five fields (`ParticleGather.static`): Taichi's to_numpy compiles a kernel of its
    own for every field it reads, 0.23 s of a point's compiling with an empty kernel cache."""
    col = dict(zip(STATIC, s.gather.static(w, n, capacity).T, strict=True))  # views of one array of its own
    col["birth"][n:] = np.nan
    col["mass"][n:] = np.nan
    return {"kind": col["kind"].astype(np.int32), "object": col["obj"].astype(np.int32), "mass": col["mass"],
            "volume": col["vol"], "birth": col["birth"]}
