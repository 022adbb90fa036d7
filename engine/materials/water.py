"""Weakly compressible fluid (water): psi = K/2 (J - 1)^2 on the volume ratio J, optional Newtonian viscosity."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from types import SimpleNamespace
from typing import ClassVar

import taichi as ti

from .base import KindSpec, Material, positive


@dataclass(frozen=True)
class Water(Material):
    """Weakly compressible fluid: psi = K/2 (J-1)^2, optional Newtonian viscosity (Pa s).

    `tension` False is the free-surface model: the fluid carries no tension, J is clamped at 1 from above
    (pressure K (1 - J) >= 0), so a stretched region opens a void instead of pulling back. True keeps the
    J-based law in both directions (the fluid pulls back when J > 1)."""

    bulk_modulus: float = 2.0e5  # Pa; sound speed sqrt(K/rho)
    viscosity: float = 0.0  # Pa s
    tension: bool = False
    kind_id: ClassVar[int] = 0
    type_name: ClassVar[str] = "water"
    columns: ClassVar[tuple[str, ...]] = ("bulk_modulus", "rho", "viscosity", "tension")

    def validate(self) -> None:
        super().validate()
        positive("bulk_modulus", self.bulk_modulus)
        if self.viscosity < 0:
            raise ValueError(f"viscosity: must be >= 0, got {self.viscosity}")
        if not isinstance(self.tension, bool):
            raise ValueError(f"tension: must be true or false, got {self.tension!r}")

    def values(self) -> dict[str, float]:
        return {"bulk_modulus": self.bulk_modulus, "rho": self.density, "viscosity": self.viscosity,
                "tension": float(self.tension)}

    def p_wave_speed(self) -> float:
        return math.sqrt(self.bulk_modulus / self.density)


@cache
def funcs(dim: int, viscous: bool) -> SimpleNamespace:
    K_, RHO, ETA, TENSION = (Water.col(c) for c in Water.columns)

    @ti.func
    def stress(J, prm, C):
        """tau = K J (J - 1) I, plus J * eta (C + C^T - 2/d tr C I) when the object is viscous."""
        tau = prm[K_] * J * (J - 1.0) * ti.Matrix.identity(float, dim)
        if ti.static(viscous):
            tau += J * prm[ETA] * (C + C.transpose() - (2.0 / dim) * C.trace() * ti.Matrix.identity(float, dim))
        return tau

    @ti.func
    def update(F, J, aux, C, prm, dt):
        Jn = J
        if prm[TENSION] == 0.0:  # free surface: the fluid never stretches (J <= 1)
            Jn = ti.min(J, 1.0)
        return stress(Jn, prm, C), F, Jn, aux, 0.0

    @ti.func
    def energy(F, J, aux, prm):
        return 0.5 * prm[K_] * (J - 1.0) ** 2

    @ti.func
    def wave_speed2(F, J, aux, prm):
        return prm[K_] * J / prm[RHO]

    return SimpleNamespace(update=update, energy=energy, wave_speed2=wave_speed2)


KINDS = (KindSpec(id=0, name="WATER", label="water", flag="water", color="#3399ff", material=Water, funcs=funcs,
                  uses_F=False, uses_J=True),)
