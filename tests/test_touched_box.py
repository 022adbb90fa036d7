"""The grid loops of a substep run over the box of nodes the particles touch (engine.substep): a small body
in a large box pays for its own nodes, nothing outside that box is ever read, and P2G's mass and momentum
are zero everywhere between substeps (the grid update clears what it took, so no pass clears the grid)."""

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


def _outside_next_box(sim: Simulation) -> np.ndarray:
    """Mask of the grid nodes outside the box the next substep works on: the stencils of the positions the
    last G2P left (next_box), with image walls grown to the mirrors of the wall nodes among them."""
    s, pad = sim.solver, sim.domain.padding
    lo, hi = (a.copy() for a in s.next_box.to_numpy()[0])
    n = np.array(sim.grid_shape)
    if sim.structure.wall_images:
        for d in range(sim.domain.dim):
            lo_face, hi_face = pad, n[d] - 2 - pad
            if lo[d] < lo_face:
                hi[d] = max(hi[d], 2 * lo_face - lo[d] + 1)
            if hi[d] - 1 > hi_face:
                lo[d] = min(lo[d], 2 * hi_face - (hi[d] - 1))
    lo, hi = np.maximum(lo, 0), np.minimum(hi, n)
    inside = np.zeros(s.sz.grid, bool)  # the compiled grid (a bucket at least the scene's)
    inside[tuple(slice(a, b) for a, b in zip(lo, hi, strict=True))] = True
    return ~inside


def _steps(sim: Simulation, n: int, garbage: bool) -> dict:
    s = sim.solver
    for _ in range(n):
        if garbage:  # node velocities are written before G2P reads them; nothing outside the box is read
            s.grid_v.fill(-3e5)
            out = _outside_next_box(sim)
            m, p = s.grid_m.to_numpy(), s.grid_p.to_numpy()
            m[0][out], p[0][out] = 1e6, 7e5
            s.grid_m.from_numpy(m)
            s.grid_p.from_numpy(p)
        sim.advance(sim.t + 2e-4)
        if not garbage:  # the grid update left P2G's mass and momentum zero for the next substep
            assert not s.grid_m.to_numpy().any() and not s.grid_p.to_numpy().any()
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
