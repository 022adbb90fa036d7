"""Pydantic models of the engine's materials, generated from `engine.materials` so the two never drift.

One model per material type, discriminated by `type`; each field takes its default from the engine's
dataclass, and the engine's own `validate()` checks the values (E > 0, nu < 0.5, density > 0, ...).
"""

from __future__ import annotations

import dataclasses
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, create_model, model_validator

from engine.materials import MATERIAL_TYPES, Material, make_material

_TYPES = {"float": int | float, "str": str, "int": int, "bool": bool}


class MaterialBase(BaseModel):
    model_config = ConfigDict(extra="forbid")

    @model_validator(mode="after")
    def _engine_checks(self):
        make(self)  # raises ValueError("E: must be > 0, got -5") etc.
        return self

    def params(self) -> dict[str, Any]:
        return {k: v for k, v in self.model_dump().items() if k != "type"}


def _model_for(name: str, cls: type[Material]) -> type[MaterialBase]:
    fields: dict[str, Any] = {"type": (Literal[name], ...)}
    for f in dataclasses.fields(cls):
        annotation = _TYPES.get(str(f.type), Any)
        fields[f.name] = (annotation, f.default)
    return create_model(f"{name.capitalize()}Spec", __base__=MaterialBase, **fields)


MATERIAL_MODELS: dict[str, type[MaterialBase]] = {name: _model_for(name, cls) for name, cls in MATERIAL_TYPES.items()}

MaterialSpec = Annotated[Union[tuple(MATERIAL_MODELS.values())], Field(discriminator="type")]  # noqa: UP007


def make(spec: MaterialBase) -> Material:
    """The engine material of a validated spec."""
    return make_material(spec.type, **spec.params())


def material_fields() -> set[str]:
    return {f.name for cls in MATERIAL_TYPES.values() for f in dataclasses.fields(cls)}
