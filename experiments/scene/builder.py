"""A Python way to write a scene, mirroring the lab report's `add_object` calls.

    scene = Scene(name="drop", domain={"dim": 2, "size": [1, 1], "n_grid": 64})
    scene.add_object("block", shape={"type": "box", "size": [0.2, 0.2]}, position=[0.5, 0.5],
                     material={"type": "elastic", "E": 1e5}, velocity=[0, -1])
    sim = scene.build()

It only assembles the same dict a YAML file holds; `spec()` validates it with `load_scene`.
"""

from __future__ import annotations

import copy
from typing import Any

from .load import load_scene
from .prepared import PreparedScene


def _plain(value: Any) -> Any:
    """Engine materials and numpy values as plain dicts, lists and numbers."""
    if hasattr(value, "to_dict") and hasattr(value, "type_name"):
        return value.to_dict()
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


class Scene:
    """Collects top-level settings, objects and emitters; `spec()` validates, `build()` simulates."""

    def __init__(self, name: str, **settings: Any):
        self.data: dict[str, Any] = {"name": name, **{k: _plain(v) for k, v in settings.items()}}
        self.data.setdefault("objects", {})

    def add_object(self, name: str, *, shape: dict, position, material, sampling: dict | None = None,
                   velocity=None, color=None, rotation=None, angular_velocity=None,
                   velocity_field=None) -> Scene:
        entry = {"shape": shape, "position": position, "material": material, "sampling": sampling,
                 "velocity": velocity, "color": color, "rotation": rotation, "angular_velocity": angular_velocity,
                 "velocity_field": velocity_field}
        self.data["objects"][name] = {k: _plain(v) for k, v in entry.items() if v is not None}
        return self

    def add_emitter(self, name: str, *, position, width: float, direction, speed: float, material,
                    **options: Any) -> Scene:
        entry = {"position": position, "width": width, "direction": direction, "speed": speed,
                 "material": material, **options}
        self.data.setdefault("emitters", {})[name] = {k: _plain(v) for k, v in entry.items() if v is not None}
        return self

    def to_dict(self) -> dict:
        return copy.deepcopy(self.data)

    def spec(self, **kwargs: Any) -> PreparedScene:
        """Validate and prepare (ConfigError on bad input); kwargs go to `load_scene` (profile, sets)."""
        return load_scene(self.to_dict(), **kwargs)

    def build(self, **kwargs: Any):
        return self.spec().build(**kwargs)
