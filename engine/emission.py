"""Emitters: particles taken from the solver's pre-allocated pool and placed at a nozzle.

`build_emit(solver)` compiles `emit(w, k, t, pos, direc, width, speed, travel, obj, kind, vol, mass)`, which
activates the next k particles of the pool, spread across the nozzle (a deterministic hash of the
particle index) and along the distance the jet travelled in the substep, with fresh material state.
"""

import taichi as ti

from .transfer import stencil_base_func


def build_emit(s):
    """The emit kernel of solver `s`."""
    st = s.st
    dim = st.dim
    x, v, C, F, J, pw = s.x, s.v, s.C, s.F, s.J, s.plastic_work
    mass, vol, obj, kind, birth, n_active, pid = s.mass, s.vol, s.obj, s.kind, s.birth, s.n_active, s.pid
    aux_fields = [getattr(s, a) for a in st.aux_states]
    aux_inits = [next(sp.aux_init for sp in st.specs if sp.aux == a) for a in st.aux_states]
    vec = ti.types.vector(dim, float)
    sel, next_box, S = s.sel, s.next_box, st.stencil
    stencil_base = stencil_base_func(s)
    serial = s.serial  # engine.runtime.serial_loops

    @ti.func
    def hash01(i, salt):
        h = ti.cast(i, ti.u32) * ti.u32(747796405) + ti.u32(salt) * ti.u32(2891336453) + ti.u32(12345)
        h = (h ^ (h >> 16)) * ti.u32(0x45D9F3B)
        h = (h ^ (h >> 16)) * ti.u32(0x45D9F3B)
        h = h ^ (h >> 16)
        return ti.cast(h & ti.u32(0xFFFFFF), float) / 16777216.0

    @ti.kernel
    def emit(w: ti.i32, k: ti.i32, t: float, pos: vec, direc: vec, width: float, speed: float, travel: float,
             o: ti.i32, kind_: ti.i32, p_vol: float, p_mass: float):
        n0 = n_active[w]
        # two directions across the nozzle (the second only in 3D)
        a = ti.Vector.zero(float, dim)
        b = ti.Vector.zero(float, dim)
        if ti.static(dim == 2):
            a = ti.Vector([-direc[1], direc[0]])
        else:
            helper = ti.select(ti.abs(direc[0]) < 0.9, ti.Vector([1.0, 0.0, 0.0]), ti.Vector([0.0, 1.0, 0.0]))
            a = direc.cross(helper).normalized()
            b = direc.cross(a)
        ti.loop_config(serialize=serial)
        for i in range(k):
            q = n0 + i  # the new particle's index in its world
            p = sel.start(w) + q
            off = ti.Vector.zero(float, dim)
            if ti.static(dim == 2):
                off = a * (hash01(q, 1) - 0.5) * width
            else:
                r = 0.5 * width * ti.sqrt(hash01(q, 1))
                phi = 6.283185307179586 * hash01(q, 2)
                off = r * (ti.cos(phi) * a + ti.sin(phi) * b)
            x[p] = pos + off + direc * (hash01(q, 3) * travel)
            base, fx = stencil_base(w, x[p])  # in the box of the coming substep (engine.substep)
            ti.atomic_min(next_box[w, 0], base)
            ti.atomic_max(next_box[w, 1], base + S)
            v[p] = direc * speed
            C[p] = ti.zero(C[p])
            mass[p] = p_mass
            vol[p] = p_vol
            obj[p] = o
            kind[p] = kind_
            birth[p] = t
            pid[p] = q  # a new particle's index: the next after every particle born before it
            if ti.static(st.has_F):
                F[p] = ti.Matrix.identity(float, dim)
            if ti.static(st.has_J):
                J[p] = 1.0
            for q in ti.static(range(len(aux_fields))):
                aux_fields[q][p] = aux_inits[q]
            if ti.static(st.plastic):
                pw[p] = 0.0
        n_active[w] = n0 + k

    return emit
