"""numerics.boundary 'image': checked where the image has no meaning (frictional slip walls); the physics
(second-order sine bar, exact symmetry plane, column settlement) is in test_verification_quick.py."""

from __future__ import annotations

import pytest

from engine import Domain, Numerics, ParticleSet, Simulation, Wall, Walls, make_material
from experiments.errors import ConfigError
from experiments.scene import load_scene
from experiments.scene.examples import block_scene


def test_image_walls_refuse_a_frictional_slip_wall_naming_the_key():
    d = block_scene()
    d["numerics"] = {"boundary": "image"}
    d["walls"] = {"default": {"type": "separate"}, "bottom": {"type": "slip", "friction": 0.3}}
    with pytest.raises(ConfigError, match=r"walls\.bottom\.friction: image walls have no friction"):
        load_scene(d)
    d["walls"]["bottom"] = {"type": "sticky", "friction": 0.3}  # sticky: friction is moot, accepted
    assert load_scene(d).numerics.boundary == "image"
    d["numerics"] = {"boundary": "mirror"}
    with pytest.raises(ConfigError, match=r"numerics\.boundary: must be one of 'nodes' or 'image'"):
        load_scene(d)


def test_engine_refuses_the_same_and_unknown_boundaries():
    import numpy as np

    with pytest.raises(ValueError, match="boundary: must be 'nodes' or 'image'"):
        Numerics(boundary="ghost")
    body = ParticleSet("b", np.array([[0.5, 0.5]]), make_material("elastic"), volume=1e-3)
    walls = Walls(bottom=Wall("slip", 0.2))
    with pytest.raises(ValueError, match="a slip wall with friction needs 'nodes'"):
        Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=16), [body], walls=walls, numerics=Numerics(boundary="image"))
