"""The CPU scatter's re-binning on the device (engine/scatter.py): every active particle in exactly one
slab, slabs along the axis of largest extent, each particle in the slab of its own P2G stencil base, and
the order within a slab by particle index (so the scatter's sums are deterministic)."""

import numpy as np

from engine import Domain, Elastic, Emitter, ParticleSet, Simulation, Water
from engine.scatter import SLAB_WIDTH


def block(lo, size, n, material, name):
    axes = [lo[d] + (np.arange(n[d]) + 0.5) / n[d] * size[d] for d in range(2)]
    x = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], axis=1)
    rng = np.random.default_rng(len(name))
    return ParticleSet(name=name, positions=x + rng.normal(0, 1e-3, x.shape), material=material,
                       volume=size[0] * size[1])


def check_binning(sim):
    s = sim.solver
    n = sim.n_active
    x = sim.particles(("x",))["x"][:n]
    order = s.order.to_numpy()[:n]
    start = s.slab_start.to_numpy()
    assert s.n_binned[None] == n
    assert sorted(order.tolist()) == list(range(n))  # a permutation of the active particles
    assert start[0] == 0 and start[-1] == n and np.all(np.diff(start) >= 0)
    axis = int(np.argmax(np.ptp(x, axis=0)))
    dom = sim.domain
    base = np.floor((x[:, axis] + dom.padding * dom.dx) / dom.dx - 0.5).astype(int)  # quadratic stencil
    for k in range(len(start) - 1):
        members = order[start[k]:start[k + 1]]
        assert np.all(np.diff(members) > 0)  # stable: by index within a slab
        assert np.all(base[members] // SLAB_WIDTH == k), f"slab {k} holds particles of other slabs"
    return axis


def test_rebin_sorts_particles_into_slabs_along_the_widest_axis():
    wide = [block((0.05, 0.05), (0.9, 0.2), (60, 12), Elastic(E=1e5), "plate"),
            block((0.3, 0.4), (0.2, 0.2), (12, 12), Elastic(E=2e5), "drop")]
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=64), wide)
    assert check_binning(sim) == 0
    tall = [block((0.05, 0.05), (0.2, 0.9), (12, 60), Elastic(E=1e5), "column")]
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=64), tall)
    assert check_binning(sim) == 1
    sim.advance(0.05)  # the particles moved; a fresh binning is again exact
    sim._rebin()
    assert check_binning(sim) == 1


def test_emitted_particles_are_binned_once_rebinned():
    jet = Emitter(name="jet", material=Water(), position=(0.5, 0.8), direction=(0.0, -1.0), width=0.1,
                  speed=2.0, rate=4000.0, particle_volume=(1.0 / 96) ** 2, stop=0.1)
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=48), [], emitters=[jet])
    sim.advance(0.05)
    assert sim.n_active > 50
    sim._rebin()
    check_binning(sim)
