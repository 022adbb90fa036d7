"""The CPU scatter's re-binning on the device (engine/scatter.py): every active particle in exactly one
slab, slabs along the axis of largest extent, each particle in the slab of its own P2G stencil base, the
particles themselves moved into slab order (each slot's pid names its particle) and the order within a
slab that of the slots before (so the scatter's sums are deterministic), with the state a reader sees,
in particle order, unchanged by the move."""

import numpy as np
import pytest

from engine import Domain, Elastic, Emitter, ParticleSet, Simulation, Water

KEEP = 2**31 - 1  # a reorder_min no pool reaches: the slots stay


def block(lo, size, n, material, name):
    axes = [lo[d] + (np.arange(n[d]) + 0.5) / n[d] * size[d] for d in range(2)]
    x = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], axis=1)
    rng = np.random.default_rng(len(name))
    return ParticleSet(name=name, positions=x + rng.normal(0, 1e-3, x.shape), material=material,
                       volume=size[0] * size[1])


def rebin_and_check(sim):
    """Re-bin `sim` and check the binning; returns the slab axis."""
    s = sim.solver
    n = sim.n_active
    seen = sim.particles(("x", "v", "C", "F"))
    static = sim.static_particle_data()
    slot_before = np.empty(n, int)
    slot_before[s.pid.to_numpy()[:n]] = np.arange(n)  # each particle's slot before this binning
    sim._rebin()
    pid = s.pid.to_numpy()[:n]
    x = s.x.to_numpy()[:n]  # the pool, slot by slot
    start = s.slab_start.to_numpy()[0]
    assert s.n_binned[0] == n
    assert sorted(pid.tolist()) == list(range(n))  # the slots hold every active particle once
    assert start[0] == 0 and start[-1] == n and np.all(np.diff(start) >= 0)
    axis = int(np.argmax(np.ptp(x, axis=0)))
    dom = sim.domain
    base = np.floor((x[:, axis] + dom.padding * dom.dx) / dom.dx - 0.5).astype(int)  # quadratic stencil
    order = s.order.to_numpy()[:n]
    assert sorted(order.tolist()) == list(range(n))
    for k in range(len(start) - 1):
        members = order[start[k]:start[k + 1]]  # the slots of slab k (moved: start[k], start[k] + 1, ...)
        assert np.all(np.diff(slot_before[pid[members]]) > 0)  # stable: in the order of the slots before
        assert np.all(base[members] // s.scatter.width == k), f"slab {k} holds particles of other slabs"
    after = sim.particles(("x", "v", "C", "F"))
    for name, a in seen.items():  # a reader sees the same particles in the same order
        assert np.array_equal(a, after[name], equal_nan=True), name
    for name, a in static.items():
        assert np.array_equal(a, sim.static_particle_data()[name], equal_nan=True), name
    return axis


@pytest.fixture
def unmoved_build(monkeypatch):
    """Simulations built in this test keep their slots in the build's binning (every later binning then
    moves them or not as the test sets `reorder_min`)."""
    monkeypatch.setattr("engine.upload.REORDER_MIN", KEEP)


@pytest.mark.parametrize("move", [False, True])
def test_rebin_sorts_particles_into_slabs_along_the_widest_axis(move, unmoved_build):
    """Pools under `reorder_min` keep their slots (P2G reads them through `order`); from it on (every pool by
    default) the particles are moved into slab order."""
    wide = [block((0.05, 0.05), (0.9, 0.2), (60, 12), Elastic(E=1e5), "plate"),
            block((0.3, 0.4), (0.2, 0.2), (12, 12), Elastic(E=2e5), "drop")]
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=64), wide)
    sim.solver.scatter.reorder_min[None] = 0 if move else KEEP
    assert rebin_and_check(sim) == 0
    moved = not np.array_equal(sim.solver.pid.to_numpy()[:sim.n_active], np.arange(sim.n_active))
    assert moved == move
    tall = [block((0.05, 0.05), (0.2, 0.9), (12, 60), Elastic(E=1e5), "column")]
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=64), tall)
    sim.solver.scatter.reorder_min[None] = 0 if move else KEEP
    assert rebin_and_check(sim) == 1
    sim.advance(0.05)  # the particles moved; a fresh binning is again exact
    assert rebin_and_check(sim) == 1


