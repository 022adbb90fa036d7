"""The scene schema: pydantic models, extra keys forbidden, SI units throughout. A `SceneSpec` is plain
data: validating it builds no shape and samples no particle (`experiments.scene.prepared` does).

Top-level keys: name, description, domain, gravity, walls, time, numerics, objects, emitters
(`profiles` are merged and removed by `load_scene` before validation). The data checks that need the
whole scene (dimensions, unique names, nozzles inside the domain) run in `SceneSpec`'s final validator.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from matplotlib import colors as mcolors
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationInfo, field_validator, model_validator

from .checks import check_scene
from .materials import MaterialSpec
from .names import NAME, PALETTE
from .shape_specs import ShapeSpec
from .velocity_fields import VelocityFieldSpec

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Vector = list[float]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


def color_hex(value: Any) -> str | None:
    """'#rrggbb' from '#rgb', '#rrggbb', a matplotlib colour name or an 0xRRGGBB int."""
    if value is None:
        return None
    if isinstance(value, bool):
        raise ValueError(f"must be a colour such as '#ff8800' or 'red', got {value!r}")
    if isinstance(value, int):
        if not 0 <= value <= 0xFFFFFF:
            raise ValueError(f"must be an 0xRRGGBB integer, got {value}")
        return f"#{value:06x}"
    try:
        return mcolors.to_hex(str(value)).lower()
    except ValueError:
        raise ValueError(f"must be a colour such as '#ff8800' or 'red', got {value!r}") from None


def color_int(hex_str: str) -> int:
    return int(hex_str.lstrip("#"), 16)


class DomainSpec(Strict):
    """The box [0, size] m; cells of width dx = size[0] / n_grid (give n_grid or dx; default n_grid 64)."""

    dim: Literal[2, 3] = 2
    size: list[Positive] = Field(default_factory=lambda: [1.0, 1.0], min_length=2, max_length=3)
    n_grid: int | None = Field(None, ge=8)
    dx: Positive | None = None
    padding: int = Field(3, ge=2, le=16)

    @model_validator(mode="after")
    def _resolve(self):
        if len(self.size) != self.dim:
            raise ValueError(f"size: needs {self.dim} entries for dim {self.dim}, got {len(self.size)}")
        if self.n_grid is not None and self.dx is not None:
            raise ValueError("dx: give either n_grid or dx, not both")
        if self.dx is not None:
            n = self.size[0] / self.dx
            if abs(n - round(n)) > 1e-6 * n or round(n) < 8:
                raise ValueError(f"dx: size[0] / dx must be a whole number of cells >= 8, got {n:g}")
            self.n_grid, self.dx = int(round(n)), None
        elif self.n_grid is None:
            self.n_grid = 64
        dx = self.size[0] / self.n_grid
        for i, s in enumerate(self.size[1:], start=1):
            n = s / dx
            if abs(n - round(n)) > 1e-6 * n:
                raise ValueError(f"size: size[{i}] = {s} m is not a whole number of cells of dx = {dx:g} m "
                                 f"({n:g} cells)")
        return self

    @property
    def cell(self) -> float:
        return self.size[0] / self.n_grid


class WallSpec(Strict):
    type: Literal["sticky", "slip", "separate"] = "separate"
    friction: NonNegative = 0.0


class WallsSpec(Strict):
    """`default` applies to every side not named; sides: left right bottom top (back front in 3D)."""

    default: WallSpec = Field(default_factory=WallSpec)
    left: WallSpec | None = None
    right: WallSpec | None = None
    bottom: WallSpec | None = None
    top: WallSpec | None = None
    back: WallSpec | None = None
    front: WallSpec | None = None

    def side(self, name: str) -> WallSpec:
        return getattr(self, name) or self.default


class TimeSpec(Strict):
    """Simulated `duration` s, output `fps`; adaptive dt = cfl dx / max(c + |v|) capped by max_dt, or fixed_dt."""

    duration: Positive = 1.0
    fps: Positive = 60.0
    cfl: float = Field(0.4, gt=0, le=1)
    fixed_dt: Positive | None = None
    max_dt: Positive = 1e-2
    check_every: int = Field(16, ge=1)


class NumericsSpec(Strict):
    kernel: Literal["quadratic", "cubic"] = "quadratic"
    transfer: Literal["apic", "pic", "flip"] = "apic"
    flip_ratio: float = Field(0.95, ge=0, le=1)
    precision: Literal["f32", "f64"] = "f32"
    mass_model: Literal["consistent", "legacy"] = "consistent"
    boundary: Literal["nodes", "image"] = "nodes"  # sticky/slip walls on the wall nodes, or as mirror images


class SamplingSpec(Strict):
    """`ppc` particles per grid cell (default 4) or a total `count`; method jitter | lattice | random | poisson."""

    ppc: Positive | None = None
    count: int | None = Field(None, ge=1)
    method: Literal["jitter", "lattice", "random", "poisson"] = "jitter"
    seed: int = 0

    @model_validator(mode="after")
    def _one(self):
        if self.ppc is not None and self.count is not None:
            raise ValueError("count: give either ppc or count, not both")
        if self.ppc is None and self.count is None:
            self.ppc = 4.0
        return self


class ObjectSpec(Strict):
    shape: ShapeSpec
    position: Vector
    rotation: float | Vector = 0.0  # degrees; 3D: xyz Euler angles
    sampling: SamplingSpec = Field(default_factory=SamplingSpec)
    material: MaterialSpec
    velocity: Vector | None = None  # m/s of the centre of mass; default rest
    angular_velocity: float | Vector = 0.0  # rad/s about the centre of mass; 3D: a vector
    velocity_field: VelocityFieldSpec | None = None  # m/s added to the rigid motion (sine, linear, expression)
    color: str | None = None
    hydrostatic: bool = False  # water only: start pre-compressed by its own weight (a pool at rest)
    self_weight: Literal["confined"] | None = None  # elastic (corotated) only: start settled under its weight

    @field_validator("color", mode="before")
    @classmethod
    def _color(cls, v):
        return color_hex(v)

    @model_validator(mode="after")
    def _hydrostatic_needs_water(self):
        if self.hydrostatic and self.material.type != "water":
            raise ValueError(f"hydrostatic: needs a water material, got {self.material.type!r}")
        return self

    @model_validator(mode="after")
    def _self_weight_needs_corotated(self):
        m = self.material
        if self.self_weight is not None and (m.type != "elastic" or m.model != "corotated"):
            got = f"{m.type} ({m.model})" if m.type == "elastic" else m.type
            raise ValueError(f"self_weight: needs an elastic material of model corotated (its static state is "
                             f"exact for that law), got {got!r}")
        return self


class EmitterSpec(Strict):
    """A nozzle of `width` m at `position` shooting along `direction` at `speed` m/s between start and stop s.

    Give `rate` (particles/s) or `volume_flux` (m^2/s in 2D, m^3/s in 3D); with neither the flux is
    speed x nozzle width (area in 3D), a jet at rest density. Each particle has volume dx^d / ppc.
    """

    position: Vector
    width: Positive
    direction: Vector
    speed: Positive
    rate: Positive | None = None
    volume_flux: Positive | None = None
    ppc: Positive = 4.0
    start: NonNegative = 0.0
    stop: Positive | None = None
    material: MaterialSpec
    color: str | None = None

    @field_validator("color", mode="before")
    @classmethod
    def _color(cls, v):
        return color_hex(v)

    @model_validator(mode="after")
    def _flux(self):
        if self.rate is not None and self.volume_flux is not None:
            raise ValueError("rate: give either rate or volume_flux, not both")
        if self.stop is not None and self.stop <= self.start:
            raise ValueError(f"stop: must be after start ({self.start} s), got {self.stop}")
        return self


class SceneSpec(Strict):
    """A validated scene (plain data). `load_scene` validates and prepares it; `prepare(spec)` samples it."""

    name: str
    description: str = ""
    domain: DomainSpec = Field(default_factory=DomainSpec)
    gravity: Vector | None = None  # m/s^2; default [0, -9.81] (3D [0, -9.81, 0])
    walls: WallsSpec = Field(default_factory=WallsSpec)
    time: TimeSpec = Field(default_factory=TimeSpec)
    numerics: NumericsSpec = Field(default_factory=NumericsSpec)
    objects: dict[str, ObjectSpec] = Field(default_factory=dict)
    emitters: dict[str, EmitterSpec] = Field(default_factory=dict)

    _file: str | None = PrivateAttr(default=None)
    _profile: str | None = PrivateAttr(default=None)

    @field_validator("name")
    @classmethod
    def _name(cls, v):
        if not NAME.match(v):
            raise ValueError(f"must use only letters, digits, '_' and '-', got {v!r}")
        return v

    @model_validator(mode="after")
    def _whole_scene(self, info: ValidationInfo):
        if self.gravity is None:
            self.gravity = [0.0, -9.81, 0.0][: self.domain.dim]
        palette = iter(PALETTE * 8)
        for entry in [*self.objects.values(), *self.emitters.values()]:
            if entry.color is None:
                entry.color = next(palette)
        check_scene(self)  # raises ConfigErrors listing every problem; warns about doubtful ones
        return self

    # ------------------------------------------------------------------ views
    @property
    def dim(self) -> int:
        return self.domain.dim

    @property
    def dx(self) -> float:
        return self.domain.cell

    @property
    def duration(self) -> float:
        return self.time.duration

    @property
    def fps(self) -> float:
        return self.time.fps

    @property
    def file(self) -> str | None:
        return self._file

    @property
    def profile(self) -> str | None:
        return self._profile

    @property
    def object_names(self) -> list[str]:
        return [*self.objects, *self.emitters]

    @property
    def object_colors(self) -> list[int]:
        """0xRRGGBB per engine object: objects first, then emitters."""
        return [color_int(e.color) for e in [*self.objects.values(), *self.emitters.values()]]

    def to_dict(self) -> dict:
        """The fully resolved scene (defaults filled in, profiles applied and removed), JSON-able."""
        return self.model_dump(mode="json")
