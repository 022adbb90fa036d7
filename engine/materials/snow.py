"""Snow (Stomakhin et al. 2013): corotated elasticity, clamped singular values, hardening exp(xi (1 - Jp))."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from types import SimpleNamespace
from typing import ClassVar

import taichi as ti

from .base import Elasticity, KindSpec, positive, svd
from .strain import strain_funcs


@dataclass(frozen=True)
class Snow(Elasticity):
    """Stomakhin et al. 2013 snow: clamped singular values, hardening h = exp(xi (1 - Jp))."""

    E: float = 1.4e5
    nu: float = 0.2
    density: float = 400.0
    theta_c: float = 2.5e-2
    theta_s: float = 7.5e-3
    xi: float = 10.0
    h_min: float = 0.1
    h_max: float = 5.0
    kind_id: ClassVar[int] = 3
    type_name: ClassVar[str] = "snow"
    columns: ClassVar[tuple[str, ...]] = ("mu", "lam", "rho", "theta_c", "theta_s", "xi", "h_min", "h_max")

    def validate(self) -> None:
        super().validate()
        for name in ("theta_c", "theta_s", "h_min", "h_max"):
            positive(name, getattr(self, name))
        if self.theta_c >= 1:
            raise ValueError(f"theta_c: must be < 1, got {self.theta_c}")
        if self.xi < 0:
            raise ValueError(f"xi: must be >= 0, got {self.xi}")
        if self.h_min > self.h_max:
            raise ValueError(f"h_min: must be <= h_max ({self.h_max}), got {self.h_min}")

    def values(self) -> dict[str, float]:
        return {**super().values(), **{c: getattr(self, c) for c in self.columns[3:]}}

    def p_wave_speed(self) -> float:
        return super().p_wave_speed() * math.sqrt(self.h_max)


@cache
def funcs(dim: int, viscous: bool) -> SimpleNamespace:
    s = strain_funcs(dim)
    MU, LAM, RHO, THETA_C, THETA_S, XI, H_MIN, H_MAX = range(len(Snow.columns))

    @ti.func
    def hardening(prm, Jp):
        h = ti.exp(prm[XI] * (1.0 - Jp))
        return ti.min(ti.max(h, prm[H_MIN]), prm[H_MAX])

    @ti.func
    def update(F, J, Jp, C, prm, dt):
        """Clamp the singular values of F into [1 - theta_c, 1 + theta_s], move the excess into Jp."""
        U, sig, V = svd(F)
        h = hardening(prm, Jp)
        mu, lam = prm[MU] * h, prm[LAM] * h
        J_trial = 1.0
        Je = 1.0
        new_sig = sig
        for d in ti.static(range(dim)):
            c = ti.min(ti.max(sig[d, d], 1.0 - prm[THETA_C]), 1.0 + prm[THETA_S])
            J_trial *= sig[d, d]
            Je *= c
            new_sig[d, d] = c
        dW = s.corotated_psi(mu, lam, sig, J_trial) - s.corotated_psi(mu, lam, new_sig, Je)
        Fe = U @ new_sig @ V.transpose()
        eye = ti.Matrix.identity(float, dim)
        tau = 2 * mu * (Fe - U @ V.transpose()) @ Fe.transpose() + lam * Je * (Je - 1.0) * eye
        return tau, Fe, J, Jp * J_trial / Je, ti.max(dW, 0.0)

    @ti.func
    def energy(F, J, Jp, prm):
        U, sig, V = svd(F)
        h = hardening(prm, Jp)
        return s.corotated_psi(prm[MU] * h, prm[LAM] * h, sig, F.determinant())

    @ti.func
    def wave_speed2(F, J, Jp, prm):
        return (prm[LAM] + 2.0 * prm[MU]) * hardening(prm, Jp) * F.determinant() / prm[RHO]

    return SimpleNamespace(update=update, energy=energy, wave_speed2=wave_speed2)


KINDS = (KindSpec(id=3, name="SNOW", label="snow", flag="snow", color="#eef2ff", material=Snow, funcs=funcs,
                  aux="Jp", aux_init=1.0, aux_long_name="plastic volume ratio", costly_update=True, plastic=True),)
