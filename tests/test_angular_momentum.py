"""The angular-momentum diagnostic equals the sum over the stored particles, for each transfer."""

import numpy as np
import pytest

from engine import Domain, Elastic, Numerics, ParticleSet, Simulation


def spinning_disk(transfer, n_grid=32):
    axes = (np.arange(40) + 0.5) / 40 * 0.4 + 0.3
    pos = np.stack([m.ravel() for m in np.meshgrid(axes, axes, indexing="ij")], axis=1)
    r = pos - 0.5
    pos = pos[np.hypot(r[:, 0], r[:, 1]) < 0.2]
    r = pos - 0.5
    v = 3.0 * np.stack([-r[:, 1], r[:, 0]], axis=1) + np.array([0.2, 0.1])
    disk = ParticleSet("disk", pos, Elastic(E=1e5, nu=0.3), volume=np.pi * 0.04, velocities=v)
    return Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=n_grid), [disk],
                      numerics=Numerics(transfer=transfer), gravity=(0.0, 0.0))


@pytest.mark.parametrize("transfer", ["apic", "pic", "flip"])
def test_angular_momentum_diagnostic_is_the_particle_sum(transfer):
    sim = spinning_disk(transfer)
    sim.advance(0.05)
    p = sim.particles(("x", "v", "C"))
    n = sim.n_active
    x, v, C = p["x"][:n], p["v"][:n], p["C"][:n]
    m = sim.static_particle_data()["mass"][:n]
    orbital = float(np.sum(m * (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0])))
    # the affine velocity C (x_i - x_p) that APIC stores carries the spin m D (C_yx - C_xy), D = dx^2 / 4
    spin = float(np.sum(m * 0.25 * sim.domain.dx ** 2 * (C[:, 1, 0] - C[:, 0, 1])))
    L = sim.diagnostics()["angular_momentum"]
    expected = orbital + spin if transfer == "apic" else orbital
    assert L == pytest.approx(expected, rel=2e-5)
    # the spin term is large enough here that adding it to PIC / FLIP (or leaving it out of APIC) would fail
    assert abs(spin) > 100 * 2e-5 * abs(expected)
