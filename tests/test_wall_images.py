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


def _lattice(lo, size, n):
    import numpy as np

    axes = [lo[d] + (np.arange(n) + 0.5) / n * size[d] for d in range(len(lo))]
    return np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], axis=1)


def test_image_floors_slip_and_stick_like_node_floors():
    """A block sliding at 1 m/s keeps its speed on an image slip floor and is stopped by an image sticky floor."""
    import numpy as np

    def slide(wall, **numerics):
        pos = _lattice((0.1, 0.0), (0.2, 0.05), 16)
        obj = ParticleSet("slider", pos, make_material("elastic", E=5e5, nu=0.3), volume=0.01,
                          velocities=np.array([1.0, 0.0]))
        sim = Simulation(Domain(dim=2, size=(1.0, 0.5), n_grid=64), [obj], walls=Walls(bottom=Wall(wall)),
                         numerics=Numerics(boundary="image", **numerics))
        sim.advance(0.2)
        d = sim.diagnostics()
        return d["object_velocity"][0], d["object_bbox_min"][0, 1], d["mass"]

    (u, v), y_min, m = slide("slip")
    assert u == pytest.approx(1.0, abs=0.02) and abs(v) < 0.02  # no friction, no bounce
    assert y_min > -0.1 / 64 and m == pytest.approx(0.01 * 1000, rel=1e-5)  # nothing sinks into the floor
    (u, _), _, _ = slide("sticky", kernel="cubic", transfer="flip")  # the cubic stencil and FLIP's grid read
    assert abs(u) < 0.5


@pytest.mark.slow  # a 3D compile: ~4 min on the loaded 2-core machine
def test_3d_cube_rests_on_an_image_floor():
    """The 3D path: a cube set on a sticky image floor, image walls all round, stays put."""
    pos = _lattice((0.4, 0.0, 0.4), (0.2, 0.2, 0.2), 10)
    obj = ParticleSet("cube", pos, make_material("elastic", E=1e5, nu=0.3), volume=0.008)
    walls = Walls.all("sticky")
    sim = Simulation(Domain(dim=3, size=(1.0, 1.0, 1.0), n_grid=16), [obj], walls=walls,
                     numerics=Numerics(boundary="image"))
    sim.advance(0.2)
    d = sim.diagnostics()
    assert d["mass"] == pytest.approx(8.0, rel=1e-5)
    # it settles by rho g H^2 / (2 M) ~ 1.5 mm (no lateral confinement: less than that bound x 2) and rests
    assert abs(d["object_com"][0, 1] - 0.1) < 3e-3 and d["max_speed"] < 0.1
