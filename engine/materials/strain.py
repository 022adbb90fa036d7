"""Taichi helpers several material modules share: corotated and Hencky energies, log of singular values."""

from __future__ import annotations

from functools import cache
from types import SimpleNamespace

import taichi as ti

from .base import svd

MU, LAM, RHO = 0, 1, 2  # the first columns of every `Elasticity` material


@ti.func
def lame_wave_speed2(F, J, aux, prm):
    """(lam + 2 mu) det F / rho: the P-wave speed squared of a solid whose row starts mu, lam, rho."""
    return (prm[LAM] + 2.0 * prm[MU]) * F.determinant() / prm[RHO]


@cache
def strain_funcs(dim: int) -> SimpleNamespace:

    @ti.func
    def corotated_psi(mu, lam, sig, J):
        """Fixed-corotated energy density from the singular values sig (diagonal matrix) and J."""
        e = 0.0
        for d in ti.static(range(dim)):
            e += (sig[d, d] - 1.0) ** 2
        return mu * e + 0.5 * lam * (J - 1.0) ** 2

    @ti.func
    def corotated_tau(mu, lam, F, R):
        """Fixed-corotated Kirchhoff stress 2 mu (F - R) F^T + lam J (J - 1) I, R = U V^T."""
        J = F.determinant()
        return 2 * mu * (F - R) @ F.transpose() + lam * J * (J - 1.0) * ti.Matrix.identity(float, dim)

    @ti.func
    def hencky_psi(mu, lam, eps):
        """St Venant-Kirchhoff energy in Hencky strain: mu |eps|^2 + lam/2 (tr eps)^2 (eps: principal logs)."""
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
    def hencky_energy(F, J, aux, prm):
        """Hencky energy of F for a row starting mu, lam."""
        U, sig, V = svd(F)
        return hencky_psi(prm[MU], prm[LAM], log_sig(sig))

    @ti.func
    def hencky_state(U, new_eps, V, mu, lam):
        """(F, tau) of principal Hencky strains new_eps in the frame (U, V): F = U exp(eps) V^T, tau in U's frame."""
        new_sig = ti.Matrix.zero(float, dim, dim)
        for d in ti.static(range(dim)):
            new_sig[d, d] = ti.exp(new_eps[d])
        Fe = U @ new_sig @ V.transpose()
        tr_new = new_eps.sum()
        t_diag = ti.Matrix.zero(float, dim, dim)
        for d in ti.static(range(dim)):
            t_diag[d, d] = 2 * mu * new_eps[d] + lam * tr_new
        return Fe, U @ t_diag @ U.transpose()

    return SimpleNamespace(corotated_psi=corotated_psi, corotated_tau=corotated_tau, hencky_psi=hencky_psi,
                           log_sig=log_sig, hencky_state=hencky_state,
                           hencky_energy=hencky_energy)
