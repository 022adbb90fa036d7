"""Fields and compiled kernels of one MLS-MPM solver structure.

`get_solver` returns a cached `Solver` for a `Structure` (engine.structure) and its bucketed sizes, so a
second scene of the same structure and size (another E, another velocity) reuses the fields and the
compiled kernels and compiles nothing new. Parameter values live in fields (one row per object).

The kernels are assembled from small builders, each with one job:
- engine.material_dispatch: the registered materials present (stress, energy, volume ratio);
- engine.transfer: B-spline weights, stencil, P2G, grid update with walls, G2P;
- engine.scatter: the CPU scatter schedule (slabs binned on the device, the coloured P2G loop);
- engine.substep: the substep kernel itself;
- engine.diagnostics: the per-frame checks and diagnostics;
- engine.emission: emitters.
"""

import taichi as ti

from . import runtime
from .device_clock import one_substep_clock
from .diagnostics import CHECK, CI, DI, DIAG, FRAME_BLOCK, N_CHECK, N_DIAG, FramePass
from .emission import build_emit
from .launch import fast
from .material_dispatch import build_material_funcs
from .materials import AUX_STATES, N_PARAMS
from .readout import ParticleGather
from .scatter import Scatter
from .slabs import slab_budget, slab_width
from .structure import Sizes, Structure, bucket, bucketed
from .substep import build_substep
from .transfer import build_transfer
from .worlds import Worlds, world_stride

__all__ = ["CHECK", "CI", "DI", "DIAG", "FRAME_BLOCK", "N_CHECK", "N_DIAG", "Sizes", "Solver",
           "Structure", "bucket", "bucketed", "get_solver", "slab_budget", "slab_width"]

