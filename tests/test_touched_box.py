"""The grid loops of a substep run over the box of nodes the particles touch (engine.substep.touched_box):
a small body in a large box pays for its own nodes, and nothing outside that box is ever read."""

from __future__ import annotations

import numpy as np
import pytest

from engine import Domain, Numerics, ParticleSet, Simulation, Walls, make_material


def _corner_block(boundary: str) -> Simulation:
    """A falling, spinning elastic block in the lower-left corner of a large box (walls in reach)."""
    axes = [0.01 + (np.arange(12) + 0.5) / 12 * 0.06, (np.arange(12) + 0.5) / 12 * 0.06]
    pos = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], axis=1)
    spin = np.stack([-(pos[:, 1] - 0.03), pos[:, 0] - 0.04], axis=1) * 20.0 + [-0.3, -0.5]
    block = ParticleSet("block", pos, make_material("elastic", E=2e5, nu=0.3), volume=0.0036, velocities=spin)
    return Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=128), [block], walls=Walls.all("sticky"),
                      numerics=Numerics(boundary=boundary))


def _steps(sim: Simulation, n: int, garbage: bool) -> dict:
    s = sim.solver
    for _ in range(n):
        if garbage:  # whatever a substep does not clear must never be read
            s.grid_m.fill(1e6)
            s.grid_v.fill(-3e5)
        sim.advance(sim.t + 2e-4)
    return sim.particles(("x", "v", "C", "F"))


@pytest.mark.parametrize("boundary", ["nodes", "image"])
def test_nodes_outside_the_touched_box_are_never_read(boundary):
    clean = _steps(_corner_block(boundary), 30, garbage=False)
    dirty = _steps(_corner_block(boundary), 30, garbage=True)  # the same cached solver, grid filled
    for name, a in clean.items():
        assert np.array_equal(a, dirty[name]), name
    assert np.all(np.isfinite(clean["x"])) and clean["x"][:, 0].min() < 0.01  # it reached the wall


def test_the_box_holds_every_stencil_and_little_else():
    sim = _corner_block("image")
    sim.advance(0.01)
    x = sim.particles(("x",))["x"]
    io = sim._io.step
    io[0, 1] = 0.0
    sim.solver.substep(io)  # a substep of dt 0: the box of these positions
    lo, hi = sim.solver.box.to_numpy()[0]
    pad, dx = sim.domain.padding, sim.domain.dx
    base = np.floor(x / dx + pad - 0.5).astype(int)  # node index of each stencil's lowest node
    assert np.all(base >= lo) and np.all(base + 3 <= hi)
    nodes = np.prod(hi - lo)
    assert nodes < 0.02 * np.prod(sim.grid_shape)  # a 6 cm block in a 1 m box: ~1 % of the nodes
    assert lo[1] < pad  # it reaches the floor's wall nodes, and with image walls their mirrors inside
    assert np.all(hi[lo < pad] > 2 * pad - lo[lo < pad])
