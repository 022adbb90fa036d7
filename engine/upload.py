"""A simulation's initial state into its world of its solver's fields: particles, parameter rows, grid, walls,
gravity."""

import numpy as np

from .scatter import REORDER_MIN


def upload(sim) -> tuple[np.ndarray, int]:
    """Reset `sim.solver` and load `sim`'s objects, emitters' parameter rows and settings into it.

    Returns the host copy of the squared maxima (wave speed, particle speed, |grad v|) the first time step
    is chosen from, and the number of active particles."""
    s, dim, dom = sim.solver, sim.domain.dim, sim.domain
    fdt = np.float64 if sim.numerics.precision == "f64" else np.float32
    n0 = sim.n_initial
    xs = np.zeros((max(n0, 1), dim), fdt)
    vs = np.zeros_like(xs)
    ms = np.zeros(max(n0, 1), fdt)
    vols = np.zeros_like(ms)
    objs = np.zeros(max(n0, 1), np.int32)
    kinds = np.zeros_like(objs)
    js = np.ones_like(ms)
    i = 0
    params = np.zeros((s.sz.n_objects, s.obj_param.n), dtype=np.float64)
    for o_id, o in enumerate(sim.objects):
        sl = slice(i, i + o.n)
        xs[sl], vs[sl] = o.positions, o.velocities
        pv = sim.particle_volume(o)
        if o.J is not None:  # compressed start: reference volume = current share / J
            js[sl] = o.J
            pv = pv / o.J
        if o.F is not None:  # pre-deformed start: reference volume = current share / det F
            pv = pv / np.linalg.det(o.F)
        vols[sl], ms[sl] = pv, pv * o.material.density
        objs[sl], kinds[sl] = o_id, int(o.material.kind)
        row = o.material.row()  # each material's own columns; the rest of the table row unused
        params[o_id, :len(row)] = row
        i += o.n
    for k, e in enumerate(sim.emitters):
        row = e.material.row()
        params[len(sim.objects) + k, :len(row)] = row
    w = sim.world
    codes, mus = sim.walls.table(dim)
    ints = np.array([*sim.grid_shape, sim.n_objects, dom.padding, *codes], np.int32)
    reals = np.array([*mus, *sim.gravity, *([-dom.padding * dom.dx] * dim), *dom.size, dom.dx,
                      sim.numerics.flip_ratio], fdt)
    s.upload(w, params.astype(fdt), ints, reals, xs, vs, ms, vols, objs, kinds, js, n0)
    load_F(sim, fdt)
    s.scatter.reorder_min[None] = REORDER_MIN  # a cached solver starts from the default (a test may raise it)
    v2 = max([float(np.max(np.sum(o.velocities**2, axis=1))) for o in sim.objects]
             + [e.speed**2 for e in sim.emitters])
    c0 = max(m.material.p_wave_speed() for m in [*sim.objects, *sim.emitters])
    return np.array([c0**2, v2, 0.0]), n0


def load_F(sim, fdt) -> None:
    """Overwrite the identity F that `load` gives with the objects' initial deformation gradients."""
    s = sim.solver
    if s.F is None or all(o.F is None for o in sim.objects):
        return
    F = s.F.to_numpy()
    i = sim.world * s.stride
    for o in sim.objects:
        if o.F is not None:
            F[i:i + o.n] = o.F
        i += o.n
    s.F.from_numpy(F.astype(fdt))
