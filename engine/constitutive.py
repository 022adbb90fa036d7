"""Constitutive updates as Taichi functions, one per material kind.

Each update takes the trial deformation (F or J), the parameter row of the particle's object and
returns the Kirchhoff stress tau, the new state and the plastically dissipated energy density. Only
the kinds a scene uses are ever traced into a kernel, so a water-only scene contains no SVD.
"""

from __future__ import annotations

import taichi as ti

from .materials import COL

# Incremented each time an SVD is traced into a compiled kernel (compile time, not run time):
# an honest record of which compiled code paths contain one.
SVD_TRACE_COUNT = {"n": 0}


def _note_svd() -> bool:
    SVD_TRACE_COUNT["n"] += 1
    return True


@ti.func
def svd(F):
    ti.static(_note_svd())  # runs while the kernel is traced, once per SVD emitted
    return ti.svd(F)


def make_updates(dim: int, viscous: bool = True):

    @ti.func
    def corotated_psi(mu, lam, sig, J):
        e = 0.0
        for d in ti.static(range(dim)):
            e += (sig[d, d] - 1.0) ** 2
        return mu * e + 0.5 * lam * (J - 1.0) ** 2

    @ti.func
    def water(J, prm, C):
        """tau = K J (J - 1) I, plus J * eta (C + C^T - 2/d tr C I) when the object is viscous."""
        K, eta = prm[COL["lam"]], prm[COL["viscosity"]]
        tau = K * J * (J - 1.0) * ti.Matrix.identity(float, dim)
        if ti.static(viscous):
            tau += J * eta * (C + C.transpose() - (2.0 / dim) * C.trace() * ti.Matrix.identity(float, dim))
        return tau

    @ti.func
    def water_volume(J, prm):
        """J after the free-surface clamp: without tension the fluid never stretches (J <= 1)."""
        out = J
        if prm[COL["tension"]] == 0.0:
            out = ti.min(J, 1.0)
        return out

    @ti.func
    def water_psi(J, prm):
        return 0.5 * prm[COL["lam"]] * (J - 1.0) ** 2

    @ti.func
    def corotated(F, prm):
        U, sig, V = svd(F)
        J = F.determinant()
        mu, lam = prm[COL["mu"]], prm[COL["lam"]]
        return 2 * mu * (F - U @ V.transpose()) @ F.transpose() + lam * J * (J - 1.0) * ti.Matrix.identity(float, dim)

    @ti.func
    def corotated_energy(F, prm):
        U, sig, V = svd(F)
        return corotated_psi(prm[COL["mu"]], prm[COL["lam"]], sig, F.determinant())

    @ti.func
    def neo_hookean(F, prm):
        J = F.determinant()
        mu, lam = prm[COL["mu"]], prm[COL["lam"]]
        eye = ti.Matrix.identity(float, dim)
        return mu * (F @ F.transpose() - eye) + lam * ti.log(ti.max(J, 1e-8)) * eye

    @ti.func
    def neo_hookean_energy(F, prm):
        J = ti.max(F.determinant(), 1e-8)
        mu, lam = prm[COL["mu"]], prm[COL["lam"]]
        lnJ = ti.log(J)
        return 0.5 * mu * ((F.transpose() @ F).trace() - dim) - mu * lnJ + 0.5 * lam * lnJ**2

    @ti.func
    def hardening(prm, Jp):
        h = ti.exp(prm[COL["xi"]] * (1.0 - Jp))
        return ti.min(ti.max(h, prm[COL["h_min"]]), prm[COL["h_max"]])

    @ti.func
    def snow(F, Jp, prm):
        """Stomakhin 2013: clamp singular values, move the excess into Jp. Returns tau, F, Jp, dW."""
        U, sig, V = svd(F)
        h = hardening(prm, Jp)
        mu, lam = prm[COL["mu"]] * h, prm[COL["lam"]] * h
        J_trial = 1.0
        J = 1.0
        new_sig = sig
        for d in ti.static(range(dim)):
            s = ti.min(ti.max(sig[d, d], 1.0 - prm[COL["theta_c"]]), 1.0 + prm[COL["theta_s"]])
            J_trial *= sig[d, d]
            J *= s
            new_sig[d, d] = s
        dW = corotated_psi(mu, lam, sig, J_trial) - corotated_psi(mu, lam, new_sig, J)
        Jp_new = Jp * J_trial / J
        Fe = U @ new_sig @ V.transpose()
        tau = 2 * mu * (Fe - U @ V.transpose()) @ Fe.transpose() + lam * J * (J - 1.0) * ti.Matrix.identity(float, dim)
        return tau, Fe, Jp_new, ti.max(dW, 0.0)

    @ti.func
    def snow_energy(F, Jp, prm):
        U, sig, V = svd(F)
        h = hardening(prm, Jp)
        return corotated_psi(prm[COL["mu"]] * h, prm[COL["lam"]] * h, sig, F.determinant())

    @ti.func
    def hencky_psi(mu, lam, eps):
        tr = 0.0
        sq = 0.0
        for d in ti.static(range(dim)):
            tr += eps[d]
            sq += eps[d] ** 2
        return mu * sq + 0.5 * lam * tr**2

    @ti.func
    def log_sig(sig):
        eps = ti.Vector.zero(float, dim)
        for d in ti.static(range(dim)):
            eps[d] = ti.log(ti.max(ti.abs(sig[d, d]), 1e-6))
        return eps

    @ti.func
    def sand(F, prm):
        """Drucker-Prager return mapping in Hencky strain (Klar 2016). Returns tau, F, dW."""
        U, sig, V = svd(F)
        mu, lam, alpha = prm[COL["mu"]], prm[COL["lam"]], prm[COL["alpha"]]
        eps = log_sig(sig)
        psi0 = hencky_psi(mu, lam, eps)
        tr = eps.sum()
        new_eps = eps
        if tr >= 0:  # tension: the material cannot carry it
            new_eps = ti.Vector.zero(float, dim)
        else:
            dev = eps - (tr / dim)
            n = dev.norm() + 1e-20
            dgamma = n + (dim * lam + 2 * mu) / (2 * mu) * tr * alpha
            if dgamma > 0:
                new_eps = eps - dgamma / n * dev
        new_sig = ti.Matrix.zero(float, dim, dim)
        for d in ti.static(range(dim)):
            new_sig[d, d] = ti.exp(new_eps[d])
        Fe = U @ new_sig @ V.transpose()
        tr_new = new_eps.sum()
        t_diag = ti.Matrix.zero(float, dim, dim)
        for d in ti.static(range(dim)):
            t_diag[d, d] = 2 * mu * new_eps[d] + lam * tr_new
        tau = U @ t_diag @ U.transpose()
        return tau, Fe, ti.max(psi0 - hencky_psi(mu, lam, new_eps), 0.0)

    @ti.func
    def sand_energy(F, prm):
        U, sig, V = svd(F)
        return hencky_psi(prm[COL["mu"]], prm[COL["lam"]], log_sig(sig))

    return dict(water=water, water_volume=water_volume, water_psi=water_psi, corotated=corotated,
                corotated_energy=corotated_energy,
                neo_hookean=neo_hookean, neo_hookean_energy=neo_hookean_energy, snow=snow,
                snow_energy=snow_energy, hardening=hardening, sand=sand, sand_energy=sand_energy)
