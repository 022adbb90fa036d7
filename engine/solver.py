"""Fields and compiled kernels of one MLS-MPM solver structure.

A `Structure` names everything that changes the compiled code (dimension, B-spline order, transfer,
material kinds present, viscosity, emitters). `get_solver` returns a cached `Solver` for a structure and
its sizes, so a second scene of the same structure and size (another E, another velocity) reuses the
fields and the compiled kernels and compiles nothing new. Parameter values live in fields.
"""



import math
from dataclasses import dataclass

import taichi as ti

from .materials import AUX_STATES, KINDS, N_PARAMS

# Layout of the scalar diagnostics vector.
DIAG = ("kinetic", "gravitational", "elastic", "plastic", "mass", "max_speed",
        "px", "py", "pz", "lx", "ly", "lz", "min_J", "max_J")
DI = {k: i for i, k in enumerate(DIAG)}
# Layout of the instability check vector.
CHECK = ("nan", "outside", "min_J", "max_J", "nan_particle", "outside_particle", "j_particle", "worst")
CI = {k: i for i, k in enumerate(CHECK)}
N_DIAG, N_CHECK = len(DIAG), len(CHECK)
# the check columns the frame pass reduces per block: counts summed, first particles and min J minimised
CHECK_PARTS = ("nan", "nan_particle", "j_particle", "outside", "outside_particle", "min_J", "max_J")
SLAB_WIDTH = 8  # grid nodes per slab of the colored (lock-free) scatter
DIAG_BLOCK = 256  # particles per partial sum of the diagnostics (fixed: sums independent of threads)
FRAME_BLOCK = 64  # frames whose results stay on the device between two pulls


def slab_budget(stencil: int) -> int:
    """Cells a particle may travel after binning before slabs of one colour could write the same node."""
    return (SLAB_WIDTH - stencil + 1) // 2


@dataclass(frozen=True)
class Structure:
    dim: int
    kernel: str  # quadratic | cubic
    transfer: str  # apic | pic | flip
    kinds: tuple[int, ...]  # sorted material kinds present
    viscous: bool
    emitters: bool
    scatter: str = "colored"  # colored: lock-free P2G over binned slabs (CPU); atomic: atomic adds (GPU)
    wall_images: bool = False  # sticky and slip walls as mirror images (Numerics.boundary "image")

    @property
    def stencil(self) -> int:
        return 3 if self.kernel == "quadratic" else 4

    @property
    def specs(self):
        """The registered KindSpec of each material kind present."""
        return tuple(KINDS[k] for k in self.kinds)

    @property
    def has_F(self) -> bool:
        return any(s.uses_F for s in self.specs)

    @property
    def has_J(self) -> bool:
        return any(s.uses_J for s in self.specs)

    @property
    def aux_states(self) -> tuple[str, ...]:
        """Per-particle hardening variables the kinds present declare (e.g. Jp, eps_p)."""
        return tuple(a for a in AUX_STATES if any(s.aux == a for s in self.specs))

    @property
    def has_Jp(self) -> bool:
        return "Jp" in self.aux_states

    @property
    def plastic(self) -> bool:
        return any(s.plastic for s in self.specs)

    @property
    def uses_svd(self) -> bool:
        return any(s.needs_svd for s in self.specs)


@dataclass(frozen=True)
class Sizes:
    capacity: int
    grid: tuple[int, ...]
    n_objects: int


_CACHE: dict = {}


def bucket(n: int, floor: int, step: int = 8) -> int:
    """n rounded up to the next of floor, floor * 2^(1/4), ... (each a multiple of `step`).

    Kernels are compiled for the bucketed sizes and loop over the real ones, so scenes whose sizes fall in
    one bucket share compiled kernels, in this process and through Taichi's on-disk cache."""
    v = floor
    while v < n:
        v = int(math.ceil(v * 2**0.25 / step) * step)
    return v


def bucketed(sz: Sizes) -> Sizes:
    return Sizes(capacity=bucket(sz.capacity, 1024), grid=tuple(bucket(g, 16) for g in sz.grid),
                 n_objects=bucket(sz.n_objects, 4, step=4))


def get_solver(structure: Structure, sizes: Sizes) -> "Solver":
    """The cached solver for this structure whose bucketed sizes hold `sizes`."""
    sizes = bucketed(sizes)
    key = (structure, sizes)
    if key not in _CACHE:
        _CACHE[key] = Solver(structure, sizes)
    return _CACHE[key]


