"""Walls hold bodies at the box faces on every wall type, and a separating wall lets them bounce and lift off."""

import numpy as np
import pytest

from engine import Domain, Elastic, ParticleSet, Simulation, Wall, Walls, Water

WALLS = {"sticky": Wall("sticky"), "slip": Wall("slip"), "separate": Wall("separate"),
         "friction": Wall("separate", friction=0.5)}
SIZE = (1.0, 0.5)


def all_walls(name):
    return Walls.all(WALLS[name].type, WALLS[name].friction)


def lattice(lo, size, per_cell, dx):
    """Particles on a regular lattice, per_cell per cell and axis, filling the box [lo, lo + size]."""
    n = [int(round(s / dx * per_cell)) for s in size]
    axes = [lo[d] + (np.arange(n[d]) + 0.5) / n[d] * size[d] for d in range(2)]
    return np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], axis=1)


def worst_outside(sim, duration, fps):
    """Largest distance (in dx) any particle was outside the box over the frames, and the last frame."""
    worst = 0.0
    for frame in sim.frames(duration, fps):
        lo, hi = frame.diagnostics["object_bbox_min"], frame.diagnostics["object_bbox_max"]
        worst = max(worst, float(np.max(-lo)), float(np.max(hi - np.asarray(SIZE))))
    return worst / sim.domain.dx, frame


@pytest.mark.parametrize("wall", WALLS)
def test_a_resting_elastic_column_stays_on_the_floor(wall):
    dx = SIZE[0] / 32
    pos = lattice((0.4, 0.0), (0.125, 0.25), 2, dx)
    col = ParticleSet("column", pos, Elastic(E=1e5, nu=0.3), volume=0.125 * 0.25)
    sim = Simulation(Domain(dim=2, size=SIZE, n_grid=32), [col], walls=all_walls(wall))
    y0 = sim.diagnostics()["object_com"][0, 1]
    outside, last = worst_outside(sim, 0.3, 50)
    assert outside <= 0.1
    # it settles by its own weight (rho g H^2 / 2M ~ 0.5 mm, about 0.03 dx), it does not sink into the floor
    assert y0 - last.diagnostics["object_com"][0, 1] < 0.1 * dx


@pytest.mark.parametrize("wall", ["separate", "friction"])
def test_a_separating_floor_lets_a_block_bounce_and_lift_off(wall):
    dx = SIZE[0] / 40
    pos = lattice((0.4, 0.1), (0.2, 0.1), 2, dx)
    block = ParticleSet("block", pos, Elastic(E=2e5, nu=0.3), volume=0.02)
    sim = Simulation(Domain(dim=2, size=SIZE, n_grid=40), [block], walls=Walls(bottom=WALLS[wall]))
    frames = [(f.diagnostics["object_velocity"][0, 1], f.diagnostics["object_bbox_min"][0, 1])
              for f in sim.frames(0.3, 100)]
    vy, bottom = np.array(frames).T
    hit = int(np.argmin(bottom))
    assert bottom[hit] > -0.1 * dx  # held at the face, not a cell below it
    assert vy[hit:].max() > 0.5 * -vy.min()  # bounced back up
    assert bottom[hit:].max() > bottom[hit] + 2 * dx  # and its underside left the floor


@pytest.mark.parametrize("wall", WALLS)
def test_the_dam_break_stays_inside_the_tank(wall):
    dx = SIZE[0] / 32
    pos = lattice((0.0, 0.0), (0.2, 0.4), 2, dx)
    water = ParticleSet("water", pos, Water(bulk_modulus=1e6), volume=0.08)
    sim = Simulation(Domain(dim=2, size=SIZE, n_grid=32), [water], walls=all_walls(wall))
    outside, last = worst_outside(sim, 0.3, 50)
    assert outside <= 0.1
    front = last.diagnostics["object_bbox_max"][0, 0]
    if wall == "sticky":
        assert front > 0.3  # held back by the no-slip floor, but still collapsing
    else:
        assert front > 0.6  # the surge has run along the floor (Z = x / a > 3 at T = 2.1)
