"""Herschel-Bulkley viscoplastic fluid (toothpaste, mud, foam), after Yue et al. 2015 "Continuum foam".

Elasticity (Simo's compressible neo-Hookean split): psi = mu/2 (tr b - d) + kappa/2 ((J^2 - 1)/2 - ln J), with
b = J^(-2/d) Fe Fe^T the isochoric elastic left Cauchy-Green tensor, so tau = mu dev(b) + kappa/2 (J^2 - 1) I.
Plastic flow (Yue 2015, Sec. 4): with s = mu dev(b), k = sqrt(2/3) yield_stress and mu^ = mu tr(b)/d, the
deviator s_trial shrinks radially to |s| = t, the root in [k, |s_trial|] of
    t + 2 mu^ dt ((t - k) / eta)^(1/n) = |s_trial|           (eta: consistency, n: flow index; n = 1: Bingham)
and b = s/mu + c I. Yue keep c = tr(b_trial)/d and J apart; here c is chosen so that det b = 1 (the flow is
isochoric, J stays det Fe and only F is stored), which leaves |s| = t exactly and lowers tr b (the energy the
flow dissipates). eta = 0 is the rate-independent limit (|s| = k). Below the yield stress it is an elastic solid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from types import SimpleNamespace
from typing import ClassVar

import taichi as ti

from .base import KindSpec, Material, non_negative, positive, svd

BISECTIONS = 48  # root of the flow equation to ~1e-14 of |s_trial| - k
NEWTON = 8  # det-1 trace correction, quadratic convergence from a start within |dev|^2 of the root


@dataclass(frozen=True)
class HerschelBulkley(Material):
    """Herschel-Bulkley fluid: yield stress (Pa), consistency (Pa s^n), flow index n (1: Bingham)."""

    density: float = 1300.0
    yield_stress: float = 200.0  # Pa, von Mises: yields in simple shear at yield_stress / sqrt(3)
    consistency: float = 10.0  # Pa s^n
    flow_index: float = 1.0  # 1 Bingham, < 1 shear thinning, > 1 shear thickening
    shear_modulus: float = 2.0e4  # Pa, elastic shear modulus below the yield stress
    bulk_modulus: float = 2.0e5  # Pa
    kind_id: ClassVar[int] = 5
    type_name: ClassVar[str] = "herschel_bulkley"
    columns: ClassVar[tuple[str, ...]] = ("mu", "kappa", "rho", "yield_stress", "consistency", "flow_index")

    def validate(self) -> None:
        super().validate()
        non_negative("yield_stress", self.yield_stress)
        non_negative("consistency", self.consistency)
        positive("flow_index", self.flow_index)
        positive("shear_modulus", self.shear_modulus)
        positive("bulk_modulus", self.bulk_modulus)

    def values(self) -> dict[str, float]:
        return {"mu": self.shear_modulus, "kappa": self.bulk_modulus, "rho": self.density,
                "yield_stress": self.yield_stress, "consistency": self.consistency, "flow_index": self.flow_index}

    def p_wave_speed(self) -> float:
        return math.sqrt((self.bulk_modulus + 4.0 / 3.0 * self.shear_modulus) / self.density)


@cache
def funcs(dim: int, viscous: bool) -> SimpleNamespace:
    MU, KAPPA, RHO, SIGMA_Y, ETA, N = range(len(HerschelBulkley.columns))

    @ti.func
    def flowed_norm(s_tr, k, mu_hat, prm, dt):
        """|s| after one step of Herschel-Bulkley flow from |s_trial| = s_tr > k (bisection: f is monotone)."""
        t = k
        if prm[ETA] > 0:
            lo, hi = k, s_tr
            for _ in range(BISECTIONS):
                mid = 0.5 * (lo + hi)
                if mid + 2.0 * mu_hat * dt * ((mid - k) / prm[ETA]) ** (1.0 / prm[N]) > s_tr:
                    hi = mid
                else:
                    lo = mid
            t = 0.5 * (lo + hi)
        return t

    @ti.func
    def unit_det(dev, c):
        """c' I + dev with det 1: c' the root of prod(c' + dev_i) = 1 (convex, increasing: Newton from c above)."""
        for _ in range(NEWTON):
            g, dg = 1.0, 0.0
            for d in ti.static(range(dim)):
                dg = dg * (c + dev[d]) + g
                g *= c + dev[d]
            c -= (g - 1.0) / dg
        return c + dev

    @ti.func
    def update(F, J, aux, C, prm, dt):
        U, sig, V = svd(F)
        mu = prm[MU]
        Jf = ti.max(F.determinant(), 1e-8)
        scale = Jf ** (-2.0 / dim)
        b = ti.Vector.zero(float, dim)  # principal values of the isochoric b
        for d in ti.static(range(dim)):
            b[d] = sig[d, d] ** 2 * scale
        mean = b.sum() / dim
        s_tr = mu * (b - mean).norm()
        k = ti.sqrt(2.0 / 3.0) * prm[SIGMA_Y]
        new_b = b
        Fe = F  # below yield: elastic, F unchanged
        dW = 0.0  # below yield exactly: not b.sum() - new_b.sum(), which fast math may compute two ways
        if s_tr > k:
            t = flowed_norm(s_tr, k, mu * mean, prm, dt)
            new_b = unit_det((t / s_tr) * (b - mean), mean)
            new_sig = ti.Matrix.zero(float, dim, dim)
            for d in ti.static(range(dim)):
                new_sig[d, d] = Jf ** (1.0 / dim) * ti.sqrt(new_b[d])
            Fe = U @ new_sig @ V.transpose()
            dW = ti.max(0.5 * mu * (b.sum() - new_b.sum()), 0.0)  # the isochoric energy the flow released
        t_diag = ti.Matrix.zero(float, dim, dim)
        new_mean = new_b.sum() / dim
        for d in ti.static(range(dim)):
            t_diag[d, d] = mu * (new_b[d] - new_mean) + 0.5 * prm[KAPPA] * (Jf * Jf - 1.0)
        return U @ t_diag @ U.transpose(), Fe, J, aux, dW

    @ti.func
    def energy(F, J, aux, prm):
        Jf = ti.max(F.determinant(), 1e-8)
        tr_b = Jf ** (-2.0 / dim) * (F @ F.transpose()).trace()
        return 0.5 * prm[MU] * (tr_b - dim) + 0.5 * prm[KAPPA] * (0.5 * (Jf * Jf - 1.0) - ti.log(Jf))

    @ti.func
    def wave_speed2(F, J, aux, prm):
        Jf = ti.max(F.determinant(), 1e-8)
        return (0.5 * prm[KAPPA] * (Jf + 1.0 / Jf) + 2.0 * (1.0 - 1.0 / dim) * prm[MU]) / prm[RHO]

    return SimpleNamespace(update=update, energy=energy, wave_speed2=wave_speed2)


KINDS = (KindSpec(id=5, name="HERSCHEL_BULKLEY", label="viscoplastic", flag="herschel_bulkley", color="#f4f7f2",
                  material=HerschelBulkley, funcs=funcs, costly_update=True, plastic=True),)
