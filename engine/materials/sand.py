"""Drucker-Prager sand (Klar et al. 2016): Hencky-strain elasticity with a friction-cone return mapping."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from types import SimpleNamespace
from typing import ClassVar

import taichi as ti

from .base import Elasticity, KindSpec, svd
from .strain import lame_wave_speed2, strain_funcs


@dataclass(frozen=True)
class Sand(Elasticity):
    """Drucker-Prager sand (Klar et al. 2016) in Hencky strain with a friction angle in degrees."""

    E: float = 3.537e5
    nu: float = 0.3
    density: float = 1600.0
    friction_angle: float = 30.0  # degrees
    kind_id: ClassVar[int] = 4
    type_name: ClassVar[str] = "sand"
    columns: ClassVar[tuple[str, ...]] = ("mu", "lam", "rho", "alpha")

    def validate(self) -> None:
        super().validate()
        if not (0 < self.friction_angle < 90):
            raise ValueError(f"friction_angle: must be in (0, 90) degrees, got {self.friction_angle}")

    @property
    def alpha(self) -> float:
        s = math.sin(math.radians(self.friction_angle))
        return math.sqrt(2.0 / 3.0) * 2 * s / (3 - s)

    def values(self) -> dict[str, float]:
        return {**super().values(), "alpha": self.alpha}


@cache
def funcs(dim: int, viscous: bool) -> SimpleNamespace:
    s = strain_funcs(dim)
    MU, LAM, RHO, ALPHA = range(len(Sand.columns))

    @ti.func
    def update(F, J, aux, C, prm, dt):
        """Project the Hencky strain onto the friction cone; tension goes to zero strain."""
        U, sig, V = svd(F)
        mu, lam, alpha = prm[MU], prm[LAM], prm[ALPHA]
        eps = s.log_sig(sig)
        psi0 = s.hencky_psi(mu, lam, eps)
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
        Fe, tau = s.hencky_state(U, new_eps, V, mu, lam)
        return tau, Fe, J, aux, ti.max(psi0 - s.hencky_psi(mu, lam, new_eps), 0.0)

    return SimpleNamespace(update=update, energy=s.hencky_energy, wave_speed2=lame_wave_speed2)


KINDS = (KindSpec(id=4, name="SAND", label="sand", flag="sand", color="#d9b26f", material=Sand, funcs=funcs,
                  costly_update=True, plastic=True),)
