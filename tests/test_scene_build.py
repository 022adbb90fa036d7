"""From a scene to engine objects: the builder, volumes and masses, emitters, colours, velocities."""

import math

import numpy as np
import pytest

from engine import Elastic
from experiments.scene import Scene, SceneWarning, load_scene
from experiments.scene.build import emitter_rates
from experiments.scene.examples import block_scene


def test_builder_gives_the_same_particles_as_the_yaml_dict():
    d = block_scene()
    del d["profiles"]
    scene = Scene(name="block_drop", domain=d["domain"], gravity=(0, -9.81), walls=d["walls"], time=d["time"])
    b = d["objects"]["block"]
    scene.add_object("block", shape=b["shape"], position=np.array([0.5, 0.5]),
                     material=Elastic(E=1.0e5, nu=0.3, density=1000), velocity=[0, -1])
    j = d["emitters"]["jet"]
    scene.add_emitter("jet", position=j["position"], width=j["width"], direction=j["direction"], speed=j["speed"],
                      material={"type": "water"}, stop=0.1)
    from_builder, from_dict = scene.spec(), load_scene(d)
    a, b = from_builder.sample()[0], from_dict.sample()[0]
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.velocities, b.velocities)
    assert a.material == b.material and a.volume == b.volume
    assert from_builder.to_dict() == from_dict.to_dict()


def test_particle_sets_carry_exact_volume_rigid_velocity_and_colour():
    d = block_scene()
    d["objects"]["block"].update(angular_velocity=2.0, color="#123456", rotation=15)
    spec = load_scene(d)
    (ps,) = spec.sample()
    assert ps.volume == pytest.approx(0.04)
    r = ps.positions - ps.positions.mean(axis=0)
    expected = np.array([0.0, -1.0]) + 2.0 * np.stack([-r[:, 1], r[:, 0]], axis=1)
    assert np.allclose(ps.velocities, expected)
    assert ps.color == 0x123456
    assert spec.object_colors[0] == 0x123456 and len(spec.object_colors) == 2


def test_emitter_rate_from_volume_flux_and_default_flux():
    with pytest.warns(SceneWarning, match="the jet carries 0.2 x the volume"):
        spec = load_scene(block_scene(), sets={"emitters.jet.volume_flux": 0.02, "emitters.jet.ppc": 2})
    pv, rate = emitter_rates(spec.emitters["jet"], 2, spec.dx)
    assert pv == pytest.approx(spec.dx**2 / 2) and rate == pytest.approx(0.02 / pv)
    spec = load_scene(block_scene())
    pv, rate = emitter_rates(spec.emitters["jet"], 2, spec.dx)
    assert rate * pv == pytest.approx(2.0 * 0.05)  # speed x width: a jet at rest density
    with pytest.warns(SceneWarning, match="far from rest density"):
        spec = load_scene(block_scene(), sets={"emitters.jet.rate": 1234})
    assert emitter_rates(spec.emitters["jet"], 2, spec.dx)[1] == 1234


def test_build_gives_a_simulation_whose_masses_sum_to_rho_v():
    spec = load_scene(block_scene(), profile="quick", sets={"numerics.precision": "f32"})
    sim = spec.build(threads=2)
    assert sim.object_names == ["block", "jet"] and sim.object_kinds == ["elastic", "water"]
    assert sim.domain.n_grid == 16 and sim.walls.bottom.type == "sticky" and sim.walls.bottom.friction == 0.5
    assert sim.emitters[0].stop == pytest.approx(0.1)
    mass = sim.static_particle_data()["mass"]
    assert np.nansum(mass) == pytest.approx(1000 * 0.04, rel=1e-5)
    sim.advance(0.05)
    assert sim.n_active > sim.n_initial  # the jet emitted
    born = sim.n_active - sim.n_initial
    assert born == pytest.approx(emitter_rates(spec.emitters["jet"], 2, spec.dx)[1] * 0.05, abs=2)
    assert math.isfinite(sim.diagnostics()["total"])
