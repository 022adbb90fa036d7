"""The per-frame pass over the particles: diagnostics and instability checks.

`FramePass(solver)` holds the partial sums and the device-side frame buffer; `build(mat)` compiles
`frame_end` (checks, diagnostics and the worst particle of one frame, into one row of `frame_buf`, pulled
once per block of frames), `run_checks` (the checks alone, every few substeps) and `worst_particle`.
Sums are in f64 over fixed blocks of pool slots, reduced in block order: bit-identical whatever the
thread count. Particles are named by their own index (`pid`), not by the slot the binning moved them to.
"""

import numpy as np
import taichi as ti

from .launch import fast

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
# the diagnostics the frame pass takes from the per-object sums (mass, momentum) and the checks (J range)
FROM_PARTS = tuple(DI[k] for k in ("mass", "px", "py", "pz", "min_J", "max_J"))
DIAG_BLOCK = 256  # particles per partial sum of the diagnostics (fixed: sums independent of threads)
FRAME_BLOCK = 64  # frames whose results stay on the device between two pulls


class FramePass:
    """Fields of the per-frame reductions of one solver and the kernels that fill them."""

    def __init__(self, s):
        self.s = s
        dim, n_obj, W = s.st.dim, s.sz.n_objects, s.worlds
        self.blocks_per_world = (s.stride + DIAG_BLOCK - 1) // DIAG_BLOCK  # world w: rows w * this onwards
        n_blocks = W * self.blocks_per_world
        self.part = ti.field(ti.f64, (n_blocks, N_DIAG))
        self.part_obj = ti.field(ti.f64, (n_blocks, n_obj, 1 + 4 * dim))
        self.part_ck = ti.field(ti.f64, (n_blocks, len(CHECK_PARTS)))
        self.check = ti.field(float, (W, N_CHECK))
        self.n_diag_out = N_DIAG + n_obj * (1 + 4 * dim)
        # per-frame results kept on the device and pulled once per block of frames: each row holds the
        # diagnostics (n_diag_out), the check vector (N_CHECK) and the worst particle of the energy/CFL checks
        self.frame_width = self.n_diag_out + N_CHECK + 1
        self.frame_buf = ti.field(ti.f64, (W, FRAME_BLOCK + 1, self.frame_width))  # last row: scratch
        self._host = np.zeros(self.frame_buf.shape, np.float64)  # where `rows` pulls frame_buf to

    def build(self, mat) -> None:  # noqa: C901 - the reductions of one frame
        """Compile frame_end, run_checks and worst_particle; `mat` holds the material functions."""
        s = self.s
        st = s.st
        dim = st.dim
        apic, quadratic = st.transfer == "apic", st.kernel == "quadratic"
        x, v, C, pw, mass, vol, obj, pid = s.x, s.v, s.C, s.plastic_work, s.mass, s.vol, s.obj, s.pid
        F = s.F
        gravity, origin, upper, dxf, pad, n_active, sel = s.gravity, s.origin, s.upper, s.dx, s.pad, s.n_active, s.sel
        bpw = self.blocks_per_world
        serial = s.serial  # engine.runtime.serial_loops
        energy_density, det_of = mat.energy_density, mat.det_of
        frame_buf = self.frame_buf
        n_out = self.n_diag_out
        worst_col = n_out + N_CHECK
        n_obj, n_obj_f = s.sz.n_objects, s.n_obj
        affine_D = 0.25 if quadratic else 1.0 / 3.0

        n_per = 1 + 4 * dim  # per object: mass, m x, m v, bbox min, bbox max
        part, part_obj, part_ck = self.part, self.part_obj, self.part_ck
        CHECK_COLUMN = tuple(CI[k] for k in CHECK_PARTS)
        CHECK_START = (0.0, 1e30, 1e30, 0.0, 1e30, 1e30, -1e30)  # identity of each part's reduction
        SUM, MIN, MAX = 0, 1, 2  # how a column's partials combine (start_of: the identity of each)
        CHECK_OP = tuple(SUM if v == 0 else MIN if v > 0 else MAX for v in CHECK_START)
        N_PARTS = len(CHECK_PARTS)

        @ti.func
        def lower_of(acc, a):
            """min(acc, a) for an accumulator that is never NaN: a NaN `a` leaves it (as ti.min does), in one
            instruction instead of ti.min's three (its NaN handling of both operands)."""
            return ti.select(a < acc, a, acc)

        @ti.func
        def start_of(op):
            return ti.cast(ti.select(op == MIN, 1e30, ti.select(op == MAX, -1e30, 0.0)), ti.f64)

        @ti.func
        def combine(tot, a, op):
            return ti.select(op == SUM, tot + a, ti.select(op == MIN, ti.min(tot, a), ti.max(tot, a)))

        @ti.func
        def upper_of(acc, a):
            return ti.select(a > acc, a, acc)

        @ti.func
        def reduce_diagnostics(row, io: ti.template()):
            """All reductions of one frame of each selected world into frame_buf[w, row] (io: one row per
            world, [selected, j_lo, j_hi, ...]): the DIAG scalars, then per object its mass,
            m x, m v, bounding-box min and max, and the check vector (as check_particles), in one pass over
            the particles. Parallel over fixed blocks of DIAG_BLOCK particles, each reduced in order in f64
            into its own partial row, then the partials reduced in block order: the same sums, to the bit,
            whatever the thread count."""
            nbm = sel.blocks(DIAG_BLOCK)
            ti.loop_config(block_dim=1, serialize=serial)  # a task per block (engine.runtime.CPU_LOOPS)
            for i in range(sel.span(nbm)):
                w, b = sel.item(i, nbm)
                n = n_active[w]
                if b * DIAG_BLOCK >= n:
                    continue
                j_lo, j_hi = ti.cast(io[w, 1], float), ti.cast(io[w, 2], float)
                lo = origin[w] + (pad[w] - outside_margin) * dxf[w]
                hi = upper[w] + outside_margin * dxf[w]
                dx = dxf[w]
                p0 = sel.start(w)
                gb = w * bpw + b  # this block's row of partial sums
                acc = ti.Vector.zero(ti.f64, N_DIAG)  # mass, momentum and the J range: from the parts below
                acc_o = ti.Matrix.zero(ti.f64, n_obj, n_per)  # per object of the compiled bucket
                ck = ti.Vector(CHECK_START, ti.f64)
                for o in ti.static(range(n_obj)):
                    for k in ti.static(range(dim)):
                        acc_o[o, 1 + 2 * dim + k] = 1e30
                        acc_o[o, 1 + 3 * dim + k] = -1e30
                for p in range(p0 + b * DIAG_BLOCK, p0 + ti.min(n, (b + 1) * DIAG_BLOCK)):
                    m = ti.cast(mass[p], ti.f64)
                    xp, vp = ti.cast(x[p], ti.f64), ti.cast(v[p], ti.f64)
                    ke = 0.5 * m * vp.norm_sqr()
                    if ti.static(apic):
                        ke += 0.5 * m * affine_D * dx * dx * ti.cast(C[p].norm_sqr(), ti.f64)
                    acc[DI["kinetic"]] += ke
                    acc[DI["gravitational"]] += -m * ti.cast(gravity[w], ti.f64).dot(xp)
                    acc[DI["elastic"]] += ti.cast(vol[p] * energy_density(p), ti.f64)
                    if ti.static(st.plastic):
                        acc[DI["plastic"]] += ti.cast(pw[p], ti.f64)
                    acc[DI["max_speed"]] = upper_of(acc[DI["max_speed"]], vp.norm_sqr())  # root taken once, below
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
                    if (finite_particle(p) & finite(jw)) == 0:
                        ck[0] += 1.0
                        ck[1] = ti.min(ck[1], pid[p])
                    else:
                        ck[5] = lower_of(ck[5], j)
                        ck[6] = upper_of(ck[6], j)
                        if jw < j_lo or jw > j_hi:
                            ck[2] = ti.min(ck[2], pid[p])
                        out = 0
                        for d in ti.static(range(dim)):
                            if x[p][d] < lo[d] or x[p][d] > hi[d]:
                                out = 1
                        if out:
                            ck[3] += 1.0
                            ck[4] = ti.min(ck[4], pid[p])
                    op = obj[p]
                    for o in ti.static(range(n_obj)):
                        if op == o:
                            acc_o[o, 0] += m
                            for d in ti.static(range(dim)):
                                acc_o[o, 1 + d] += m * xp[d]
                                acc_o[o, 1 + dim + d] += m * vp[d]
                                acc_o[o, 1 + 2 * dim + d] = lower_of(acc_o[o, 1 + 2 * dim + d], xp[d])
                                acc_o[o, 1 + 3 * dim + d] = upper_of(acc_o[o, 1 + 3 * dim + d], xp[d])
                for c in ti.static(range(N_DIAG)):
                    part[gb, c] = acc[c]
                for c in ti.static(range(len(CHECK_PARTS))):
                    part_ck[gb, c] = ck[c]
                for o in range(n_obj_f[w]):
                    for k in ti.static(range(n_per)):
                        part_obj[gb, o, k] = acc_o[o, k]
            ti.loop_config(serialize=True)  # the partials in block order: one small task, not nine
            for kw in range(sel.n_selected[None]):
                w = sel.selected[kw]
                nb = (n_active[w] + DIAG_BLOCK - 1) // DIAG_BLOCK
                g0 = w * bpw
                # loops over the columns, not unrolled: a few statements to compile where some 30 unrolled
                # loops took about a second of the frame pass's compiling (cube: 3.2 -> 2.4 s)
                for i in range(N_DIAG):  # partials in block order (mass, momentum, J range: below)
                    op = ti.select(i == DI["max_speed"], MAX, SUM)
                    tot = start_of(op)
                    for b in range(g0, g0 + nb):
                        tot = combine(tot, part[b, i], op)
                    if i == DI["max_speed"]:
                        tot = ti.sqrt(tot)
                    frame_buf[w, row, i] = tot
                for i in ti.static(FROM_PARTS):
                    frame_buf[w, row, i] = 0.0
                for o in range(n_obj_f[w]):
                    for k in range(n_per):  # mass, m x, m v summed; the box's min and max
                        op = ti.select(k < 1 + 2 * dim, SUM, ti.select(k < 1 + 3 * dim, MIN, MAX))
                        tot = start_of(op)
                        for b in range(g0, g0 + nb):
                            tot = combine(tot, part_obj[b, o, k], op)
                        frame_buf[w, row, N_DIAG + o * n_per + k] = tot
                for i in range(N_PARTS):
                    op, col = SUM, 0
                    for t in ti.static(range(N_PARTS)):
                        if i == t:
                            op, col = CHECK_OP[t], CHECK_COLUMN[t]
                    tot = start_of(op)
                    for b in range(g0, g0 + nb):
                        tot = combine(tot, part_ck[b, i], op)
                    frame_buf[w, row, n_out + col] = tot
                # mass and momentum are the objects' (every particle belongs to one), and the J range that of
                # the finite particles (a frame with any other fails): one sum per particle fewer each
                for o in range(n_obj_f[w]):
                    base = N_DIAG + o * n_per
                    frame_buf[w, row, DI["mass"]] += frame_buf[w, row, base]
                    for d in ti.static(range(dim)):
                        frame_buf[w, row, DI["px"] + d] += frame_buf[w, row, base + 1 + dim + d]
                frame_buf[w, row, DI["min_J"]] = frame_buf[w, row, n_out + CI["min_J"]]
                frame_buf[w, row, DI["max_J"]] = frame_buf[w, row, n_out + CI["max_J"]]
                if frame_buf[w, row, n_out + CI["j_particle"]] > 1e29:  # J range only reported with a J failure
                    frame_buf[w, row, n_out + CI["min_J"]] = 1e30
                    frame_buf[w, row, n_out + CI["max_J"]] = -1e30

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

        # Where J is det F for every particle (F and no separate J), finite(det_of(p)), which every caller
        # takes with finite_particle, covers F: a NaN or Inf entry makes the determinant NaN or Inf (no sum,
        # difference or product of finite numbers and a NaN or Inf is finite; Inf * 0 is NaN).
        F_by_det = st.has_F and not st.has_J

        @ti.func
        def finite_particle(p) -> ti.i32:
            """x, v, C and F finite (F left to finite(det_of(p)) where that is det F: F_by_det)."""
            ok = 1
            for d in ti.static(range(dim)):
                ok &= finite(x[p][d]) & finite(v[p][d])
                for e in ti.static(range(dim)):
                    ok &= finite(C[p][d, e])
                    if ti.static(st.has_F and not F_by_det):
                        ok &= finite(F[p][d, e])
            return ok

        @ti.func
        def check_particles(io: ti.template()):
            """The check vector of each selected world into check[w, :] (io rows: [selected, j_lo, j_hi])."""
            ti.loop_config(serialize=True)
            for k in range(sel.n_selected[None]):
                w = sel.selected[k]
                for i in range(N_CHECK - 1):
                    check[w, i] = 0.0
                check[w, CI["min_J"]] = 1e30
                check[w, CI["max_J"]] = -1e30
                check[w, CI["nan_particle"]] = 1e30
                check[w, CI["outside_particle"]] = 1e30
                check[w, CI["j_particle"]] = 1e30
            n = sel.most[None]
            ti.loop_config(serialize=serial)
            for i in range(sel.span(n)):
                w, q = sel.item(i, n)
                if q < n_active[w]:
                    p = sel.start(w) + q
                    lo = origin[w] + (pad[w] - outside_margin) * dxf[w]
                    hi = upper[w] + outside_margin * dxf[w]
                    j = det_of(p)
                    ok = finite_particle(p) & finite(j)
                    if ok == 0:
                        check[w, CI["nan"]] += 1.0
                        ti.atomic_min(check[w, CI["nan_particle"]], ti.cast(pid[p], float))
                    else:
                        if j < io[w, 1] or j > io[w, 2]:
                            ti.atomic_min(check[w, CI["j_particle"]], ti.cast(pid[p], float))
                        out = 0
                        for d in ti.static(range(dim)):
                            if x[p][d] < lo[d] or x[p][d] > hi[d]:
                                out = 1
                        if out:
                            check[w, CI["outside"]] += 1.0
                            ti.atomic_min(check[w, CI["outside_particle"]], ti.cast(pid[p], float))
            ti.loop_config(serialize=True)
            for k in range(sel.n_selected[None]):
                w = sel.selected[k]
                if check[w, CI["j_particle"]] < 1e29:  # the J range of the finite particles, for the message
                    for q in range(n_active[w]):
                        p = sel.start(w) + q
                        j = det_of(p)
                        if finite_particle(p) & finite(j):
                            check[w, CI["min_J"]] = ti.min(check[w, CI["min_J"]], j)
                            check[w, CI["max_J"]] = ti.max(check[w, CI["max_J"]], j)
                for i in range(N_CHECK):
                    io[w, 3 + i] = check[w, i]

        @ti.kernel
        def run_checks(io: ti.types.ndarray()):
            """The checks of the worlds selected in io (rows [selected, j_lo, j_hi], then the check vector
            written back)."""
            sel.select(io)
            check_particles(io)

        @ti.func
        def find_worst(w, speed2):
            check[w, CI["worst"]] = 1e30
            for q in range(n_active[w]):
                p = sel.start(w) + q
                if v[p].norm_sqr() >= speed2:
                    ti.atomic_min(check[w, CI["worst"]], ti.cast(pid[p], float))

        @ti.kernel
        def worst_particle(w: ti.i32, speed2: float):
            """Lowest index of a particle of world w at least this fast, into check[w, worst]."""
            find_worst(w, speed2)

        @ti.kernel
        def frame_end(row: ti.i32, io: ti.types.ndarray()):
            """End of a frame of each selected world in one launch, into frame_buf[w, row]: the checks, the
            diagnostics and, when the CFL check failed (need_worst) or the energy came near its limit (total -
            e_base > e_near), the lowest-index particle at least as fast as speed2 (-1 otherwise). io rows
            (f64): [selected, j_lo, j_hi, speed2, e_base, e_near, need_worst]."""
            sel.select(io)
            reduce_diagnostics(row, io)
            ti.loop_config(serialize=True)
            for k in range(sel.n_selected[None]):
                w = sel.selected[k]
                total = (frame_buf[w, row, DI["kinetic"]] + frame_buf[w, row, DI["gravitational"]]
                         + frame_buf[w, row, DI["elastic"]])
                frame_buf[w, row, worst_col] = -1.0
                if io[w, 6] != 0 or total - io[w, 4] > io[w, 5]:
                    find_worst(w, ti.cast(io[w, 3], float))
                    frame_buf[w, row, worst_col] = check[w, CI["worst"]]

        @ti.kernel
        def copy_frames(out: ti.types.ndarray()):
            """frame_buf into a host array of its shape (Taichi's to_numpy costs ~100 us a call here)."""
            ti.loop_config(serialize=True)
            for w, r, c in ti.ndrange(*frame_buf.shape):
                out[w, r, c] = frame_buf[w, r, c]

        self.frame_end, self.run_checks, self.worst_particle = frame_end, run_checks, worst_particle
        self._copy_frames = fast(copy_frames)

    def pull(self) -> np.ndarray:
        """frame_buf on the host, (worlds, FRAME_BLOCK + 1, frame_width): a copy of its own."""
        self._copy_frames(self._host)
        return self._host.copy()

    def rows(self, w: int, start: int, stop: int) -> np.ndarray:
        """Rows start:stop of world w's frame buffer, pulled from the device (a copy of its own)."""
        self._copy_frames(self._host)
        return self._host[w, start:stop].copy()
