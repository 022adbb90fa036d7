"""Von Mises (J2) elastoplastic solid with linear isotropic hardening: a metal that dents and stays dented.

Hencky-strain elasticity (tau = 2 mu eps + lam tr(eps) I in principal logarithmic strains eps of Fe) with the
radial return of Simo & Hughes (1998, box 3.2) in the principal frame, as in Klar et al. 2016 for sand:
    q = sqrt(3/2) |dev tau| (von Mises equivalent Kirchhoff stress), f = q - (yield_stress + H eps_p),
    f > 0:  d_gamma = f / (3 mu + H),  eps_p += d_gamma,  dev eps shrinks by (q - 3 mu d_gamma) / q.
Uniaxial stress is then exact in logarithmic strain and Kirchhoff stress: sigma = yield_stress + H eps_p, and a
pull to total strain eps leaves eps_p = (E eps - yield_stress) / (E + H). In 2D the invariants are those of the
2 x 2 deviator (a planar model, not plane strain).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from types import SimpleNamespace
from typing import ClassVar

import taichi as ti

from .base import Elasticity, KindSpec, non_negative, positive, svd
from .strain import lame_wave_speed2, strain_funcs


@dataclass(frozen=True)
class VonMises(Elasticity):
    """J2 plasticity: yield stress sigma_y (Pa) and linear isotropic hardening modulus H (Pa)."""

    E: float = 1.0e6
    nu: float = 0.3
    density: float = 2700.0
    yield_stress: float = 1.0e4  # Pa
    hardening: float = 1.0e5  # Pa, d sigma / d eps_p in uniaxial stress
    kind_id: ClassVar[int] = 6
    type_name: ClassVar[str] = "von_mises"
    columns: ClassVar[tuple[str, ...]] = ("mu", "lam", "rho", "yield_stress", "hardening")

    def validate(self) -> None:
        super().validate()
        positive("yield_stress", self.yield_stress)
        non_negative("hardening", self.hardening)

    def values(self) -> dict[str, float]:
        return {**super().values(), "yield_stress": self.yield_stress, "hardening": self.hardening}


@cache
def funcs(dim: int, viscous: bool) -> SimpleNamespace:
    s = strain_funcs(dim)
    MU, LAM, RHO, SIGMA_Y, H = range(len(VonMises.columns))

    @ti.func
    def update(F, J, eps_p, C, prm, dt):
        U, sig, V = svd(F)
        mu, lam = prm[MU], prm[LAM]
        eps = s.log_sig(sig)
        psi0 = s.hencky_psi(mu, lam, eps)
        dev = eps - eps.sum() / dim
        q = ti.sqrt(1.5) * 2.0 * mu * dev.norm()
        f = q - (prm[SIGMA_Y] + prm[H] * eps_p)
        new_eps = eps
        new_eps_p = eps_p
        if f > 0:
            d_gamma = f / (3.0 * mu + prm[H])
            new_eps_p = eps_p + d_gamma
            new_eps = eps - (3.0 * mu * d_gamma / q) * dev
        F_new, tau = s.hencky_state(U, new_eps, V, mu, lam)
        Fe = F  # below yield: elastic, F unchanged
        if f > 0:
            Fe = F_new
        return tau, Fe, J, new_eps_p, ti.max(psi0 - s.hencky_psi(mu, lam, new_eps), 0.0)

    return SimpleNamespace(update=update, energy=s.hencky_energy, wave_speed2=lame_wave_speed2)


KINDS = (KindSpec(id=6, name="VON_MISES", label="metal", flag="von_mises", color="#9aa4b1", material=VonMises,
                  funcs=funcs, aux="eps_p", aux_init=0.0, aux_long_name="equivalent plastic strain",
                  costly_update=True, plastic=True),)