class Solver:
    """Taichi fields of particles and grid, and the kernels that step them."""

    def __init__(self, st: Structure, sz: Sizes):
        self.st, self.sz = st, sz
        dim, cap = st.dim, sz.capacity
        self.x = ti.Vector.field(dim, float, cap)
        self.v = ti.Vector.field(dim, float, cap)
        self.C = ti.Matrix.field(dim, dim, float, cap)
        self.F = ti.Matrix.field(dim, dim, float, cap) if st.has_F else None
        self.J = ti.field(float, cap) if st.has_J else None
        for name in AUX_STATES:  # hardening variables (Jp, eps_p, ...): fields only for the kinds present
            setattr(self, name, ti.field(float, cap) if name in st.aux_states else None)
        self.plastic_work = ti.field(float, cap) if st.plastic else None
        self.mass = ti.field(float, cap)
        self.vol = ti.field(float, cap)
        self.obj = ti.field(ti.i32, cap)
        self.kind = ti.field(ti.i32, cap)
        self.birth = ti.field(float, cap)
        self.n_active = ti.field(ti.i32, ())
        self.obj_param = ti.Vector.field(N_PARAMS, float, sz.n_objects)
        self.grid_v = ti.Vector.field(dim, float, sz.grid)
        self.grid_m = ti.field(float, sz.grid)
        self.grid_v0 = ti.Vector.field(dim, float, sz.grid) if st.transfer == "flip" else None
        self.grid_n = ti.Vector.field(dim, ti.i32, ())  # real node counts (<= the compiled sz.grid)
        self.n_obj = ti.field(ti.i32, ())  # real number of objects (<= sz.n_objects)
        self.wall_type = ti.field(ti.i32, 2 * dim)
        self.wall_mu = ti.field(float, 2 * dim)
        self.gravity = ti.Vector.field(dim, float, ())
        # geometry: grid origin (m), dx, padding cells, domain upper corner
        self.origin = ti.Vector.field(dim, float, ())
        self.upper = ti.Vector.field(dim, float, ())
        self.dx = ti.field(float, ())
        self.pad = ti.field(ti.i32, ())
        self.flip_ratio = ti.field(float, ())
        # per-substep maxima for the time step: wave speed, particle speed, |grad v|
        self.max_c = ti.field(float, ())
        self.max_v = ti.field(float, ())
        self.max_gradv = ti.field(float, ())
        # per-frame diagnostics: partial sums in f64 (whatever the working precision) per block of particles
        n_blocks = (cap + DIAG_BLOCK - 1) // DIAG_BLOCK
        self.part = ti.field(ti.f64, (n_blocks, len(DIAG)))
        self.part_obj = ti.field(ti.f64, (n_blocks, sz.n_objects, 1 + 4 * dim))
        self.part_ck = ti.field(ti.f64, (n_blocks, len(CHECK_PARTS)))
        self.check = ti.field(float, len(CHECK))
        self.stress_out = ti.field(float, cap)
        # colored scatter: particles binned into slabs of SLAB_WIDTH nodes along one axis; slabs of one
        # parity never write the same grid node, so each slab is scattered by one thread without atomics
        self.n_slabs = 2 * ((max(self.sz.grid) // SLAB_WIDTH + 3) // 2)  # even: two colours of equal count
        self.order = ti.field(ti.i32, cap)
        self.slab_start = ti.field(ti.i32, self.n_slabs + 1)
        self.n_binned = ti.field(ti.i32, ())
        self.stepped = False  # set by the first substep (which compiles the kernel)
        self._build()

    # ------------------------------------------------------------------ kernels
    def _build(self) -> None:  # noqa: C901 - one place that assembles the kernels
        st = self.st
        dim, S = st.dim, st.stencil
        specs = st.specs  # registered material kinds present, each a statically compiled branch
        single = len(specs) == 1
        quadratic = st.kernel == "quadratic"
        apic, flip = st.transfer == "apic", st.transfer == "flip"
        D_inv_factor = 4.0 if quadratic else 3.0
        fns = [s.funcs(dim, st.viscous) for s in specs]  # each kind's Taichi functions
        updates, energies, wave_speeds2 = ([getattr(f, n) for f in fns] for n in ("update", "energy", "wave_speed2"))
        auxf = [getattr(self, s.aux) if s.aux else None for s in specs]  # each kind's hardening field
        has_aux = [s.aux is not None for s in specs]
        aux_fields = [getattr(self, a) for a in st.aux_states]
        aux_inits = [next(s.aux_init for s in specs if s.aux == a) for a in st.aux_states]
        x, v, C, F, J, pw = self.x, self.v, self.C, self.F, self.J, self.plastic_work
        cap = self.sz.capacity
        mass, vol, obj, kind, birth, n_active = self.mass, self.vol, self.obj, self.kind, self.birth, self.n_active
        prm_f, grid_v, grid_m, grid_v0 = self.obj_param, self.grid_v, self.grid_m, self.grid_v0
        wall_type, wall_mu, gravity = self.wall_type, self.wall_mu, self.gravity
        origin, upper, dxf, pad, flip_ratio = self.origin, self.upper, self.dx, self.pad, self.flip_ratio
        max_c, max_v, max_gradv = self.max_c, self.max_v, self.max_gradv
        colored = st.scatter == "colored"
        order, slab_start, n_binned, n_slabs = self.order, self.slab_start, self.n_binned, self.n_slabs
        grid_n = self.grid_n

        shift = 0.5 if quadratic else 1.0

        @ti.func
        def quadratic_weights(fx):
            return [0.5 * (1.5 - fx) ** 2, 0.75 - (fx - 1.0) ** 2, 0.5 * (fx - 0.5) ** 2]

        @ti.func
        def cubic_weights(fx):
            r1 = fx - 1.0
            r2 = 2.0 - fx
            return [(2.0 - fx) ** 3 / 6.0, 0.5 * r1**3 - r1**2 + 2.0 / 3.0,
                    0.5 * r2**3 - r2**2 + 2.0 / 3.0, (fx - 1.0) ** 3 / 6.0]

        weights = quadratic_weights if quadratic else cubic_weights
        images = st.wall_images  # sticky and slip walls as mirror images (Numerics.boundary "image")

        @ti.func
        def mirror_of(I_, d: ti.template()):
            """(side, mirror index along d) of a node beyond a sticky or slip wall on axis d, else (-1, I_[d]):
            the node 2 f - i, reflected about the face node f."""
            lo_node, hi_node = pad[None], grid_n[None][d] - 2 - pad[None]
            side, m = -1, I_[d]
            if I_[d] < lo_node and wall_type[2 * d] != 2:
                side, m = 2 * d, 2 * lo_node - I_[d]
            elif I_[d] > hi_node and wall_type[2 * d + 1] != 2:
                side, m = 2 * d + 1, 2 * hi_node - I_[d]
            return side, m

        @ti.func
        def image(vec, side, d: ti.template()):
            """The wall image of a vector: odd for sticky walls, normal component odd for slip walls."""
            out = -vec
            if wall_type[side] == 1:
                out = vec
                out[d] = -vec[d]
            return out

        @ti.func
        def wall_read(field: ti.template(), node):
            """field[node], or with image walls the image of its mirror node when node lies beyond a wall."""
            g = field[node]
            if ti.static(images):
                mn = node
                sides = ti.Vector([-1] * dim)
                for d in ti.static(range(dim)):  # corners: reflected about every wall they lie beyond
                    side, m = mirror_of(mn, d)
                    sides[d] = side
                    mn[d] = m
                g = field[mn]
                for d in ti.static(range(dim)):
                    if sides[d] >= 0:
                        g = image(g, sides[d], d)
            return g

        @ti.func
        def fold_node(I_, d: ti.template(), dt):
            """Image walls: add the image of a wall node's mass and momentum (with its gravity impulse mirrored
            too) to its mirror node, so that the nodes inside see the body and its mirror image."""
            side, m = mirror_of(I_, d)
            if side >= 0 and grid_m[I_] > 0:
                mn = I_
                mn[d] = m
                impulse = dt * grid_m[I_] * gravity[None]
                grid_v[mn] += image(grid_v[I_] + impulse, side, d) - impulse
                grid_m[mn] += grid_m[I_]

        @ti.func
        def stencil_of(p):
            Xp = (x[p] - origin[None]) / dxf[None]
            base = ti.cast(ti.floor(Xp - shift), ti.i32)
            base = ti.max(ti.min(base, grid_n[None] - S), 0)  # never index outside the grid
            fx = Xp - ti.cast(base, float)
            return base, fx, weights(fx)

        @ti.func
        def kind_of(p):
            """The particle's material kind (a constant when the scene has only one)."""
            k = 0
            if ti.static(not single):
                k = kind[p]
            return k

        @ti.func
        def state_of(p, i: ti.template()):
            """The stored (F, J, hardening) of particle p as kind i keeps them (placeholders where it keeps none)."""
            Fp = ti.Matrix.identity(float, dim)
            Jq = 1.0
            a = 0.0
            if ti.static(specs[i].uses_F):
                Fp = F[p]
            if ti.static(specs[i].uses_J):
                Jq = J[p]
            if ti.static(has_aux[i]):
                a = ti.static(auxf[i])[p]
            return Fp, Jq, a

        @ti.func
        def constitutive(p, dt):
            """Update the particle's deformation; return its Kirchhoff stress and squared wave speed."""
            tau = ti.Matrix.zero(float, dim, dim)
            c2 = 0.0
            prm = prm_f[obj[p]]
            k = kind_of(p)
            for i in ti.static(range(len(specs))):
                if ti.static(single) or k == ti.static(specs[i].id):
                    Fp, Jq, a = state_of(p, i)
                    if ti.static(specs[i].uses_F):  # the trial state: F <- (I + dt C) F, J <- (1 + dt tr C) J
                        Fp = (ti.Matrix.identity(float, dim) + dt * C[p]) @ Fp
                    if ti.static(specs[i].uses_J):
                        Jq = Jq * (1.0 + dt * C[p].trace())
                    t_, Fe, Je, a_new, dW = updates[i](Fp, Jq, a, C[p], prm, dt)
                    tau = t_
                    if ti.static(specs[i].uses_F):
                        F[p] = Fe
                    if ti.static(specs[i].uses_J):
                        J[p] = Je
                    if ti.static(has_aux[i]):
                        ti.static(auxf[i])[p] = a_new
                    if ti.static(specs[i].plastic):
                        pw[p] += vol[p] * dW
                    c2 = wave_speeds2[i](Fe, Je, a_new, prm)
            return tau, c2

        @ti.func
        def p2g_particle(p, dt, dx, D_inv, atomic: ti.template()):
            base, fx, w = stencil_of(p)
            tau, c2 = constitutive(p, dt)
            ti.atomic_max(max_c[None], c2)
            affine = (-dt * vol[p] * D_inv) * tau
            if ti.static(apic):
                affine += mass[p] * C[p]
            mv = mass[p] * v[p]
            for offset in ti.static(ti.grouped(ti.ndrange(*((S,) * dim)))):
                dpos = (offset - fx) * dx
                wt = 1.0
                for d in ti.static(range(dim)):
                    wt *= w[offset[d]][d]
                node = base + offset
                if ti.static(atomic):
                    grid_v[node] += wt * (mv + affine @ dpos)
                    grid_m[node] += wt * mass[p]
                else:
                    grid_v[node] = grid_v[node] + wt * (mv + affine @ dpos)
                    grid_m[node] = grid_m[node] + wt * mass[p]

        @ti.func
        def update_node(I_, dt):
            """Momentum to velocity, gravity, walls."""
            if grid_m[I_] > 0:
                gv = grid_v[I_] / grid_m[I_]
                if ti.static(flip):
                    grid_v0[I_] = gv
                gv += dt * gravity[None]
                for d in ti.static(range(dim)):
                    side = -1
                    # node pad is x = 0 and node pad + cells is x = size: the nodes on and beyond a face are
                    # wall nodes. Sticky stops them, slip removes their normal velocity, separate only the
                    # part into the wall (vn < 0), so a body bounces and lifts off but does not sink in
                    lo_node, hi_node = pad[None], grid_n[None][d] - 2 - pad[None]
                    if I_[d] <= lo_node:
                        side = 2 * d
                    elif I_[d] >= hi_node:
                        side = 2 * d + 1
                    if side >= 0:
                        sign = ti.select(side % 2 == 0, 1.0, -1.0)  # inward normal along axis d
                        vn = gv[d] * sign
                        t = wall_type[side]
                        if t == 0:
                            gv = ti.zero(gv)
                        elif t == 1 or vn < 0:
                            gvt = gv
                            gvt[d] = 0.0
                            mu = wall_mu[side]
                            if mu > 0 and vn < 0:
                                vt = gvt.norm()
                                gvt *= ti.max(0.0, 1.0 - mu * (-vn) / (vt + 1e-30))
                            gv = gvt
                grid_v[I_] = gv

        @ti.func
        def held_by_faces(xp, vp, dt):
            """The particle's velocity with the part that would carry it out through a box face removed: it
            stops at the face (or where it is, if already beyond), and nothing holds it from moving back in."""
            out = vp
            for d in ti.static(range(dim)):
                if vp[d] < 0:
                    out[d] = ti.max(vp[d], ti.min(0.0, -xp[d] / dt))
                elif vp[d] > 0:
                    out[d] = ti.min(vp[d], ti.max(0.0, (upper[None][d] - xp[d]) / dt))
            return out

        @ti.func
        def clear_node(I_):
            grid_v[I_] = ti.zero(grid_v[I_])
            grid_m[I_] = 0.0

        @ti.kernel
        def substep(dt: float) -> ti.types.vector(3, float):
            if ti.static(dim == 2):
                for i, j in ti.ndrange(grid_n[None][0], grid_n[None][1]):
                    clear_node(ti.Vector([i, j]))
            else:
                for i, j, k in ti.ndrange(grid_n[None][0], grid_n[None][1], grid_n[None][2]):
                    clear_node(ti.Vector([i, j, k]))
            dx = dxf[None]
            D_inv = D_inv_factor / (dx * dx)
            max_c[None] = 0.0
            if ti.static(colored):
                for color in ti.static(range(2)):
                    ti.loop_config(block_dim=1)
                    for k in range(n_slabs // 2):  # every other slab in parallel, each slab serially
                        s_ = 2 * k + color
                        for j in range(slab_start[s_], slab_start[s_ + 1]):
                            p2g_particle(order[j], dt, dx, D_inv, False)
            for p in range(n_binned[None], n_active[None]):  # not yet binned (or GPU): atomic adds
                p2g_particle(p, dt, dx, D_inv, True)
            if ti.static(images):  # fold the wall nodes onto their mirrors, one axis after the other
                for d in ti.static(range(dim)):
                    if ti.static(dim == 2):
                        for i, j in ti.ndrange(grid_n[None][0], grid_n[None][1]):
                            fold_node(ti.Vector([i, j]), d, dt)
                    else:
                        for i, j, k in ti.ndrange(grid_n[None][0], grid_n[None][1], grid_n[None][2]):
                            fold_node(ti.Vector([i, j, k]), d, dt)
            if ti.static(dim == 2):  # grid update and walls, over the real grid (no index arithmetic)
                for i, j in ti.ndrange(grid_n[None][0], grid_n[None][1]):
                    update_node(ti.Vector([i, j]), dt)
            else:
                for i, j, k in ti.ndrange(grid_n[None][0], grid_n[None][1], grid_n[None][2]):
                    update_node(ti.Vector([i, j, k]), dt)
            max_v[None] = 0.0
            max_gradv[None] = 0.0
            for p in range(n_active[None]):  # G2P and advection
                base, fx, w = stencil_of(p)
                new_v = ti.zero(v[p])
                dv = ti.zero(v[p])
                new_C = ti.zero(C[p])
                for offset in ti.static(ti.grouped(ti.ndrange(*((S,) * dim)))):
                    dpos = (offset - fx) * dx
                    wt = 1.0
                    for d in ti.static(range(dim)):
                        wt *= w[offset[d]][d]
                    g = wall_read(grid_v, base + offset)
                    new_v += wt * g
                    new_C += (D_inv * wt) * g.outer_product(dpos)
                    if ti.static(flip):
                        dv += wt * (g - wall_read(grid_v0, base + offset))
                new_v = held_by_faces(x[p], new_v, dt)
                x[p] += dt * new_v
                if ti.static(flip):
                    r = flip_ratio[None]
                    new_v = held_by_faces(x[p], r * (v[p] + dv) + (1.0 - r) * new_v, dt)
                v[p] = new_v
                C[p] = new_C
                ti.atomic_max(max_v[None], new_v.norm_sqr())
                ti.atomic_max(max_gradv[None], new_C.norm_sqr())
            return ti.Vector([max_c[None], max_v[None], max_gradv[None]])

        @ti.func
        def energy_density(p):
            e = 0.0
            prm = prm_f[obj[p]]
            k = kind_of(p)
            for i in ti.static(range(len(specs))):
                if ti.static(single) or k == ti.static(specs[i].id):
                    Fp, Jq, a = state_of(p, i)
                    e = energies[i](Fp, Jq, a, prm)
            return e

        volume_kinds = [s.id for s in specs if s.uses_J and not s.uses_F]  # volume ratio kept as J, not det F

        @ti.func
        def det_of(p):
            j = 1.0
            if ti.static(not st.has_F):
                j = J[p]
            elif ti.static(not st.has_J):
                j = F[p].determinant()
            else:
                j = F[p].determinant()
                for kk in ti.static(volume_kinds):
                    if kind[p] == kk:
                        j = J[p]
            return j

        n_obj, n_obj_f = self.sz.n_objects, self.n_obj
        affine_D = 0.25 if quadratic else 1.0 / 3.0

        n_out = N_DIAG + n_obj * (1 + 4 * dim)
        self.n_diag_out = n_out
        # per-frame results kept on the device and pulled once per block of frames: each row holds the
        # diagnostics (n_out), the check vector (N_CHECK) and the worst particle of the energy/CFL checks
        self.frame_width = n_out + N_CHECK + 1
        self.frame_buf = ti.field(ti.f64, (FRAME_BLOCK + 1, self.frame_width))  # last row: scratch
        frame_buf, worst_col = self.frame_buf, n_out + N_CHECK

        n_per = 1 + 4 * dim  # per object: mass, m x, m v, bbox min, bbox max
        part, part_obj, part_ck = self.part, self.part_obj, self.part_ck
        CHECK_COLUMN = tuple(CI[k] for k in CHECK_PARTS)
        CHECK_START = (0.0, 1e30, 1e30, 0.0, 1e30, 1e30, -1e30)  # identity of each part's reduction

        @ti.func
        def reduce_diagnostics(row, j_lo, j_hi):
            """All reductions of one frame into frame_buf[row]: the DIAG scalars, then per object its mass,
            m x, m v, bounding-box min and max, and the check vector (as check_particles), in one pass over
            the particles. Parallel over fixed blocks of DIAG_BLOCK particles, each reduced in order in f64
            into its own partial row, then the partials reduced in block order: the same sums, to the bit,
            whatever the thread count."""
            n = n_active[None]
            lo = origin[None] + (pad[None] - outside_margin) * dxf[None]
            hi = upper[None] + outside_margin * dxf[None]
            nb = (n + DIAG_BLOCK - 1) // DIAG_BLOCK
            dx = dxf[None]
            for b in range(nb):
                acc = ti.Vector.zero(ti.f64, N_DIAG)
                acc[DI["min_J"]] = 1e30
                acc[DI["max_J"]] = -1e30
                acc_o = ti.Matrix.zero(ti.f64, n_obj, n_per)  # per object of the compiled bucket
                ck = ti.Vector(CHECK_START, ti.f64)
                for o in ti.static(range(n_obj)):
                    for k in ti.static(range(dim)):
                        acc_o[o, 1 + 2 * dim + k] = 1e30
                        acc_o[o, 1 + 3 * dim + k] = -1e30
                for p in range(b * DIAG_BLOCK, ti.min(n, (b + 1) * DIAG_BLOCK)):
                    m = ti.cast(mass[p], ti.f64)
                    xp, vp = ti.cast(x[p], ti.f64), ti.cast(v[p], ti.f64)
                    ke = 0.5 * m * vp.norm_sqr()
                    if ti.static(apic):
                        ke += 0.5 * m * affine_D * dx * dx * ti.cast(C[p].norm_sqr(), ti.f64)
                    acc[DI["kinetic"]] += ke
                    acc[DI["gravitational"]] += -m * ti.cast(gravity[None], ti.f64).dot(xp)
                    acc[DI["elastic"]] += ti.cast(vol[p] * energy_density(p), ti.f64)
                    if ti.static(st.plastic):
                        acc[DI["plastic"]] += ti.cast(pw[p], ti.f64)
                    acc[DI["mass"]] += m
                    acc[DI["max_speed"]] = ti.max(acc[DI["max_speed"]], vp.norm())
                    for d in ti.static(range(dim)):
                        acc[DI["px"] + d] += m * vp[d]
                    # angular momentum about the origin, with the affine spin term where the transfer carries
                    # it (APIC); PIC and FLIP particles hold no affine velocity, their C is only the G2P gradient
                    Bs = ti.Matrix.zero(ti.f64, dim, dim)
                    if ti.static(apic):
                        Bs = affine_D * dx * dx * m * ti.cast(C[p], ti.f64)
                    if ti.static(dim == 2):
                        acc[DI["lz"]] += m * (xp[0] * vp[1] - xp[1] * vp[0]) + Bs[1, 0] - Bs[0, 1]
                    else:
                        Lp = m * xp.cross(vp)
                        acc[DI["lx"]] += Lp[0] + Bs[2, 1] - Bs[1, 2]
                        acc[DI["ly"]] += Lp[1] + Bs[0, 2] - Bs[2, 0]
                        acc[DI["lz"]] += Lp[2] + Bs[1, 0] - Bs[0, 1]
                    jw = det_of(p)  # in the working precision, for the checks; j in f64 for the sums
                    j = ti.cast(jw, ti.f64)
                    acc[DI["min_J"]] = ti.min(acc[DI["min_J"]], j)
                    acc[DI["max_J"]] = ti.max(acc[DI["max_J"]], j)
                    if (finite_particle(p) & finite(jw)) == 0:
                        ck[0] += 1.0
                        ck[1] = ti.min(ck[1], p)
                    else:
                        ck[5] = ti.min(ck[5], j)
                        ck[6] = ti.max(ck[6], j)
                        if jw < j_lo or jw > j_hi:
                            ck[2] = ti.min(ck[2], p)
                        out = 0
                        for d in ti.static(range(dim)):
                            if x[p][d] < lo[d] or x[p][d] > hi[d]:
                                out = 1
                        if out:
                            ck[3] += 1.0
                            ck[4] = ti.min(ck[4], p)
                    op = obj[p]
                    for o in ti.static(range(n_obj)):
                        if op == o:
                            acc_o[o, 0] += m
                            for d in ti.static(range(dim)):
                                acc_o[o, 1 + d] += m * xp[d]
                                acc_o[o, 1 + dim + d] += m * vp[d]
                                acc_o[o, 1 + 2 * dim + d] = ti.min(acc_o[o, 1 + 2 * dim + d], xp[d])
                                acc_o[o, 1 + 3 * dim + d] = ti.max(acc_o[o, 1 + 3 * dim + d], xp[d])
                for i in ti.static(range(N_DIAG)):
                    part[b, i] = acc[i]
                for i in ti.static(range(len(CHECK_PARTS))):
                    part_ck[b, i] = ck[i]
                for o in range(n_obj_f[None]):
                    for k in ti.static(range(n_per)):
                        part_obj[b, o, k] = acc_o[o, k]
            for i in range(N_DIAG):  # partials in block order
                tot = ti.cast(0.0, ti.f64)
                if i == DI["min_J"]:
                    tot = 1e30
                elif i == DI["max_J"]:
                    tot = -1e30
                for b in range(nb):
                    if i == DI["min_J"]:
                        tot = ti.min(tot, part[b, i])
                    elif i == DI["max_J"] or i == DI["max_speed"]:
                        tot = ti.max(tot, part[b, i])
                    else:
                        tot += part[b, i]
                frame_buf[row, i] = tot
            for o, k in ti.ndrange(n_obj_f[None], n_per):
                tot = ti.cast(0.0, ti.f64)
                if k >= 1 + 2 * dim:
                    tot = ti.select(k >= 1 + 3 * dim, -1e30, 1e30)
                for b in range(nb):
                    if k >= 1 + 3 * dim:
                        tot = ti.max(tot, part_obj[b, o, k])
                    elif k >= 1 + 2 * dim:
                        tot = ti.min(tot, part_obj[b, o, k])
                    else:
                        tot += part_obj[b, o, k]
                frame_buf[row, N_DIAG + o * n_per + k] = tot
            for i in ti.static(range(len(CHECK_PARTS))):
                tot = ti.cast(ti.static(CHECK_START[i]), ti.f64)
                for b in range(nb):
                    if ti.static(i in (0, 3)):
                        tot += part_ck[b, i]
                    elif ti.static(i == 6):
                        tot = ti.max(tot, part_ck[b, i])
                    else:
                        tot = ti.min(tot, part_ck[b, i])
                frame_buf[row, n_out + CHECK_COLUMN[i]] = tot
            if frame_buf[row, n_out + CI["j_particle"]] > 1e29:  # J range only reported with a J failure
                frame_buf[row, n_out + CI["min_J"]] = 1e30
                frame_buf[row, n_out + CI["max_J"]] = -1e30

        check = self.check
        outside_margin = 2.0

        f64 = ti.lang.impl.get_runtime().default_fp == ti.f64
        int_t = ti.i64 if f64 else ti.i32
        exp_mask = 0x7FF0000000000000 if f64 else 0x7F800000

        @ti.func
        def finite(a) -> ti.i32:
            """Exponent bits not all ones: robust to fast-math, which may fold NaN comparisons."""
            bits = ti.bit_cast(a, int_t)
            return ti.cast((bits & int_t(exp_mask)) != int_t(exp_mask), ti.i32)

        @ti.func
        def finite_particle(p) -> ti.i32:
            ok = 1
            for d in ti.static(range(dim)):
                ok &= finite(x[p][d]) & finite(v[p][d])
                for e in ti.static(range(dim)):
                    ok &= finite(C[p][d, e])
                    if ti.static(st.has_F):
                        ok &= finite(F[p][d, e])
            return ok

        @ti.func
        def check_particles(j_lo, j_hi):
            for i in range(N_CHECK - 1):
                check[i] = 0.0
            check[CI["min_J"]] = 1e30
            check[CI["max_J"]] = -1e30
            check[CI["nan_particle"]] = 1e30
            check[CI["outside_particle"]] = 1e30
            check[CI["j_particle"]] = 1e30
            lo = origin[None] + (pad[None] - outside_margin) * dxf[None]
            hi = upper[None] + outside_margin * dxf[None]
            for p in range(n_active[None]):
                j = det_of(p)
                ok = finite_particle(p) & finite(j)
                if ok == 0:
                    check[CI["nan"]] += 1.0
                    ti.atomic_min(check[CI["nan_particle"]], ti.cast(p, float))
                else:
                    if j < j_lo or j > j_hi:
                        ti.atomic_min(check[CI["j_particle"]], ti.cast(p, float))
                    out = 0
                    for d in ti.static(range(dim)):
                        if x[p][d] < lo[d] or x[p][d] > hi[d]:
                            out = 1
                    if out:
                        check[CI["outside"]] += 1.0
                        ti.atomic_min(check[CI["outside_particle"]], ti.cast(p, float))
            if check[CI["j_particle"]] < 1e29:  # the J range of the finite particles, for the message only
                for p in range(n_active[None]):
                    j = det_of(p)
                    if finite_particle(p) & finite(j):
                        check[CI["min_J"]] = ti.min(check[CI["min_J"]], j)
                        check[CI["max_J"]] = ti.max(check[CI["max_J"]], j)

        @ti.kernel
        def run_checks(j_lo: float, j_hi: float) -> ti.types.vector(N_CHECK, float):
            check_particles(j_lo, j_hi)
            return ti.Vector([check[i] for i in ti.static(range(N_CHECK))])

        @ti.func
        def find_worst(speed2):
            check[CI["worst"]] = 1e30
            for p in range(n_active[None]):
                if v[p].norm_sqr() >= speed2:
                    ti.atomic_min(check[CI["worst"]], ti.cast(p, float))

        @ti.kernel
        def worst_particle(speed2: float):
            """Lowest index of a particle at least this fast, into check[worst]."""
            find_worst(speed2)

        @ti.kernel
        def frame_end(row: ti.i32, j_lo: float, j_hi: float, speed2: float, e_base: ti.f64, e_near: ti.f64,
                      need_worst: ti.i32):
            """End of a frame in one launch, into frame_buf[row]: the checks, the diagnostics and, when the CFL
            check failed (`need_worst`) or the energy came near its limit (total - e_base > e_near), the
            lowest-index particle at least as fast as `speed2` (-1 otherwise)."""
            reduce_diagnostics(row, j_lo, j_hi)
            total = frame_buf[row, DI["kinetic"]] + frame_buf[row, DI["gravitational"]] + frame_buf[row, DI["elastic"]]
            frame_buf[row, worst_col] = -1.0
            if need_worst != 0 or total - e_base > e_near:
                find_worst(speed2)
                frame_buf[row, worst_col] = check[CI["worst"]]

        @ti.kernel
        def load(xs: ti.types.ndarray(), vs: ti.types.ndarray(), ms: ti.types.ndarray(),
                 vols: ti.types.ndarray(), objs: ti.types.ndarray(), kinds_: ti.types.ndarray(),
                 js: ti.types.ndarray(), n: ti.i32):
            for p in range(n):
                for d in ti.static(range(dim)):
                    x[p][d] = xs[p, d]
                    v[p][d] = vs[p, d]
                mass[p] = ms[p]
                vol[p] = vols[p]
                obj[p] = objs[p]
                kind[p] = kinds_[p]
                birth[p] = 0.0
                C[p] = ti.zero(C[p])
                if ti.static(st.has_F):
                    F[p] = ti.Matrix.identity(float, dim)
                if ti.static(st.has_J):
                    J[p] = js[p]
                for q in ti.static(range(len(aux_fields))):
                    aux_fields[q][p] = aux_inits[q]
                if ti.static(st.plastic):
                    pw[p] = 0.0
            n_active[None] = n
            n_binned[None] = 0

        stress_out = self.stress_out
        pool = [f for f in (x, v, C, F, J, *aux_fields, pw, mass, vol, obj, kind, birth, stress_out, order)
                if f is not None]
        grids = [f for f in (grid_v, grid_m, grid_v0) if f is not None]

        @ti.kernel
        def reset():
            """Every field back to zero, as in a fresh process: a cached solver carries nothing from the
            scene it ran before into the next one."""
            for f in ti.static(pool):
                for p in range(cap):
                    f[p] = ti.zero(f[p])
            for f in ti.static(grids):
                for I in ti.grouped(f):
                    f[I] = ti.zero(f[I])
            for f in ti.static((part, part_obj, part_ck)):
                for I in ti.grouped(f):
                    f[I] = 0.0
            for i in range(N_CHECK):
                check[i] = 0.0
            for i in range(n_slabs + 1):
                slab_start[i] = 0
            max_c[None] = 0.0
            max_v[None] = 0.0
            max_gradv[None] = 0.0
            n_active[None] = 0
            n_binned[None] = 0

        @ti.kernel
        def particle_stress():
            """Von Mises equivalent of the Cauchy stress (Pa) of each particle, into stress_out."""
            for p in range(n_active[None]):
                tau = ti.Matrix.zero(float, dim, dim)
                prm = prm_f[obj[p]]
                k = kind_of(p)
                for i in ti.static(range(len(specs))):
                    if ti.static(single) or k == ti.static(specs[i].id):
                        Fp, Jq, a = state_of(p, i)  # already on the yield surface: dt = 0 changes nothing
                        t_, Fe, Je, a_new, dW = updates[i](Fp, Jq, a, C[p], prm, 0.0)
                        tau = t_
                sigma = tau / ti.max(det_of(p), 1e-6)
                dev = sigma - sigma.trace() / dim * ti.Matrix.identity(float, dim)
                stress_out[p] = ti.sqrt(1.5 * (dev * dev).sum())

        self.particle_stress = particle_stress
        self.substep, self.run_checks = substep, run_checks
        self.worst_particle, self.load, self.reset, self.frame_end = worst_particle, load, reset, frame_end

        if st.emitters:
            vec = ti.types.vector(dim, float)

            @ti.func
            def hash01(i, salt):
                h = ti.cast(i, ti.u32) * ti.u32(747796405) + ti.u32(salt) * ti.u32(2891336453) + ti.u32(12345)
                h = (h ^ (h >> 16)) * ti.u32(0x45D9F3B)
                h = (h ^ (h >> 16)) * ti.u32(0x45D9F3B)
                h = h ^ (h >> 16)
                return ti.cast(h & ti.u32(0xFFFFFF), float) / 16777216.0

            @ti.kernel
            def emit(k: ti.i32, t: float, pos: vec, direc: vec, width: float, speed: float, travel: float,
                     o: ti.i32, kind_: ti.i32, p_vol: float, p_mass: float):
                n0 = n_active[None]
                # two directions across the nozzle (the second only in 3D)
                a = ti.Vector.zero(float, dim)
                b = ti.Vector.zero(float, dim)
                if ti.static(dim == 2):
                    a = ti.Vector([-direc[1], direc[0]])
                else:
                    helper = ti.select(ti.abs(direc[0]) < 0.9, ti.Vector([1.0, 0.0, 0.0]), ti.Vector([0.0, 1.0, 0.0]))
                    a = direc.cross(helper).normalized()
                    b = direc.cross(a)
                for i in range(k):
                    p = n0 + i
                    off = ti.Vector.zero(float, dim)
                    if ti.static(dim == 2):
                        off = a * (hash01(p, 1) - 0.5) * width
                    else:
                        r = 0.5 * width * ti.sqrt(hash01(p, 1))
                        phi = 6.283185307179586 * hash01(p, 2)
                        off = r * (ti.cos(phi) * a + ti.sin(phi) * b)
                    x[p] = pos + off + direc * (hash01(p, 3) * travel)
                    v[p] = direc * speed
                    C[p] = ti.zero(C[p])
                    mass[p] = p_mass
                    vol[p] = p_vol
                    obj[p] = o
                    kind[p] = kind_
                    birth[p] = t
                    if ti.static(st.has_F):
                        F[p] = ti.Matrix.identity(float, dim)
                    if ti.static(st.has_J):
                        J[p] = 1.0
                    for q in ti.static(range(len(aux_fields))):
                        aux_fields[q][p] = aux_inits[q]
                    if ti.static(st.plastic):
                        pw[p] = 0.0
                n_active[None] = n0 + k

            self.emit = emit
