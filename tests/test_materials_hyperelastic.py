"""Every registered material's elastic law, through its own Taichi functions: the Kirchhoff stress its
update returns is dpsi/dF F^T of the energy it reports (central differences at random F, 2D and 3D), and
psi(I) = 0, psi >= 0. Plastic models are probed with yield limits out of reach, so the update is elastic."""

import numpy as np
import pytest
from material_probe import probe, random_F

from engine import Elastic, Sand, Snow, Water
from engine.materials import KINDS
from engine.materials.herschel_bulkley import HerschelBulkley
from engine.materials.von_mises import VonMises

# one material per registered kind with F, in its elastic regime, and the singular values of the probes
ELASTIC = {
    "COROTATED": (Elastic(E=1e5, nu=0.3), (0.8, 1.25)),
    "NEO_HOOKEAN": (Elastic(E=1e5, nu=0.3, model="neo_hookean"), (0.8, 1.25)),
    "SNOW": (Snow(theta_c=0.9, theta_s=5.0), (0.8, 1.25)),
    "SAND": (Sand(friction_angle=89.0), (0.8, 0.9)),  # inside the cone: compressed, small deviator
    "HERSCHEL_BULKLEY": (HerschelBulkley(yield_stress=1e12), (0.8, 1.25)),
    "VON_MISES": (VonMises(yield_stress=1e12), (0.8, 1.25)),
}
H = 1e-3


def test_every_solid_kind_is_covered():
    assert set(ELASTIC) == {s.name for s in KINDS.values() if s.uses_F}


def aux_for(material, n, rng):
    return rng.uniform(0.9, 1.1, n) if KINDS[int(material.kind)].aux == "Jp" else None  # hardening h != 1


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", sorted(ELASTIC))
def test_kirchhoff_stress_is_the_energy_derivative(name, dim):
    material, (lo, hi) = ELASTIC[name]
    rng = np.random.default_rng(7 + dim)
    m = 4
    F0 = random_F(rng, dim, m, lo, hi)
    aux0 = aux_for(material, m, rng)
    batch, aux = [], []
    for k in range(m):
        batch.append(F0[k])
        for i in range(dim):
            for j in range(dim):
                for sign in (1, -1):
                    Fp = F0[k].copy()
                    Fp[i, j] += sign * H
                    batch.append(Fp)
        aux += [aux0[k] if aux0 is not None else 0.0] * (1 + 2 * dim * dim)
    out = probe(material, np.stack(batch), aux=np.asarray(aux) if aux0 is not None else None)
    stride = 1 + 2 * dim * dim
    for k in range(m):
        psi = out["psi"][k * stride:(k + 1) * stride]
        P = np.array([(psi[1 + 2 * (i * dim + j)] - psi[2 + 2 * (i * dim + j)]) / (2 * H)
                      for i in range(dim) for j in range(dim)]).reshape(dim, dim)
        tau = out["tau"][k * stride]
        assert np.allclose(out["F_out"][k * stride], F0[k], atol=1e-5), "the probe left the elastic regime"
        np.testing.assert_allclose(tau, P @ F0[k].T, atol=2e-3 * np.abs(tau).max())


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", sorted(ELASTIC))
def test_energy_is_zero_at_rest_and_never_negative(name, dim):
    material, (lo, hi) = ELASTIC[name]
    rng = np.random.default_rng(3)
    F = np.concatenate([np.eye(dim)[None], random_F(rng, dim, 32, 0.6, 1.6)])
    aux = None
    if KINDS[int(material.kind)].aux == "Jp":
        aux = np.ones(len(F))
    out = probe(material, F, aux=aux)
    assert abs(out["psi"][0]) <= 1e-6 * material.row()[0]
    assert (out["psi"][1:] > 0).all()
    assert (out["c2"] > 0).all()  # a wave speed for the time step


def test_water_pressure_is_the_volume_derivative_of_its_energy():
    water = Water(bulk_modulus=2e5, tension=True)
    J = np.array([0.9, 0.97, 1.0, 1.03, 1.1])
    dJ = 1e-3
    Js = np.concatenate([J, J + dJ, J - dJ])
    F = np.broadcast_to(np.eye(2), (len(Js), 2, 2))
    out = probe(water, F, J=Js)
    n = len(J)
    dpsi = (out["psi"][n:2 * n] - out["psi"][2 * n:]) / (2 * dJ)
    tau = out["tau"][:n]
    np.testing.assert_allclose(tau[:, 0, 0], J * dpsi, rtol=1e-3, atol=1.0)  # tau = J dpsi/dJ I
    np.testing.assert_allclose(tau[:, 0, 1], 0.0, atol=1e-6)
    assert out["psi"][2] == 0.0 and (out["psi"][:n] >= 0).all()
