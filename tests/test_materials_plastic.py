"""Every registered plastic model's return mapping, through its own Taichi update: applying it twice changes
nothing, it ends on or inside its yield surface, and a load that does not reach yield stays elastic."""

import numpy as np
import pytest
from material_probe import probe, random_F

from engine import Sand, Snow
from engine.materials import KINDS, lame
from engine.materials.herschel_bulkley import HerschelBulkley
from engine.materials.von_mises import VonMises


def hencky(F):
    return np.log(np.linalg.svd(F, compute_uv=False))


def snow_inside(m, out, tol):
    s = np.linalg.svd(out["F_out"], compute_uv=False)
    return (s >= 1 - m.theta_c - tol).all() and (s <= 1 + m.theta_s + tol).all()


def sand_inside(m, out, tol):
    mu, lam = lame(m.E, m.nu)
    ok = True
    for F in out["F_out"]:
        eps = hencky(F)
        d = len(eps)
        tr = eps.sum()
        dev = np.linalg.norm(eps - tr / d)
        ok &= tr <= tol and dev + (d * lam + 2 * mu) / (2 * mu) * tr * m.alpha <= tol
    return ok


def von_mises_inside(m, out, tol):
    """|dev tau| <= sqrt(2/3) yield_stress (the rate-independent limit, consistency 0)."""
    tau = out["tau"]
    d = tau.shape[-1]
    dev = tau - np.trace(tau, axis1=1, axis2=2)[:, None, None] / d * np.eye(d)
    return (np.linalg.norm(dev, axis=(1, 2)) <= np.sqrt(2 / 3) * m.yield_stress * (1 + tol)).all()


def j2_inside(m, out, tol):
    """q = sqrt(3/2) |dev tau| <= yield_stress + H eps_p."""
    tau = out["tau"]
    d = tau.shape[-1]
    dev = tau - np.trace(tau, axis1=1, axis2=2)[:, None, None] / d * np.eye(d)
    q = np.sqrt(1.5) * np.linalg.norm(dev, axis=(1, 2))
    return (q <= (m.yield_stress + m.hardening * out["a_out"]) * (1 + tol)).all()


# kind -> (material past yield, singular values that yield, singular values that do not, check inside)
PLASTIC = {
    "SNOW": (Snow(), (0.85, 1.15), (0.99, 1.005), snow_inside),
    "SAND": (Sand(), (0.7, 1.3), (0.85, 0.87), sand_inside),
    # consistency 0: the rate-independent limit (with a consistency the step relaxes towards the surface over
    # time, tests/test_materials_herschel_bulkley.py)
    "HERSCHEL_BULKLEY": (HerschelBulkley(consistency=0.0), (0.9, 1.1), (0.999, 1.001), von_mises_inside),
    "VON_MISES": (VonMises(), (0.9, 1.1), (0.999, 1.001), j2_inside),
}
DT = 1e-3


def test_every_plastic_kind_is_covered():
    assert set(PLASTIC) == {s.name for s in KINDS.values() if s.plastic}


def aux_of(material, n):
    spec = KINDS[int(material.kind)]
    return np.full(n, spec.aux_init)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", sorted(PLASTIC))
def test_return_mapping_is_idempotent_and_ends_inside(name, dim):
    material, yielding, _, inside = PLASTIC[name]
    F = random_F(np.random.default_rng(11 + dim), dim, 48, *yielding)
    first = probe(material, F, aux=aux_of(material, len(F)), dt=DT)
    assert (first["dW"] > 0).mean() > 0.5, "most of these loads should yield"
    assert inside(material, first, 1e-4)
    second = probe(material, first["F_out"], J=first["J_out"], aux=first["a_out"], dt=DT)
    np.testing.assert_allclose(second["F_out"], first["F_out"], atol=2e-5)
    np.testing.assert_allclose(second["a_out"], first["a_out"], rtol=1e-4, atol=1e-6)
    assert second["dW"].max() <= 1e-4 * max(first["dW"].max(), 1e-30)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", sorted(PLASTIC))
def test_load_below_yield_stays_elastic(name, dim):
    material, _, elastic, inside = PLASTIC[name]
    F = random_F(np.random.default_rng(5 + dim), dim, 24, *elastic)
    out = probe(material, F, aux=aux_of(material, len(F)), dt=DT)
    np.testing.assert_allclose(out["F_out"], F, atol=2e-6)
    np.testing.assert_array_equal(out["a_out"], aux_of(material, len(F)).astype(np.float32))
    assert (out["dW"] <= 1e-6 * np.abs(out["psi"]).max()).all()
    assert inside(material, out, 0.0)