def test_moving_the_particles_changes_no_answer_beyond_round_off(unmoved_build):
    def run(move):
        sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=64),  # tall: slabs along y, particles x-major
                         [block((0.05, 0.05), (0.2, 0.9), (12, 60), Elastic(E=1e5), "column")])
        sim.solver.scatter.reorder_min[None] = 0 if move else KEEP
        sim._rebin()
        n = sim.n_active
        assert np.array_equal(sim.solver.pid.to_numpy()[:n], np.arange(n)) != move  # really moved (or not)
        sim.advance(0.1)
        return sim.particles(("x", "v")), sim.diagnostics()

    (p0, d0), (p1, d1) = run(False), run(True)
    np.testing.assert_allclose(p1["x"], p0["x"], rtol=0, atol=1e-5)
    np.testing.assert_allclose(d1["total"], d0["total"], rtol=1e-4)


def test_emitted_particles_are_binned_once_rebinned():
    jet = Emitter(name="jet", material=Water(), position=(0.5, 0.8), direction=(0.0, -1.0), width=0.1,
                  speed=2.0, rate=4000.0, particle_volume=(1.0 / 96) ** 2, stop=0.1)
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=48), [], emitters=[jet])
    sim.advance(0.05)
    assert sim.n_active > 50
    sim.solver.scatter.reorder_min[None] = 0  # emitted particles moved too
    rebin_and_check(sim)
    assert np.all(np.diff(sim.static_particle_data()["birth"][:sim.n_active]) >= 0)  # particles in birth order


def test_static_particle_data_is_each_slots_fields_in_particle_order():
    """The one-kernel read of kind, object, mass, volume and birth time (engine.readout) against the fields
    read slot by slot: row pid[q] holds slot q's values for the active particles (moved by the binning),
    row q past them (the unborn particles, mass and birth NaN)."""
    jet = Emitter(name="jet", material=Water(), position=(0.5, 0.8), direction=(0.0, -1.0), width=0.1,
                  speed=2.0, rate=4000.0, particle_volume=(1.0 / 96) ** 2, stop=0.1)
    jelly = block((0.4, 0.55), (0.2, 0.1), (8, 4), Elastic(E=1e4), "jelly")  # above the pool: slab order
    pool = block((0.4, 0.1), (0.2, 0.1), (8, 4), Water(), "pool")  # (along y) puts the pool's particles first
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=48), [jelly, pool], emitters=[jet])
    sim.solver.scatter.reorder_min[None] = 0  # every particle moved into slab order
    sim.advance(0.03)
    sim._rebin()  # the emitted particles too
    s, n, cap = sim.solver, sim.n_active, sim.capacity
    assert jelly.n + pool.n < n < cap  # objects, emitted particles and unborn ones
    pid = s.pid.to_numpy()[:n]
    obj = s.obj.to_numpy()[:n]
    assert np.any(obj[pid] != obj)  # particles moved between slots of other objects
    got = sim.static_particle_data()
    for key, name in (("kind", "kind"), ("object", "obj"), ("mass", "mass"), ("volume", "vol"), ("birth", "birth")):
        slots = getattr(s, name).to_numpy()[:cap].astype(got[key].dtype)
        want = slots.copy()
        want[pid] = slots[:n]
        if key in ("mass", "birth"):
            want[n:] = np.nan
        assert got[key].shape == (cap,) and np.array_equal(got[key], want, equal_nan=True), key
    assert set(got["object"][:n].tolist()) == {0, 1, 2} and np.all(got["birth"][:jelly.n + pool.n] == 0.0)


def test_scratch_rounds_move_each_field_once_with_no_scratch_twice_in_a_round():
    """The re-binning moves fields in rounds, one gather loop each: two fields sharing a scratch in one round
    would overwrite each other's gathered values."""
    from engine.scatter import scratch_rounds

    a, b, c = object(), object(), object()  # three scratches
    fields = [object() for _ in range(7)]
    pairs = list(zip(fields, [a, a, b, a, c, b, a], strict=True))
    rounds = scratch_rounds(pairs)
    assert sorted(q for r in rounds for q in r) == list(range(7))
    for r in rounds:
        scratches = [id(pairs[q][1]) for q in r]
        assert len(scratches) == len(set(scratches))
    assert len(rounds) == 4  # scratch a is shared by four fields: four rounds, not seven
