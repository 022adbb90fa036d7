"""Batched worlds (engine.batch): every world of a batch gives the bits it gives alone.

The worlds differ in everything a world owns (particle count, Young's modulus, gravity, walls, time step,
emitters, frame rate), and they step in the same launches: so a world's own sums must run over its own
particles in its own order and nothing of another world may enter them.
"""

import numpy as np
import pytest

from engine import (
    Batch,
    Domain,
    Elastic,
    Emitter,
    Numerics,
    ParticleSet,
    Simulation,
    SimulationDiverged,
    TimeStepping,
    Walls,
    Water,
    compiled_kernel_count,
)


def lattice(n, lo=(0.4, 0.3), size=0.2):
    g = [lo[d] + (np.arange(n) + 0.5) / n * size for d in range(2)]
    X, Y = np.meshgrid(*g, indexing="ij")
    return np.stack([X.ravel(), Y.ravel()], axis=1)


def block(n=14, E=1e4, v=(0.0, -1.0), gravity=(0.0, -9.81), walls="separate", attach=True, **kw):
    x = lattice(n)
    body = ParticleSet("block", x, Elastic(E=E, nu=0.3), volume=0.04, velocities=np.tile(v, (len(x), 1)))
    return Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32), [body], gravity=gravity,
                      walls=Walls.all(walls), attach=attach, **kw)


def record(events_or_frames):
    """(index, time, substeps, every diagnostic as a flat array) of each frame, and the error if any."""
    frames, err = [], None
    for f in events_or_frames:
        if isinstance(f, SimulationDiverged):
            err = (f.check, f.time, f.step, f.particle)
            continue
        frames.append((f.index, f.time, f.stats.substeps,
                       {k: np.asarray(v, dtype=float).ravel() for k, v in f.diagnostics.items()}))
    return frames, err


def run_alone(make, duration=0.1, fps=100):
    sim = make(True)
    frames, err = [], None
    it = sim.frames(duration, fps)
    while True:
        try:
            f = next(it)
        except StopIteration:
            break
        except SimulationDiverged as e:
            err = (e.check, e.time, e.step, e.particle)
            break
        frames.append(f)
    return record(frames)[0], err, sim.particles(("x", "v", "C", "F")), sim.step_count


def run_batch(makes, duration=0.1, fps=100):
    sims = [m(False) for m in makes]
    batch = Batch(sims)
    events = {i: [] for i in range(len(sims))}
    for i, ev in batch.frames(duration, fps):
        events[i].append(ev)
    out = []
    for i, sim in enumerate(sims):
        frames, err = record(events[i])
        out.append((frames, err, sim.particles(("x", "v", "C", "F")), sim.step_count))
    return out, batch


def assert_same(a, b):
    fa, ea, pa, na = a
    fb, eb, pb, nb = b
    assert ea == eb and na == nb and len(fa) == len(fb)
    for (ia, ta, sa, da), (ib, tb, sb, db) in zip(fa, fb, strict=True):
        assert (ia, ta, sa) == (ib, tb, sb)
        for k in da:
            assert np.array_equal(da[k], db[k], equal_nan=True), (ia, k)
    for k in pa:
        assert np.array_equal(pa[k], pb[k], equal_nan=True), k


WORLDS = [
    lambda attach: block(n=14, E=1e4, attach=attach),
    lambda attach: block(n=12, E=1e5, gravity=(0.0, -3.0), walls="sticky", attach=attach),
    lambda attach: block(n=13, E=3e4, v=(1.0, -2.0), attach=attach,
                         time=TimeStepping(fixed_dt=2e-4)),
]


def test_each_world_of_a_batch_gives_the_bits_it_gives_alone():
    batched, batch = run_batch(WORLDS)
    assert batch.solver.worlds == 4  # three worlds in a solver of four (powers of two)
    steps = []
    for make, got in zip(WORLDS, batched, strict=True):
        ref = run_alone(make)
        assert ref[1] is None and len(ref[0]) == 11
        assert_same(ref, got)
        steps.append(got[3])
    assert len(set(steps)) == 3  # each world took its own time steps (the others waited)


