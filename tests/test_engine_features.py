"""Walls, numerics options, emitters, 3D, determinism and angular momentum."""

import numpy as np
import pytest

from engine import (
    Domain,
    Elastic,
    Emitter,
    Numerics,
    ParticleSet,
    Simulation,
    TimeStepping,
    Wall,
    Walls,
    Water,
)


def lattice(lo, size, n):
    axes = [lo[d] + (np.arange(n) + 0.5) / n * size[d] for d in range(len(lo))]
    return np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], axis=1)


def test_friction_decelerates_a_sliding_block_at_mu_g():
    """A stiff block sliding on a floor with Coulomb friction mu loses speed at mu g."""
    mu, v0 = 0.3, 2.0
    pos = lattice((0.1, 0.0), (0.2, 0.05), 16)[::1]
    pos[:, 1] += 0.5 * 0.05 / 16  # resting on the floor
    obj = ParticleSet("slider", pos, Elastic(E=5e5, nu=0.3), volume=0.2 * 0.05, velocities=np.array([v0, 0.0]))
    walls = Walls(bottom=Wall("separate", friction=mu))
    sim = Simulation(Domain(dim=2, size=(1.0, 0.5), n_grid=64), [obj], walls=walls)
    sim.advance(0.05)  # settle the contact
    u0, t0 = sim.diagnostics()["object_velocity"][0, 0], sim.t
    sim.advance(0.35)
    u1 = sim.diagnostics()["object_velocity"][0, 0]
    decel = (u0 - u1) / (sim.t - t0)
    assert decel == pytest.approx(mu * 9.81, rel=0.15)


def slide(wall, v0=1.0):
    pos = lattice((0.1, 0.0), (0.2, 0.05), 16)
    pos[:, 1] += 0.5 * 0.05 / 16
    obj = ParticleSet("slider", pos, Elastic(E=5e5, nu=0.3), volume=0.2 * 0.05, velocities=np.array([v0, 0.0]))
    sim = Simulation(Domain(dim=2, size=(1.0, 0.5), n_grid=64), [obj], walls=Walls(bottom=Wall(wall)))
    sim.advance(0.2)
    return sim.diagnostics()["object_velocity"][0, 0]


def test_slip_floor_keeps_tangential_speed_and_sticky_floor_stops_it():
    assert slide("slip") == pytest.approx(1.0, abs=0.05)
    assert slide("separate") == pytest.approx(1.0, abs=0.05)
    assert abs(slide("sticky")) < 0.5  # the held contact layer drags the block to a stop


def test_separate_floor_lets_a_dropped_block_rebound():
    pos = lattice((0.4, 0.1), (0.2, 0.1), 12)
    obj = ParticleSet("b", pos, Elastic(E=2e5, nu=0.3), volume=0.02)
    sim = Simulation(Domain(dim=2, size=(1.0, 0.5), n_grid=40), [obj], walls=Walls(bottom=Wall("separate")))
    vy = [f.diagnostics["object_velocity"][0, 1] for f in sim.frames(0.3, 100)]
    impact = -min(vy)
    # fell 0.1 m, less the reach of the grid contact: the face node feels the body 1.5 dx before it arrives
    reach = 1.5 * sim.domain.dx
    assert (2 * 9.81 * (0.1 - reach)) ** 0.5 < impact < 1.02 * (2 * 9.81 * 0.1) ** 0.5
    assert max(vy[int(np.argmin(vy)):]) > 0.5 * impact  # and came back up


@pytest.mark.parametrize("kernel,transfer", [("cubic", "apic"), ("quadratic", "pic"), ("quadratic", "flip")])
def test_numerics_options_run_and_conserve_mass(kernel, transfer):
    pos = lattice((0.3, 0.3), (0.2, 0.2), 12)
    obj = ParticleSet("j", pos, Elastic(E=1e4, nu=0.3), volume=0.04, velocities=np.array([0.5, 0.0]))
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32), [obj],
                     numerics=Numerics(kernel=kernel, transfer=transfer))
    for frame in sim.frames(0.2, 20):
        assert np.isfinite(frame.diagnostics["total"])
    assert frame.diagnostics["mass"] == pytest.approx(40.0, rel=1e-5)


