"""Engine behaviour against exact answers: free fall, conservation, stability, mass models."""

import numpy as np
import pytest

from engine import (
    Domain,
    Elastic,
    ParticleSet,
    Simulation,
    SimulationDiverged,
    TimeStepping,
    Walls,
    Water,
)


def grid_block(lo, size, n, dim=2):
    """n^dim particles on a regular lattice filling the box [lo, lo + size]."""
    axes = [lo[d] + (np.arange(n) + 0.5) / n * size[d] for d in range(dim)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def block(E=1e5, n=16, lo=(0.4, 0.5), size=(0.2, 0.2), velocity=(0.0, 0.0), density=1000.0):
    pos = grid_block(lo, size, n)
    return ParticleSet("block", pos, Elastic(E=E, nu=0.3, density=density), volume=size[0] * size[1],
                       velocities=np.asarray(velocity))


def test_free_fall_matches_the_discrete_solution():
    dt, g, v0 = 1e-3, -9.81, np.array([0.3, 1.0])
    obj = block(velocity=v0)
    x0 = obj.positions.copy()
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32), [obj], time=TimeStepping(fixed_dt=dt),
                     gravity=(0.0, g))
    sim.advance(0.2)
    t = sim.t
    assert sim.step_count == 200
    expected = x0 + v0 * t + 0.5 * np.array([0.0, g]) * t * (t + dt)
    x = sim.particles(("x",))["x"]
    assert np.abs(x - expected).max() < 2e-5  # f32 positions after 200 steps


def test_mass_and_momentum_in_free_flight():
    obj = block(velocity=(0.5, 0.2))
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32), [obj], gravity=(0.0, -9.81))
    d0 = sim.diagnostics()
    M = 1000.0 * 0.04
    assert d0["mass"] == pytest.approx(M, rel=1e-6)
    sim.advance(0.15)
    d1 = sim.diagnostics()
    assert d1["mass"] == pytest.approx(M, rel=1e-6)
    np.testing.assert_allclose(d1["momentum"], d0["momentum"] + np.array([0.0, -9.81]) * M * sim.t, rtol=1e-4)
    # a body in free flight does not deform: no strain energy appears
    assert d1["elastic"] < 1e-6 * d1["kinetic"]


@pytest.mark.parametrize("model,expected", [("consistent", 1000.0 * 0.04), ("legacy", 256 * (0.5 / 32) ** 2 * 1000)])
def test_mass_models_give_the_expected_total_mass(model, expected):
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32), [block()], mass_model=model)
    assert sim.diagnostics()["mass"] == pytest.approx(expected, rel=1e-6)


def drop(E, **time):
    """A stiff elastic block dropped from 0.1 m onto a separating floor."""
    obj = block(E=E, n=12, lo=(0.4, 0.1), size=(0.2, 0.1))
    return Simulation(Domain(dim=2, size=(1.0, 0.5), n_grid=40), [obj], walls=Walls.all("separate"),
                      time=TimeStepping(**time))


def test_stiff_drop_completes_with_adaptive_dt_and_bounded_energy():
    sim = drop(1e7)
    e0 = sim.initial_diagnostics["total"]
    totals, com_y, substeps = [], [], 0
    for frame in sim.frames(duration=0.3, fps=100):
        totals.append(frame.diagnostics["total"])
        com_y.append(frame.diagnostics["object_com"][0, 1])
        substeps += frame.stats.substeps
        assert frame.stats.cfl_wave <= 0.4 + 1e-6
    assert np.isfinite(totals).all()
    assert max(totals) <= e0 * 1.02  # energy never rises above its start (no external work but gravity)
    # the block reached the floor (centre of mass at about half its height, 0.05 m, within the 1.5 dx reach
    # of the grid contact) and bounced off it
    lowest = int(np.argmin(com_y))
    assert 0.04 < com_y[lowest] < 0.05 + 1.5 * sim.domain.dx
    assert max(com_y[lowest:]) > com_y[lowest] + 0.02
    c = (1e7 * 0.7 / (1.3 * 0.4) / 1000.0) ** 0.5
    assert substeps >= 0.25 * c / (0.4 * sim.domain.dx)  # dt followed the sound speed


def test_oversized_fixed_dt_raises_simulation_diverged():
    sim = drop(1e7)
    c = (1e7 * 0.7 / (1.3 * 0.4) / 1000.0) ** 0.5
    dt_cfl = sim.domain.dx / c
    sim2 = drop(1e7, fixed_dt=10 * dt_cfl)
    with pytest.raises(SimulationDiverged) as info:
        for _ in sim2.frames(duration=0.25, fps=40):
            pass
    err = info.value
    assert err.check in {"non_finite", "j_range", "outside_domain", "cfl", "energy"}
    assert err.time > 0 and err.step > 0 and err.particle >= 0
    assert err.cfl["cfl_wave"] > 1.0
    assert err.check in str(err)
    del sim


def test_water_column_conserves_mass_and_stays_finite():
    pos = grid_block((0.05, 0.05), (0.3, 0.4), 24)
    water = ParticleSet("water", pos, Water(bulk_modulus=1e5), volume=0.12)
    sim = Simulation(Domain(dim=2, size=(1.0, 0.6), n_grid=32), [water])
    for frame in sim.frames(duration=0.3, fps=20):
        pass
    d = frame.diagnostics
    assert d["mass"] == pytest.approx(120.0, rel=1e-5)
    assert d["total"] < sim.initial_diagnostics["total"]
    assert 0.5 < d["min_J"] and d["max_J"] < 1.5  # weakly compressible: density stays near rest
    # the column has spread out along the floor
    assert d["object_bbox_max"][0, 0] > 0.6


def test_lock_free_scatter_matches_atomic_scatter():
    """The binned, colored P2G must give the same answer as plain atomic adds (up to float rounding)."""
    from engine import Numerics

    results = []
    for scatter in ("colored", "atomic"):
        rng = np.random.default_rng(3)
        pos = rng.random((600, 2)) * 0.3 + 0.2
        objs = [ParticleSet("jelly", pos, Elastic(E=2e4, nu=0.3), volume=0.09, velocities=np.array([2.0, -1.0]))]
        sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=48), objs, numerics=Numerics(scatter=scatter))
        sim.advance(0.2)  # long enough to re-bin several times as the body crosses slabs
        results.append(sim.particles(("x",))["x"])
    assert np.abs(results[0] - results[1]).max() < 1e-4
