"""The per-frame checks (engine.diagnostics) name the lowest-index particle holding a NaN or Inf, whichever of
x, v, C or F holds it, in the frame-end kernel and in the every-few-substeps checks, and leave the
diagnostics of the finite particles as they were.

Where J is det F (an elastic-only scene), the frame pass leaves F's entries to the check of det F; with
water beside it (J kept apart for the water) F is checked entry by entry. Both are covered here. The state
is edited between substeps and checked without stepping, so the bad value has not spread to neighbours."""

import numpy as np
import pytest

from engine import Domain, Elastic, ParticleSet, Simulation, SimulationDiverged, StepStats, Water
from engine.readout import diagnostics_row


def lattice(lo, size, n):
    axes = [lo[d] + (np.arange(n) + 0.5) / n * size[d] for d in range(2)]
    return np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], axis=1)


def scene(mixed: bool) -> Simulation:
    objs = [ParticleSet("block", lattice((0.2, 0.3), (0.2, 0.2), 12), Elastic(E=1e5, nu=0.3, density=1000.0),
                        volume=0.04)]
    if mixed:
        objs.append(ParticleSet("pool", lattice((0.55, 0.05), (0.3, 0.2), 12), Water(bulk_modulus=1e5),
                                volume=0.06))
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32), objs, gravity=(0.0, -9.81))
    sim.advance(0.01)  # a few substeps: particles moved and re-binned (slot != particle index)
    return sim


def end_frame(sim: Simulation):
    """The frame-end kernel on the current state, then its results read back as `frames` does: the frame's
    diagnostics, or SimulationDiverged."""
    stats = StepStats()
    sim._end_frame(0, stats)
    return next(sim._drain([(1, sim.t, sim.step_count, stats, 0.0)])).diagnostics


def poison(sim: Simulation, particle: int, field: str, index: tuple, value: float) -> None:
    st = sim.state()
    slot = int(np.flatnonzero(st["field.pid"] == particle)[0])
    st[f"field.{field}"][(slot, *index)] = value
    sim.restore(st)


@pytest.mark.parametrize("mixed", [False, True], ids=["elastic", "elastic+water"])
def test_every_field_entry_is_checked_and_the_lowest_bad_particle_named(mixed):
    sim = scene(mixed)
    clean = end_frame(sim)
    assert np.isfinite(clean["total"])
    first_water = 144  # the pool's particles follow the block's 12 x 12
    cases = [("F", (0, 1), np.nan), ("F", (1, 1), np.inf), ("F", (0, 0), -np.inf), ("C", (1, 0), np.nan),
             ("v", (0,), np.inf), ("x", (1,), np.nan)]
    if mixed:
        cases += [("F", (1, 0), np.nan), ("F", (0, 0), np.inf)]  # on water particles: J is not det F there
    for k, (field, index, value) in enumerate(cases):
        good = sim.state()
        particles = [37 + k, 90 + k] if k < 6 else [first_water + 5 + k, first_water + 40 + k]
        for p in particles:
            poison(sim, p, field, index, value)
        with pytest.raises(SimulationDiverged) as frame_err:
            end_frame(sim)
        with pytest.raises(SimulationDiverged) as check_err:
            sim._check(StepStats())
        for err in (frame_err.value, check_err.value):
            assert (err.check, err.particle) == ("non_finite", min(particles)), (field, index, value, err)
            assert "2 particles with NaN/Inf" in str(err)
        sim.restore(good)
    again = end_frame(sim)
    for key in ("kinetic", "elastic", "gravitational", "mass", "max_speed"):
        assert again[key] == clean[key]


def test_a_bad_particle_leaves_the_bounding_box_and_speed_of_the_others():
    sim = scene(mixed=False)
    clean = end_frame(sim)
    poison(sim, 50, "x", (0,), np.nan)  # an inner particle of the block's lattice
    poison(sim, 50, "v", (1,), np.nan)
    sim._end_frame(0, StepStats())  # the kernel's row, read without the checks (which fail)
    row = sim.solver.frame.rows(sim.world, 0, 1)
    diag = diagnostics_row(sim._columns(row[:, :sim.solver.n_diag_out]), 0)
    for key in ("object_bbox_min", "object_bbox_max"):
        np.testing.assert_array_equal(diag[key], clean[key])
    assert np.isfinite(diag["max_speed"]) and diag["max_speed"] <= clean["max_speed"]
