"""Constitutive models as small validated value objects.

Each material knows its kind (which compiled branch handles it), its Lame parameters and
density, and packs its constants into one row of the per-object parameter table the kernels
read, so that changing a value never recompiles anything.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import IntEnum
from typing import ClassVar

# Column layout of the per-object parameter table (engine field `obj_param`).
PARAM_COLUMNS = ("mu", "lam", "rho", "theta_c", "theta_s", "xi", "h_min", "h_max", "alpha", "viscosity", "tension")
N_PARAMS = len(PARAM_COLUMNS)
COL = {name: i for i, name in enumerate(PARAM_COLUMNS)}


class Kind(IntEnum):
    """Material kinds; each is a separately compiled branch of the particle kernel."""

    WATER = 0
    COROTATED = 1
    NEO_HOOKEAN = 2
    SNOW = 3
    SAND = 4

    @property
    def needs_svd(self) -> bool:
        return self in (Kind.COROTATED, Kind.SNOW, Kind.SAND)

    @property
    def plastic(self) -> bool:
        return self in (Kind.SNOW, Kind.SAND)

    @property
    def label(self) -> str:
        return {0: "water", 1: "elastic", 2: "elastic", 3: "snow", 4: "sand"}[int(self)]


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: must be > 0, got {value}")


def _poisson(nu: float) -> None:
    if not (-1.0 < nu < 0.5):
        raise ValueError(f"nu: must be in (-1, 0.5), got {nu}")


def lame(E: float, nu: float) -> tuple[float, float]:
    """Lame parameters (mu, lambda) in Pa from Young's modulus and Poisson's ratio."""
    return E / (2 * (1 + nu)), E * nu / ((1 + nu) * (1 - 2 * nu))


@dataclass(frozen=True)
class Material:
    density: float = 1000.0  # kg/m^3

    kind: ClassVar[Kind] = Kind.COROTATED  # overridden by subclasses
    type_name: ClassVar[str] = "material"

    def validate(self) -> None:
        _positive("density", self.density)

    def row(self) -> list[float]:
        raise NotImplementedError

    def p_wave_speed(self) -> float:
        """Initial P-wave (or sound) speed in m/s."""
        mu, lam = self.row()[0], self.row()[1]
        return math.sqrt((lam + 2 * mu) / self.density)

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["type"] = self.type_name
        return d



def _row(**kw: float) -> list[float]:
    row = [0.0] * N_PARAMS
    row[COL["h_min"]] = row[COL["h_max"]] = 1.0
    for k, v in kw.items():
        row[COL[k]] = float(v)
    return row


@dataclass(frozen=True)
class Water(Material):
    """Weakly compressible fluid: psi = K/2 (J-1)^2, optional Newtonian viscosity (Pa s).

    `tension` False is the free-surface model: the fluid carries no tension, J is clamped at 1 from above
    (pressure K (1 - J) >= 0), so a stretched region opens a void instead of pulling back. True keeps the
    J-based law in both directions (the fluid pulls back when J > 1)."""

    bulk_modulus: float = 2.0e5  # Pa; sound speed sqrt(K/rho)
    viscosity: float = 0.0  # Pa s
    tension: bool = False
    kind: ClassVar[Kind] = Kind.WATER
    type_name: ClassVar[str] = "water"

    def validate(self) -> None:
        super().validate()
        _positive("bulk_modulus", self.bulk_modulus)
        if self.viscosity < 0:
            raise ValueError(f"viscosity: must be >= 0, got {self.viscosity}")
        if not isinstance(self.tension, bool):
            raise ValueError(f"tension: must be true or false, got {self.tension!r}")

    def row(self) -> list[float]:
        return _row(lam=self.bulk_modulus, rho=self.density, viscosity=self.viscosity, tension=float(self.tension))

    def p_wave_speed(self) -> float:
        return math.sqrt(self.bulk_modulus / self.density)


@dataclass(frozen=True)
class Elastic(Material):
    """Hyperelastic solid: fixed corotated (default) or neo-Hookean."""

    E: float = 1.0e5  # Pa
    nu: float = 0.3
    model: str = "corotated"
    type_name: ClassVar[str] = "elastic"

    @property
    def kind(self) -> Kind:  # type: ignore[override]  # the model picks the compiled branch
        return Kind.NEO_HOOKEAN if self.model == "neo_hookean" else Kind.COROTATED

    def validate(self) -> None:
        super().validate()
        _positive("E", self.E)
        _poisson(self.nu)
        if self.model not in ("corotated", "neo_hookean"):
            raise ValueError(f"model: must be 'corotated' or 'neo_hookean', got {self.model!r}")

    def row(self) -> list[float]:
        mu, lam = lame(self.E, self.nu)
        return _row(mu=mu, lam=lam, rho=self.density)


@dataclass(frozen=True)
class Snow(Material):
    """Stomakhin et al. 2013 snow: clamped singular values, hardening h = exp(xi (1 - Jp))."""

    E: float = 1.4e5
    nu: float = 0.2
    density: float = 400.0
    theta_c: float = 2.5e-2
    theta_s: float = 7.5e-3
    xi: float = 10.0
    h_min: float = 0.1
    h_max: float = 5.0
    kind: ClassVar[Kind] = Kind.SNOW
    type_name: ClassVar[str] = "snow"

    def validate(self) -> None:
        super().validate()
        _positive("E", self.E)
        _poisson(self.nu)
        for name in ("theta_c", "theta_s", "h_min", "h_max"):
            _positive(name, getattr(self, name))
        if self.theta_c >= 1:
            raise ValueError(f"theta_c: must be < 1, got {self.theta_c}")
        if self.xi < 0:
            raise ValueError(f"xi: must be >= 0, got {self.xi}")
        if self.h_min > self.h_max:
            raise ValueError(f"h_min: must be <= h_max ({self.h_max}), got {self.h_min}")

    def row(self) -> list[float]:
        mu, lam = lame(self.E, self.nu)
        return _row(mu=mu, lam=lam, rho=self.density, theta_c=self.theta_c, theta_s=self.theta_s,
                    xi=self.xi, h_min=self.h_min, h_max=self.h_max)

    def p_wave_speed(self) -> float:
        return super().p_wave_speed() * math.sqrt(self.h_max)


@dataclass(frozen=True)
class Sand(Material):
    """Drucker-Prager sand (Klar et al. 2016) in Hencky strain with a friction angle in degrees."""

    E: float = 3.537e5
    nu: float = 0.3
    density: float = 1600.0
    friction_angle: float = 30.0  # degrees
    kind: ClassVar[Kind] = Kind.SAND
    type_name: ClassVar[str] = "sand"

    def validate(self) -> None:
        super().validate()
        _positive("E", self.E)
        _poisson(self.nu)
        if not (0 < self.friction_angle < 90):
            raise ValueError(f"friction_angle: must be in (0, 90) degrees, got {self.friction_angle}")

    @property
    def alpha(self) -> float:
        s = math.sin(math.radians(self.friction_angle))
        return math.sqrt(2.0 / 3.0) * 2 * s / (3 - s)

    def row(self) -> list[float]:
        mu, lam = lame(self.E, self.nu)
        return _row(mu=mu, lam=lam, rho=self.density, alpha=self.alpha)


MATERIAL_TYPES: dict[str, type[Material]] = {
    "water": Water,
    "elastic": Elastic,
    "snow": Snow,
    "sand": Sand,
}


def make_material(type: str, **params: float) -> Material:
    """Build and validate a material from its type name and parameters."""
    try:
        cls = MATERIAL_TYPES[type]
    except KeyError:
        raise ValueError(f"type: unknown material {type!r}; choose one of {sorted(MATERIAL_TYPES)}") from None
    mat = cls(**params)
    mat.validate()
    return mat
