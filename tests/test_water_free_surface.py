"""Water without tension (the free-surface model) and the hydrostatic initial state of a pool."""

import numpy as np
import pytest

from engine import Domain, ParticleSet, Simulation, Water
from experiments.errors import ConfigError
from experiments.scene import load_scene


def expanding_disk(tension):
    """A water disk in zero gravity with a uniform expansion rate v = k (x - c)."""
    axes = (np.arange(24) + 0.5) / 24 * 0.3 + 0.35
    pos = np.stack([m.ravel() for m in np.meshgrid(axes, axes, indexing="ij")], axis=1)
    pos = pos[np.hypot(pos[:, 0] - 0.5, pos[:, 1] - 0.5) < 0.15]
    water = ParticleSet("drop", pos, Water(bulk_modulus=1e4, tension=tension), volume=np.pi * 0.15**2,
                        velocities=0.5 * (pos - 0.5))
    return Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32), [water], gravity=(0.0, 0.0))


def test_water_without_tension_does_not_pull_back_when_stretched():
    ends = {}
    for tension in (True, False):
        sim = expanding_disk(tension)
        k0 = sim.diagnostics()["kinetic"]
        d = [f.diagnostics for f in sim.frames(0.2, 20)]
        ends[tension] = min(x["kinetic"] for x in d) / k0, max(x["max_J"] for x in d)
    # with tension the stretched drop pulls back (J > 1 gives a restoring pressure): it stops and recoils
    assert ends[True][1] > 1.01 and ends[True][0] < 0.2
    # without it J never exceeds 1 and the spray keeps its kinetic energy (measured 0.96 of the start)
    assert ends[False][1] <= 1.0 + 1e-6 and ends[False][0] > 0.9


def pool(hydrostatic, n_grid=32, H=0.4):
    return load_scene({
        "name": "pool", "domain": {"dim": 2, "size": [1.0, 0.5], "n_grid": n_grid}, "gravity": [0.0, -9.81],
        "walls": {"default": {"type": "separate"}}, "time": {"duration": 1.0, "fps": 10},
        "objects": {"pool": {"shape": {"type": "box", "size": [1.0, H]}, "position": [0.5, H / 2],
                             "sampling": {"ppc": 4, "seed": 1}, "hydrostatic": hydrostatic,
                             "material": {"type": "water", "bulk_modulus": 1e6}}}})


def test_hydrostatic_pool_starts_at_the_pressure_of_its_weight():
    spec = pool(True)
    (water,) = spec.sample()
    depth = 0.4 - water.positions[:, 1]
    p = 1e6 * (1.0 - water.J)  # pressure K (1 - J)
    # p = rho g d to first order in rho g d / K (exactly: J^2 = 1 - 2 rho g d / K)
    np.testing.assert_allclose(p, 1000 * 9.81 * depth, rtol=2e-3, atol=1.0)
    sim = spec.build()
    # the particle masses hold rho0 times the uncompressed volume
    assert sim.diagnostics()["mass"] == pytest.approx(1000 * np.sum(0.4 / water.n / water.J), rel=1e-5)


def test_hydrostatic_pool_stays_closer_to_rest():
    speeds = {}
    for hydrostatic in (False, True):
        sim = pool(hydrostatic).build()
        for frame in sim.frames(1.0, 10):
            pass
        speeds[hydrostatic] = frame.diagnostics["max_speed"] / (9.81 * 0.4) ** 0.5
    # measured 1.9e-2 without and 8e-3 with the initial state at n_grid 32 (the rest is the missing wall
    # reaction on the first interior node of the B-spline grid)
    assert speeds[True] < 0.5 * speeds[False]
    assert speeds[True] < 1.2e-2


def test_hydrostatic_needs_water():
    bad = {"name": "x", "domain": {"dim": 2, "size": [1.0, 1.0], "n_grid": 16},
           "objects": {"b": {"shape": {"type": "box", "size": [0.2, 0.2]}, "position": [0.5, 0.5],
                             "hydrostatic": True, "material": {"type": "elastic"}}}}
    with pytest.raises(ConfigError, match="hydrostatic: needs a water material"):
        load_scene(bad)
