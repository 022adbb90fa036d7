"""Per-particle dispatch to the registered materials a solver holds, each a statically compiled branch.

`build_material_funcs(solver)` returns the Taichi functions the transfer and diagnostics use: the
constitutive update (deformation update, Kirchhoff stress, squared wave speed), the energy density, the
volume ratio and the von Mises stress of a particle. With one material kind present the branch on the
particle's kind disappears from the compiled code.
"""

from types import SimpleNamespace

import taichi as ti


def build_material_funcs(s) -> SimpleNamespace:  # noqa: C901 - one static branch per material kind
    st = s.st
    dim, specs = st.dim, st.specs
    single = len(specs) == 1
    fns = [sp.funcs(dim, st.viscous) for sp in specs]  # each kind's Taichi functions
    updates, energies, wave_speeds2 = ([getattr(f, n) for f in fns] for n in ("update", "energy", "wave_speed2"))
    auxf = [getattr(s, sp.aux) if sp.aux else None for sp in specs]  # each kind's hardening field
    has_aux = [sp.aux is not None for sp in specs]
    F, J, C, pw, vol, obj, kind, prm_f = s.F, s.J, s.C, s.plastic_work, s.vol, s.obj, s.kind, s.obj_param
    world_of = s.sel.world_of
    volume_kinds = [sp.id for sp in specs if sp.uses_J and not sp.uses_F]  # volume ratio kept as J, not det F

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
        prm = prm_f[world_of(p), obj[p]]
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
                    pw[p] = pw[p] + vol[p] * dW  # a plain store (`+=` on a field is atomic in a parallel loop)
                c2 = wave_speeds2[i](Fe, Je, a_new, prm)
        return tau, c2

    @ti.func
    def energy_density(p):
        e = 0.0
        prm = prm_f[world_of(p), obj[p]]
        k = kind_of(p)
        for i in ti.static(range(len(specs))):
            if ti.static(single) or k == ti.static(specs[i].id):
                Fp, Jq, a = state_of(p, i)
                e = energies[i](Fp, Jq, a, prm)
        return e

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

    @ti.func
    def von_mises(p):
        """Von Mises equivalent of the particle's Cauchy stress (Pa)."""
        tau = ti.Matrix.zero(float, dim, dim)
        prm = prm_f[world_of(p), obj[p]]
        k = kind_of(p)
        for i in ti.static(range(len(specs))):
            if ti.static(single) or k == ti.static(specs[i].id):
                Fp, Jq, a = state_of(p, i)  # already on the yield surface: dt = 0 changes nothing
                t_, Fe, Je, a_new, dW = updates[i](Fp, Jq, a, C[p], prm, 0.0)
                tau = t_
        sigma = tau / ti.max(det_of(p), 1e-6)
        dev = sigma - sigma.trace() / dim * ti.Matrix.identity(float, dim)
        return ti.sqrt(1.5 * (dev * dev).sum())

    return SimpleNamespace(constitutive=constitutive, energy_density=energy_density, det_of=det_of,
                           von_mises=von_mises)
