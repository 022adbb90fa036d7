"""Scenes: a validated description of bodies, nozzles, domain and numerics, and how to build it.

    spec = load_scene("configs/scenes/fountain.yaml", profile="quick", sets={"time.duration": 0.5})
    sim = spec.build(threads=2)

See docs/scenes.md for the file format.
"""

from .builder import Scene
from .checks import SceneWarning
from .load import load_scene, read_yaml
from .schema import SceneSpec

__all__ = ["Scene", "SceneWarning", "SceneSpec", "load_scene", "read_yaml"]