_CACHE: dict = {}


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
        dim, W = st.dim, sz.worlds
        self.worlds = W
        self.serial = runtime.serial_loops()  # every loop on the calling thread (CPU, one thread)
        self.stride = world_stride(sz.capacity, W)  # pool slots per world (engine.worlds)
        cap = W * self.stride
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
        self.pid = ti.field(ti.i32, cap)  # the particle (of its world) in each pool slot (binning moves them)
        # one row per world from here on
        self.n_active = ti.field(ti.i32, W)
        self.obj_param = ti.Vector.field(N_PARAMS, float, (W, sz.n_objects))
        # P2G's momentum and mass, zero outside a substep (its grid update takes them and clears them)
        self.grid_p = ti.Vector.field(dim, float, (W, *sz.grid))
        self.grid_m = ti.field(float, (W, *sz.grid))
        self.grid_v = ti.Vector.field(dim, float, (W, *sz.grid))  # node velocity, for G2P
        self.grid_v0 = ti.Vector.field(dim, float, (W, *sz.grid)) if st.transfer == "flip" else None
        self.grid_n = ti.Vector.field(dim, ti.i32, W)  # real node counts (<= the compiled sz.grid)
        self.box = ti.Vector.field(dim, ti.i32, (W, 2))  # the nodes a substep touches: box[w,0] <= node < box[w,1]
        self.next_box = ti.Vector.field(dim, ti.i32, (W, 2))  # the stencils of the positions G2P left
        self.n_obj = ti.field(ti.i32, W)  # real number of objects (<= sz.n_objects)
        self.wall_type = ti.field(ti.i32, (W, 2 * dim))
        self.wall_mu = ti.field(float, (W, 2 * dim))
        self.gravity = ti.Vector.field(dim, float, W)
        # geometry: grid origin (m), dx, padding cells, domain upper corner
        self.origin = ti.Vector.field(dim, float, W)
        self.upper = ti.Vector.field(dim, float, W)
        self.dx = ti.field(float, W)
        self.pad = ti.field(ti.i32, W)
        self.flip_ratio = ti.field(float, W)
        self.d_inv = ti.field(float, W)  # each world's APIC D^-1 factor, 4 / dx^2 (quadratic) or 3 / dx^2
        # per-substep maxima for the time step: wave speed, particle speed, |grad v|
        self.max_c = ti.field(float, W)
        self.max_v = ti.field(float, W)
        self.max_gradv = ti.field(float, W)
        self.stress_out = ti.field(float, cap)
        # each substep's affine momentum from the stress pass, for P2G (scratch; Structure.stress_pass)
        self.affine = ti.Matrix.field(dim, dim, float, cap) if st.stress_pass else None
        self.sel = Worlds(self)  # which worlds a launch works on (engine.worlds)
        self.frame = FramePass(self)  # per-frame diagnostics and checks (engine.diagnostics)
        self.frame_buf, self.check = self.frame.frame_buf, self.frame.check
        self.n_diag_out, self.frame_width = self.frame.n_diag_out, self.frame.frame_width
        self.gather = ParticleGather(self)  # particle arrays in particle order for the host (engine.readout)
        self.scatter = Scatter(self)  # the binning of the lock-free scatter (engine.scatter)
        self.order, self.slab_start, self.n_binned = self.scatter.order, self.scatter.slab_start, self.scatter.n_binned
        self.n_slabs = self.scatter.n_slabs
        self.stepped = False  # set by the first substep (which compiles the kernel)
        self._one_clock = one_substep_clock()
        # every per-particle field of the stepping state (what binning moves between pool slots)
        self.particle_state = [f for f in (self.x, self.v, self.C, self.F, self.J,
                                           *(getattr(self, a) for a in st.aux_states), self.plastic_work,
                                           self.mass, self.vol, self.obj, self.kind, self.birth, self.pid)
                               if f is not None]
        self._build()

    def _build(self) -> None:
        st = self.st
        mat = build_material_funcs(self)
        tr = build_transfer(self, mat.constitutive)
        colored = st.scatter == "colored"
        p2g_colored = self.scatter.build(tr.stencil_base, tr.p2g_particle, self.particle_state) if colored else None
        substep, find_box, many = build_substep(self, tr, p2g_colored)
        self.find_box = fast(find_box)  # engine.launch: ~2 us a launch, not ~35
        self.many = fast(many) if many is not None else None  # several substeps a launch (engine.device_clock)
        self.substep = fast(substep) if substep is not None else self._one_substep
        self.rebin = fast(self.scatter.rebin) if colored else None
        self.frame.build(mat)
        self.frame_end, self.run_checks = fast(self.frame.frame_end), fast(self.frame.run_checks)
        self.worst_particle = fast(self.frame.worst_particle)
        self._build_state_kernels(mat)
        if st.emitters:
            self.emit = build_emit(self)

    def _one_substep(self, io) -> None:
        """One substep of io's dt with `many` (a solver on the owned schedule compiles no `substep`)."""
        self.many(io, self._one_clock)

    def _build_state_kernels(self, mat) -> None:
        """upload (a world's fields to zero, its settings, a scene's particles into it: one kernel) and
        particle_stress."""
        st, stride = self.st, self.stride
        dim = st.dim
        x, v, C, F, J, pw = self.x, self.v, self.C, self.F, self.J, self.plastic_work
        mass, vol, obj, kind, birth, n_active = self.mass, self.vol, self.obj, self.kind, self.birth, self.n_active
        pid = self.pid
        serial = self.serial  # engine.runtime.serial_loops
        aux_fields = [getattr(self, a) for a in st.aux_states]
        aux_inits = [next(sp.aux_init for sp in st.specs if sp.aux == a) for a in st.aux_states]
        n_binned, slab_start, n_slabs, check = self.n_binned, self.slab_start, self.n_slabs, self.check
        max_c, max_v, max_gradv, stress_out = self.max_c, self.max_v, self.max_gradv, self.stress_out
        fp, sel = self.frame, self.sel
        grid_n, n_obj, wall_type, wall_mu, gravity = self.grid_n, self.n_obj, self.wall_type, self.wall_mu, self.gravity
        origin, upper, dxf, pad, flip_ratio, obj_param = (self.origin, self.upper, self.dx, self.pad,
                                                          self.flip_ratio, self.obj_param)
        n_params = obj_param.n

        @ti.func
        def load(w, xs: ti.template(), vs: ti.template(), ms: ti.template(), vols: ti.template(),
                 objs: ti.template(), kinds_: ti.template(), js: ti.template(), n):
            """The first n particles of world w from the host's arrays, each at rest in its reference state."""
            ti.loop_config(serialize=serial)
            for i in range(n):
                p = sel.start(w) + i
                for d in ti.static(range(dim)):
                    x[p][d] = xs[i, d]
                    v[p][d] = vs[i, d]
                mass[p] = ms[i]
                vol[p] = vols[i]
                obj[p] = objs[i]
                kind[p] = kinds_[i]
                birth[p] = 0.0
                pid[p] = i
                C[p] = ti.zero(C[p])
                if ti.static(st.has_F):
                    F[p] = ti.Matrix.identity(float, dim)
                if ti.static(st.has_J):
                    J[p] = js[i]
                for q in ti.static(range(len(aux_fields))):
                    aux_fields[q][p] = aux_inits[q]
                if ti.static(st.plastic):
                    pw[p] = 0.0
            n_active[w] = n
            n_binned[w] = 0

        @ti.func
        def configure(w, params: ti.template(), ints: ti.template(), reals: ti.template()):
            """World w's settings: parameter rows; ints = grid_n (dim), n_obj, pad, wall types (2 dim);
            reals = wall friction (2 dim), gravity, origin, upper (dim each), dx, flip ratio."""
            ti.loop_config(serialize=serial)
            for o, k in ti.ndrange(params.shape[0], n_params):
                obj_param[w, o][k] = params[o, k]
            ti.loop_config(serialize=True)
            for _ in range(1):
                for d in ti.static(range(dim)):
                    grid_n[w][d] = ints[d]
                    gravity[w][d] = reals[2 * dim + d]
                    origin[w][d] = reals[3 * dim + d]
                    upper[w][d] = reals[4 * dim + d]
                n_obj[w] = ints[dim]
                pad[w] = ints[dim + 1]
                for k in ti.static(range(2 * dim)):
                    wall_type[w, k] = ints[dim + 2 + k]
                    wall_mu[w, k] = reals[k]
                dxf[w] = reals[5 * dim]
                flip_ratio[w] = reals[5 * dim + 1]

        pool = [f for f in (*self.particle_state, stress_out, self.affine, self.order, self.scatter.key)
                if f is not None]
        grids = [f for f in (self.grid_p, self.grid_m, self.grid_v, self.grid_v0) if f is not None]
        per_world_blocks = fp.blocks_per_world

        @ti.func
        def reset(w):
            """World w's fields back to zero, as in a fresh process: a cached solver carries nothing from the
            scene it ran before into the next one."""
            # one loop per kind of field, not per field: each loop is a task of its own to compile (some 25
            # loops were 0.26 s of an empty-cache start)
            ti.loop_config(serialize=serial)
            for i in range(stride):
                p = sel.start(w) + i
                for f in ti.static(pool):
                    f[p] = ti.zero(f[p])
            ti.loop_config(serialize=serial)
            for I in ti.grouped(ti.ndrange(*self.sz.grid)):
                for f in ti.static(grids):
                    f[w, I] = ti.zero(f[w, I])
            ti.loop_config(serialize=serial)
            for b in range(per_world_blocks):
                for f in ti.static((fp.part, fp.part_obj, fp.part_ck)):
                    for I in ti.grouped(ti.ndrange(*f.shape[1:])):
                        f[w * per_world_blocks + b, I] = 0.0
            ti.loop_config(serialize=True)
            for _ in range(1):
                for i in range(N_CHECK):
                    check[w, i] = 0.0
                for i in range(n_slabs + 1):
                    slab_start[w, i] = 0
            max_c[w] = 0.0
            max_v[w] = 0.0
            max_gradv[w] = 0.0
            n_active[w] = 0
            n_binned[w] = 0

        @ti.kernel
        def particle_stress(w: ti.i32):
            """Von Mises equivalent of the Cauchy stress (Pa) of each particle of world w, into stress_out."""
            ti.loop_config(serialize=serial)
            for i in range(n_active[w]):
                p = sel.start(w) + i
                stress_out[p] = mat.von_mises(p)

        @ti.kernel
        def upload(w: ti.i32, params: ti.types.ndarray(), ints: ti.types.ndarray(), reals: ti.types.ndarray(),
                   xs: ti.types.ndarray(), vs: ti.types.ndarray(), ms: ti.types.ndarray(),
                   vols: ti.types.ndarray(), objs: ti.types.ndarray(), kinds_: ti.types.ndarray(),
                   js: ti.types.ndarray(), n: ti.i32):
            """World w reset, configured and loaded (engine.upload): one kernel, where three cost two more of
            Taichi's fixed compile cost (about 0.06 s a kernel) with an empty kernel cache."""
            reset(w)
            configure(w, params, ints, reals)
            load(w, xs, vs, ms, vols, objs, kinds_, js, n)

        self.upload, self.particle_stress = upload, particle_stress
