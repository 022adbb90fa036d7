"""What every material module provides: a validated parameter dataclass and a `KindSpec` per compiled kind.

A material's parameters are packed into one row of the per-object parameter table (`obj_param`) in the
order of its class's `columns`, so a new value never recompiles anything; its Taichi functions read them
with `cls.col(name)`, a compile-time constant.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import taichi as ti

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


def positive(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: must be > 0, got {value}")


def non_negative(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{name}: must be >= 0, got {value}")


def poisson(nu: float) -> None:
    if not (-1.0 < nu < 0.5):
        raise ValueError(f"nu: must be in (-1, 0.5), got {nu}")


def lame(E: float, nu: float) -> tuple[float, float]:
    """Lame parameters (mu, lambda) in Pa from Young's modulus and Poisson's ratio."""
    return E / (2 * (1 + nu)), E * nu / ((1 + nu) * (1 - 2 * nu))


@dataclass(frozen=True)
class Material:
    """Base of every material's parameter dataclass (SI units)."""

    density: float = 1000.0  # kg/m^3

    type_name: ClassVar[str] = "material"  # the scene file's `type`
    kind_id: ClassVar[int] = -1  # the compiled branch (a KindSpec id); a property where a field picks it
    columns: ClassVar[tuple[str, ...]] = ("mu", "lam", "rho")  # layout of this material's obj_param row

    kind_enum: ClassVar[Any] = None  # the `Kind` enum, set by the registry (engine/materials/__init__.py)

    @property
    def kind(self):
        return self.kind_enum(self.kind_id)

    @classmethod
    def col(cls, name: str) -> int:
        return cls.columns.index(name)

    def validate(self) -> None:
        positive("density", self.density)

    def values(self) -> dict[str, float]:
        """Column name -> value of this material's parameter row."""
        raise NotImplementedError

    def row(self) -> list[float]:
        vals = self.values()
        return [float(vals[c]) for c in self.columns]

    def p_wave_speed(self) -> float:
        """Initial P-wave (or sound) speed in m/s."""
        v = self.values()
        return math.sqrt((v["lam"] + 2 * v["mu"]) / self.density)

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["type"] = self.type_name
        return d


@dataclass(frozen=True)
class Elasticity(Material):
    """A solid given by Young's modulus and Poisson's ratio."""

    E: float = 1.0e5  # Pa
    nu: float = 0.3

    def validate(self) -> None:
        super().validate()
        positive("E", self.E)
        poisson(self.nu)

    def values(self) -> dict[str, float]:
        mu, lam = lame(self.E, self.nu)
        return {"mu": mu, "lam": lam, "rho": self.density}


@dataclass(frozen=True)
class KindSpec:
    """One compiled material branch and everything the solver, storage and rendering need to know of it.

    `funcs(dim, viscous)` returns the Taichi functions (an object with attributes), all taking the trial
    state (F, J, aux) after the kinematic update F <- (I + dt C) F, J <- J (1 + dt tr C):
      update(F, J, aux, C, prm, dt) -> (tau, F, J, aux, dW)   Kirchhoff stress (Pa), new state, dissipated
                                                               energy density (J/m^3)
      energy(F, J, aux, prm) -> psi                            stored energy density (J/m^3)
      wave_speed2(F, J, aux, prm) -> c^2                       squared P-wave speed (m^2/s^2)
    Only the state in `state` is real; the others are placeholders the function ignores."""

    id: int  # stored in run files (`material` variable): never renumber
    name: str  # Kind enum member
    label: str  # material family (object_kind in run files)
    flag: str  # flag_meanings entry in run files
    color: str  # render colour of `--color material`
    material: type[Material]
    funcs: Callable[[int, bool], Any]
    uses_F: bool = True  # deformation gradient (elastic part) per particle
    uses_J: bool = False  # volume ratio per particle (fluids without F)
    aux: str | None = None  # name of a per-particle scalar state (hardening variable), if any
    aux_init: float = 0.0  # its value at birth
    aux_long_name: str = ""
    costly_update: bool = False  # an SVD or a polar iteration per particle: in 3D it gets a stress pass of its own
    plastic: bool = False
