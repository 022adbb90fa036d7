"""The material registry: one module per material, listed once in `MODULES`.

Each module holds its parameter dataclass (with validation), its Taichi functions and one `KindSpec`
per compiled branch (kind id, state, SVD, plasticity, colour, storage flag). Everything else derives from
this list: the `Kind` enum, `make_material`, the solver's state fields and specialised kernels, the scene
schema, the run file's material flags and the render colours. Adding a material is one new module plus
its line in `MATERIAL_MODULES` (see docs/architecture.md, "How to add a material").
"""

from __future__ import annotations

from enum import IntEnum
from importlib import import_module

from .base import SVD_TRACE_COUNT, KindSpec, Material, lame

# The registry: one line per material module in this package.
MATERIAL_MODULES = (
    "water",
    "elastic",
    "snow",
    "sand",
    "herschel_bulkley",
    "von_mises",
)
MODULES = tuple(import_module(f"{__name__}.{name}") for name in MATERIAL_MODULES)

KINDS: dict[int, KindSpec] = {spec.id: spec for m in MODULES for spec in m.KINDS}
assert len(KINDS) == sum(len(m.KINDS) for m in MODULES), "two materials share a kind id"
KINDS = dict(sorted(KINDS.items()))

MATERIAL_TYPES: dict[str, type[Material]] = {}
for _spec in KINDS.values():
    MATERIAL_TYPES.setdefault(_spec.material.type_name, _spec.material)

N_PARAMS = max(len(cls.columns) for cls in MATERIAL_TYPES.values())  # width of the obj_param table
AUX_STATES: tuple[str, ...] = tuple(dict.fromkeys(s.aux for s in KINDS.values() if s.aux))  # hardening variables

Kind = IntEnum("Kind", {spec.name: spec.id for spec in KINDS.values()})
Kind.__doc__ = "Material kinds; each is a separately compiled branch of the particle kernel."
Kind.spec = property(lambda self: KINDS[int(self)])
Kind.costly_update = property(lambda self: KINDS[int(self)].costly_update)
Kind.plastic = property(lambda self: KINDS[int(self)].plastic)
Kind.label = property(lambda self: KINDS[int(self)].label)
Material.kind_enum = Kind


from .elastic import Elastic  # noqa: E402  (the classes of the first materials, importable as before)
from .sand import Sand  # noqa: E402
from .snow import Snow  # noqa: E402
from .water import Water  # noqa: E402


def make_material(type: str, **params: float) -> Material:
    """Build and validate a material from its type name and parameters."""
    try:
        cls = MATERIAL_TYPES[type]
    except KeyError:
        raise ValueError(f"type: unknown material {type!r}; choose one of {sorted(MATERIAL_TYPES)}") from None
    mat = cls(**params)
    mat.validate()
    return mat


__all__ = ["AUX_STATES", "KINDS", "MATERIAL_MODULES", "MATERIAL_TYPES", "MODULES", "N_PARAMS", "SVD_TRACE_COUNT",
           "Elastic", "Kind", "KindSpec", "Material", "Sand", "Snow", "Water", "lame", "make_material"]
