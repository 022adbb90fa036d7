"""The CPU scatter's re-binning on the device (engine/scatter.py, engine/slabs.py): every active particle in
exactly one slab, slabs along the axis of largest extent in 2D and columns across the two widest in 3D, each
particle in the slab of its own P2G stencil base, no two slabs of one colour writing the same grid node
even after the travel the re-binning test allows, the particles themselves moved into slab order (each
slot's pid names its particle) and the order within a slab that of the slots before (so the scatter's sums
are deterministic), with the state a reader sees, in particle order, unchanged by the move."""

import numpy as np
import pytest

from engine import Domain, Elastic, Emitter, ParticleSet, Simulation, TimeStepping, Water

KEEP = 2**31 - 1  # a reorder_min no pool reaches: the slots stay


def block(lo, size, n, material, name):
    axes = [lo[d] + (np.arange(n[d]) + 0.5) / n[d] * size[d] for d in range(len(lo))]
    x = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], axis=1)
    rng = np.random.default_rng(len(name))
    return ParticleSet(name=name, positions=x + rng.normal(0, 1e-3, x.shape), material=material,
                       volume=float(np.prod(size)))


def check_colours(slabs, axes, base, keys):
    """Two slabs of one colour never reach the same grid node: along some slab axis their particles' stencils
    (grown by the cells a particle may travel before the next re-binning) lie apart."""
    from engine.slabs import slab_budget

    reach = slab_budget(slabs.dim, 3)
    span = {}
    for k in np.unique(keys):
        b = base[keys == k][:, [a for a in axes if a >= 0]]  # (the axes cut)
        span[int(k)] = (b.min(axis=0) - reach, b.max(axis=0) + 2 + reach)  # nodes [lo, hi] along each axis

    def colour(k):
        digits = [(k // slabs.per_axis ** (len(axes) - 1 - i)) % slabs.per_axis for i in range(len(axes))]
        return tuple(d % 2 for d in digits)

    same_colour = 0
    for k1, (lo1, hi1) in span.items():
        for k2, (lo2, hi2) in span.items():
            if k1 < k2 and colour(k1) == colour(k2):
                same_colour += 1
                assert np.any((hi1 < lo2) | (hi2 < lo1)), f"slabs {k1} and {k2} of one colour meet"
    return same_colour


def rebin_and_check(sim):
    """Re-bin `sim` and check the binning; returns the slab axes, the widest first, and how many pairs of
    slabs of one colour were checked apart."""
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
    slabs = s.scatter.slabs
    span = np.ptp(x, axis=0)
    axes = sorted(range(x.shape[1]), key=lambda d: (-span[d], d))[:slabs.axes]  # the widest (ties: the lower)
    if s.scatter.cut[None] == 0:
        axes[1:] = [-1] * (len(axes) - 1)  # only the widest cut
    assert s.scatter.axis.to_numpy()[0].tolist() == axes
    dom = sim.domain
    base = np.floor((x + dom.padding * dom.dx) / dom.dx - 0.5).astype(int)  # quadratic stencil
    keys = np.zeros(n, int)
    for a in axes:  # the widest axis's digit the most significant (an axis not cut: digit 0)
        keys = keys * slabs.per_axis + (base[:, a] // slabs.width if a >= 0 else 0)
    order = s.order.to_numpy()[:n]
    assert sorted(order.tolist()) == list(range(n))
    assert len(start) == slabs.n + 1
    for k in range(len(start) - 1):
        members = order[start[k]:start[k + 1]]  # the slots of slab k (moved: start[k], start[k] + 1, ...)
        assert np.all(np.diff(slot_before[pid[members]]) > 0)  # stable: in the order of the slots before
        assert np.all(keys[members] == k), f"slab {k} holds particles of other slabs"
    pairs = check_colours(slabs, axes, base, keys)
    after = sim.particles(("x", "v", "C", "F"))
    for name, a in seen.items():  # a reader sees the same particles in the same order
        assert np.array_equal(a, after[name], equal_nan=True), name
    for name, a in static.items():
        assert np.array_equal(a, sim.static_particle_data()[name], equal_nan=True), name
    return tuple(axes), pairs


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
    assert rebin_and_check(sim)[0] == (0,)
    moved = not np.array_equal(sim.solver.pid.to_numpy()[:sim.n_active], np.arange(sim.n_active))
    assert moved == move
    tall = [block((0.05, 0.05), (0.2, 0.9), (12, 60), Elastic(E=1e5), "column")]
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=64), tall)
    sim.solver.scatter.reorder_min[None] = 0 if move else KEEP
    assert rebin_and_check(sim)[0] == (1,)
    sim.advance(0.05)  # the particles moved; a fresh binning is again exact
    assert rebin_and_check(sim)[0] == (1,)


def test_3d_bins_columns_across_the_two_widest_axes(unmoved_build):
    """A compact 3D body spans few slabs along one axis (too few to share between threads): 3D cuts columns
    across the two widest axes, in four colours."""
    plate = [block((0.1, 0.1, 0.15), (0.8, 0.2, 0.7), (16, 4, 14), Elastic(E=1e4, nu=0.3), "plate")]  # x, then z
    sim = Simulation(Domain(dim=3, size=(1.0, 1.0, 1.0), n_grid=16), plate,  # (test_engine_features' kernels)
                     time=TimeStepping(fixed_dt=2e-3))
    assert sim.solver.scatter.slabs.n_colours == 4
    axes, pairs = rebin_and_check(sim)
    assert axes == (0, 2) and pairs > 10  # (4 x 4 columns: several of each colour)
    sim.solver.scatter.reorder_min[None] = 0
    sim.advance(0.04)  # falling and moved into slab order
    assert rebin_and_check(sim)[0] == (0, 2)
    sim.solver.scatter.cut[None] = 0  # slabs along the widest axis only (benchmarks/slab_columns.py)
    assert rebin_and_check(sim)[0] == (0, -1)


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