def spinning_disk(transfer):
    pos = lattice((0.3, 0.3), (0.4, 0.4), 28)
    r = pos - 0.5
    pos = pos[np.hypot(r[:, 0], r[:, 1]) < 0.2]
    r = pos - 0.5
    omega = 2.0
    vel = omega * np.stack([-r[:, 1], r[:, 0]], axis=1)
    obj = ParticleSet("disk", pos, Elastic(E=1e5, nu=0.3), volume=np.pi * 0.04, velocities=vel)
    return Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32), [obj], gravity=(0.0, 0.0),
                      numerics=Numerics(transfer=transfer))


def test_apic_conserves_angular_momentum_and_pic_does_not():
    drift = {}
    for transfer in ("apic", "pic"):
        sim = spinning_disk(transfer)
        L0 = sim.diagnostics()["angular_momentum"]
        sim.advance(0.5)
        drift[transfer] = abs(sim.diagnostics()["angular_momentum"] / L0 - 1)
    assert drift["apic"] < 1e-3
    assert drift["pic"] > 0.1  # PIC's velocity averaging kills the rotation


def test_emitter_activates_pool_particles_without_reallocation():
    jet = Emitter("jet", position=(0.5, 0.1), direction=(0.0, 1.0), width=0.05, speed=2.0, rate=2000.0,
                  material=Water(), particle_volume=(1 / 64 / 2) ** 2, start=0.05, stop=0.25)
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32), [], emitters=[jet])
    pool = sim.capacity
    fields_before = sim.solver.x
    for _ in sim.frames(0.3, 20):
        pass
    assert sim.solver.x is fields_before and sim.capacity == pool
    assert sim.n_active == pytest.approx(2000 * 0.2, abs=2)
    birth = sim.static_particle_data()["birth"]
    born = birth[: sim.n_active]
    assert born.min() >= 0.05 - 1e-9 and born.max() <= 0.25
    assert np.isnan(birth[sim.n_active:]).all()
    assert sim.diagnostics()["mass"] == pytest.approx(sim.n_active * 1000 * jet.particle_volume, rel=1e-4)


def test_3d_block_falls_and_conserves_mass():
    pos = lattice((0.4, 0.4, 0.4), (0.2, 0.2, 0.2), 10)
    obj = ParticleSet("cube", pos, Elastic(E=1e4, nu=0.3), volume=0.008)
    sim = Simulation(Domain(dim=3, size=(1.0, 1.0, 1.0), n_grid=16), [obj], time=TimeStepping(fixed_dt=2e-3))
    sim.advance(0.1)
    d = sim.diagnostics()
    assert d["mass"] == pytest.approx(8.0, rel=1e-5)
    assert d["momentum"][1] == pytest.approx(-9.81 * 8.0 * sim.t, rel=1e-3)


def test_same_inputs_give_the_same_result():
    runs = []
    for _ in range(2):
        pos = np.random.default_rng(7).random((500, 2)) * 0.3 + 0.2
        sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32),
                         [ParticleSet("w", pos, Water(), volume=0.09)])
        sim.advance(0.2)
        runs.append(sim.particles(("x",))["x"])
    np.testing.assert_allclose(runs[0], runs[1], atol=1e-6)


def test_stress_output_is_zero_at_rest_and_grows_under_load():
    pos = lattice((0.4, 0.0), (0.2, 0.2), 16)
    obj = ParticleSet("column", pos, Elastic(E=1e5, nu=0.3), volume=0.04)
    sim = Simulation(Domain(dim=2, size=(1.0, 0.5), n_grid=40), [obj])
    assert np.nanmax(sim.particles(("stress",))["stress"]) < 1e-3
    sim.advance(0.3)
    stress = sim.particles(("stress",))["stress"][: sim.n_active]
    # the column carries its weight: the order of magnitude of rho g H at the base
    assert 0.2 * 1000 * 9.81 * 0.2 < stress.max() < 5 * 1000 * 9.81 * 0.2
