"""Von Mises metal with linear isotropic hardening: a bar pulled past yield in uniaxial stress, through the
engine's own update, keeps the permanent strain the hardening law predicts.

Model (engine/materials/von_mises.py): Hencky elasticity and radial return in principal logarithmic strain,
so for uniaxial Kirchhoff stress sigma along axis 0 (lateral stress free) it is exactly the 1D law
    sigma = E (eps - eps_p),  sigma = sigma_y + H eps_p once yielding,
and a pull to total log strain eps leaves eps_p = (E eps - sigma_y) / (E + H) after unloading (3D)."""

import numpy as np
from material_probe import probe

from engine.materials.von_mises import VonMises

E, NU, SY, HM = 1.0e6, 0.3, 1.0e4, 1.0e5


def lateral_free_step(m, Fe, eps_p, d_axial):
    """The trial F = diag(e^d, e^l, e^l) Fe with the lateral log increment l making the lateral stress zero
    (three rounds of 64 candidates), and the update's outputs there."""
    lo, hi = -abs(d_axial), abs(d_axial)
    for _ in range(3):
        ls = np.linspace(lo, hi, 64)
        Fs = np.stack([np.diag(np.exp([d_axial, li, li])) @ Fe for li in ls])
        out = probe(m, Fs, aux=np.full(64, eps_p))
        lat = out["tau"][:, 1, 1]
        k = int(np.argmax(np.diff(np.sign(lat)) != 0))  # the lateral stress rises with l
        lo, hi = ls[k], ls[k + 1]
    F = np.diag(np.exp([d_axial, lo, lo])) @ Fe
    out = probe(m, F[None], aux=np.array([eps_p]))
    return out["F_out"][0], out["a_out"][0], out["tau"][0]


def test_bar_pulled_past_yield_keeps_the_predicted_permanent_strain():
    m = VonMises(E=E, nu=NU, yield_stress=SY, hardening=HM)
    Fe, eps_p, total = np.eye(3), 0.0, 0.0
    steps, eps = 25, 0.05  # five times the yield strain sigma_y / E = 0.01
    for _ in range(steps):
        Fe, eps_p, tau = lateral_free_step(m, Fe, eps_p, eps / steps)
        total += eps / steps
    predicted = (E * eps - SY) / (E + HM)
    assert abs(tau[1, 1]) < 1e-3 * tau[0, 0]  # uniaxial stress
    np.testing.assert_allclose(eps_p, predicted, rtol=2e-3)
    np.testing.assert_allclose(tau[0, 0], SY + HM * predicted, rtol=2e-3)
    # unload along the elastic slope E in lateral-free steps: nothing yields back, the stress reaches zero
    back = -tau[0, 0] / E / 5
    for _ in range(5):
        Fe, eps_p_after, tau = lateral_free_step(m, Fe, eps_p, back)
        total += back
    assert abs(tau[0, 0]) < 2e-3 * SY
    assert eps_p_after == eps_p
    np.testing.assert_allclose(total, predicted, rtol=2e-3)  # the permanent strain

def test_below_yield_the_bar_springs_back():
    m = VonMises(E=E, nu=NU, yield_stress=SY, hardening=HM)
    Fe, eps_p = np.eye(3), 0.0
    for _ in range(5):
        Fe, eps_p, tau = lateral_free_step(m, Fe, eps_p, 0.8 * SY / E / 5)
    assert eps_p == 0.0
    np.testing.assert_allclose(tau[0, 0], 0.8 * SY, rtol=2e-3)
    np.testing.assert_allclose(np.log(Fe[1, 1]), -NU * 0.8 * SY / E, rtol=2e-3)  # elastic Poisson contraction


def test_metal_ball_scene_stays_dented_where_the_elastic_ball_springs_back():
    from pathlib import Path

    from experiments.scene import load_scene

    spec = load_scene(Path(__file__).resolve().parents[1] / "configs/scenes/metal_ball.yaml", profile="quick")
    sim = spec.build(threads=2)
    sim.advance(0.25)  # both balls have hit the floor (0.02 s) and left it again
    names = sim.object_names
    d = sim.diagnostics()
    lo, hi = np.asarray(d["object_bbox_min"]), np.asarray(d["object_bbox_max"])
    aspect = {n: (hi[i][1] - lo[i][1]) / (hi[i][0] - lo[i][0]) for i, n in enumerate(names)}
    eps_p = sim.particles(("eps_p",))["eps_p"][: sim.n_active]
    kind = sim.static_particle_data()["kind"][: sim.n_active]
    assert np.nanmax(eps_p[kind == 6]) > 0.02  # the metal yielded ...
    assert aspect["metal"] < 0.85  # ... and stays flattened
    assert aspect["elastic"] > 0.9  # the elastic ball of the same E is round again
    assert d["plastic"] > 0
    state = sim.state()  # the hardening variable is checkpointed with the rest of the particle state
    n = sim.n_active
    saved = np.empty(n, np.float32)
    saved[state["field.pid"][:n]] = state["field.eps_p"][:n]  # pool slots -> particles
    np.testing.assert_array_equal(saved, eps_p.astype(np.float32))