def test_a_diverging_world_leaves_the_batch_and_the_others_go_on():
    crushed = lambda attach: block(n=14, E=2e2, v=(0.0, -8.0), attach=attach)  # noqa: E731 - J -> 0
    makes = [WORLDS[0], crushed, WORLDS[1]]
    batched, _ = run_batch(makes)
    for make, got in zip(makes, batched, strict=True):
        assert_same(run_alone(make), got)
    assert batched[1][1] is not None and batched[1][1][0] == "j_range"  # named, at its own time and step
    assert batched[0][1] is None and batched[2][1] is None and len(batched[2][0]) == 11


def test_worlds_with_other_frame_rates_and_durations():
    sims = [block(attach=False), block(n=12, E=1e5, attach=False)]
    events = {0: [], 1: []}
    for i, ev in Batch(sims).frames([0.1, 0.06], [100, 50]):
        events[i].append(ev)
    for i, (make, duration, fps) in enumerate([(WORLDS[0], 0.1, 100), (lambda a: block(n=12, E=1e5, attach=a),
                                                                       0.06, 50)]):
        ref = run_alone(make, duration, fps)
        got = (*record(events[i]), sims[i].particles(("x", "v", "C", "F")), sims[i].step_count)
        assert_same(ref, got)


def jet(speed, attach):
    e = Emitter("jet", (0.3, 0.6), (0.6, -0.8), 0.05, speed, 4000.0, Water(), particle_volume=(1 / 64) ** 2 / 4,
                start=0.0, stop=0.08)
    return Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32), [], emitters=[e], attach=attach,
                      emitter_duration=0.1)


def test_emitters_fill_each_world_as_alone():
    makes = [lambda a: jet(1.5, a), lambda a: jet(3.0, a)]
    batched, _ = run_batch(makes)
    for make, got in zip(makes, batched, strict=True):
        ref = run_alone(make)
        assert_same(ref, got)
    assert np.isfinite(batched[1][2]["x"]).all(axis=1).sum() > 200  # the jet really emitted


def test_a_world_state_continues_alone():
    makes = [lambda a, E=E: block(n=34, E=E, attach=a) for E in (1e4, 3e4)]  # 1,156 particles: a pool bucket
    sims = [m(False) for m in makes]  # of 1,224 slots in world strides of 1,280
    batch = Batch(sims)
    assert batch.solver.stride != batch.solver.sz.capacity
    for _ in batch.frames(0.05, 100):
        pass
    alone_sim = makes[1](True)
    alone_sim.restore(sims[1].state())  # world 1's state, from the batch's pool, into a solver of its own
    sims[1].advance(0.08)  # the batched world stepped on by itself (the others wait)
    alone_sim.advance(0.08)
    for k, a in alone_sim.particles(("x", "v", "C", "F")).items():
        assert np.array_equal(a, sims[1].particles((k,))[k], equal_nan=True), k


def test_batch_rejects_what_cannot_share_a_solver():
    water = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32),
                       [ParticleSet("pool", lattice(10), Water(), volume=0.04)], attach=False)
    with pytest.raises(ValueError, match="different structures or size buckets"):
        Batch([block(attach=False), water])
    with pytest.raises(ValueError, match="attach=False"):
        Batch([block(attach=True)])
    with pytest.raises(ValueError, match="at least one"):
        Batch([])


def test_a_second_batch_of_the_structure_compiles_nothing():
    for _ in Batch([m(False) for m in WORLDS]).frames(0.02, 100):
        pass
    before = compiled_kernel_count()
    sims = [block(E=E, attach=False) for E in (2e4, 5e4, 8e4)]
    for _ in Batch(sims).frames(0.02, 100):
        pass
    assert compiled_kernel_count() == before


def test_atomic_scatter_batch_agrees_with_alone():
    """The GPU's scatter (atomic adds), here on the CPU: sums in the threads' order, so to round-off."""
    makes = [lambda a, E=E: block(E=E, attach=a, numerics=Numerics(scatter="atomic")) for E in (1e4, 1e5)]
    batched, _ = run_batch(makes, duration=0.05)
    for make, got in zip(makes, batched, strict=True):
        ref = run_alone(make, duration=0.05)
        assert ref[3] == pytest.approx(got[3], rel=0.02)
        np.testing.assert_allclose(got[2]["x"], ref[2]["x"], atol=1e-4)
