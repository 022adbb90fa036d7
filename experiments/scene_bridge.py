"""The one place the sweep layer reaches the scene layer (`experiments.scene.load_scene`), imported lazily
so that the sweep driver's other work does not pay for the scene layer's imports."""

from __future__ import annotations

from typing import Any


def load_scene(source: Any, profile: str | None = None, sets: dict | None = None, file: str | None = None) -> Any:
    """`experiments.scene.load_scene(source, profile=..., sets=..., file=...)`: a validated scene spec."""
    from .scene import load_scene as _load

    return _load(source, profile=profile, sets=sets or {}, file=file)
