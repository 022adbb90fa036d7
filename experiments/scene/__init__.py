"""Scenes: a validated description of bodies, nozzles, domain and numerics (`SceneSpec`, plain data), the
prepared scene built from it (placed shapes, sampled particles) and how to build a simulation.

    scene = load_scene("configs/scenes/fountain.yaml", profile="quick", sets={"time.duration": 0.5})
    sim = scene.build(threads=2)
    spec = load_spec("configs/scenes/fountain.yaml")     # validation only: nothing sampled
    scene = prepare(spec)

See docs/scenes.md for the file format.
"""

from .builder import Scene
from .checks import SceneWarning
from .load import load_scene, load_spec, read_yaml
from .prepared import PreparedScene, prepare
from .schema import SceneSpec

__all__ = ["PreparedScene", "Scene", "SceneSpec", "SceneWarning", "load_scene", "load_spec", "prepare", "read_yaml"]
