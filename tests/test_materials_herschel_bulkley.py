"""Herschel-Bulkley fluid: its flow rule, and a layer on a slope that holds below its yield stress and flows
above it (a small MPM scene).

A layer of thickness h and density rho on a slope at angle theta carries the basal shear stress
rho g h sin(theta); the von Mises yield surface |dev tau| = sqrt(2/3) sigma_y yields in simple shear at
sigma_y / sqrt(3). Below it the layer is an elastic solid and only settles (a fraction of a millimetre here);
above it, it flows downhill."""

import math

import numpy as np
import pytest
from material_probe import probe, random_F

from engine import Domain, ParticleSet, Simulation, Wall, Walls
from engine.materials.herschel_bulkley import HerschelBulkley


def dev_norm(tau):
    d = tau.shape[-1]
    dev = tau - np.trace(tau, axis1=-2, axis2=-1)[..., None, None] / d * np.eye(d)
    return np.linalg.norm(dev, axis=(-2, -1))


def isochoric_b(F):
    d = F.shape[-1]
    J = np.linalg.det(F)
    return (J ** (-2.0 / d))[..., None, None] * F @ np.swapaxes(F, -1, -2)


@pytest.mark.parametrize("dim", [2, 3])
def test_bingham_step_relaxes_the_deviator_by_the_closed_form(dim):
    """n = 1: t + 2 mu^ dt (t - k) / eta = |s_trial| has the root t = (|s_tr| + a k) / (1 + a), a = 2 mu^ dt / eta;
    the engine's bisection must land on it, and the flow keeps J and det b = 1."""
    m = HerschelBulkley(yield_stress=300.0, consistency=5.0, flow_index=1.0, shear_modulus=2e4, bulk_modulus=2e5)
    F = random_F(np.random.default_rng(2), dim, 16, 0.95, 1.05)
    dt = 1e-3
    out = probe(m, F, dt=dt)
    b = isochoric_b(F)
    mu_hat = m.shear_modulus * np.trace(b, axis1=1, axis2=2) / dim
    s_tr = m.shear_modulus * dev_norm(b)
    k = math.sqrt(2 / 3) * m.yield_stress
    a = 2 * mu_hat * dt / m.consistency
    expect = np.where(s_tr > k, (s_tr + a * k) / (1 + a), s_tr)
    assert (s_tr > k).sum() >= 8
    np.testing.assert_allclose(dev_norm(out["tau"]), expect, rtol=1e-4)
    np.testing.assert_allclose(np.linalg.det(out["F_out"]), np.linalg.det(F), rtol=1e-5)
    assert (out["dW"][s_tr > k] > 0).all()


def test_shear_thinning_flow_index_solves_its_flow_equation():
    m = HerschelBulkley(yield_stress=100.0, consistency=20.0, flow_index=0.4)
    F = random_F(np.random.default_rng(4), 3, 16, 0.9, 1.1)
    dt = 2e-3
    out = probe(m, F, dt=dt)
    b = isochoric_b(F)
    mu_hat = m.shear_modulus * np.trace(b, axis1=1, axis2=2) / 3
    s_tr = m.shear_modulus * dev_norm(b)
    k = math.sqrt(2 / 3) * m.yield_stress
    t = dev_norm(out["tau"])
    y = s_tr > k
    assert y.all()
    assert ((t >= k * (1 - 1e-4)) & (t <= s_tr)).all()  # between the yield surface and the trial stress
    a, p = 2 * mu_hat * dt, 1 / m.flow_index
    residual = t + a * (np.maximum(t - k, 0) / m.consistency) ** p - s_tr
    slope = 1 + a * p / m.consistency * (np.maximum(t - k, 0) / m.consistency) ** (p - 1)
    # t within 1e-5 of the root (one Newton step away), over the f32 floor: the trial deviator comes from f32
    # singular values (known to ~6e-7), so |s_trial| itself is uncertain by about mu * 8 eps_f32 (0.02 Pa here).
    floor = 8 * np.finfo(np.float32).eps * m.shear_modulus
    assert (np.abs(residual / slope) <= 1e-5 * s_tr + floor).all()


def slope_com_shift(yield_stress: float, angle_deg: float = 25.0, h: float = 0.08, duration: float = 0.3):
    """Downhill shift (m) of a layer's centre of mass and its final max speed (m/s) on a sticky slope."""
    th = math.radians(angle_deg)
    g = 9.81
    dom = Domain(dim=2, size=(1.0, 0.25), n_grid=64)
    s = dom.dx / 2
    xs = np.arange(0.25 + s / 2, 0.75, s)
    ys = np.arange(s / 2, h, s)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel()], axis=1)
    mat = HerschelBulkley(density=1000.0, yield_stress=yield_stress, consistency=10.0, flow_index=1.0,
                          shear_modulus=5e4, bulk_modulus=5e5)
    layer = ParticleSet("layer", pts, mat, volume=0.5 * h)
    sim = Simulation(dom, [layer], walls=Walls(bottom=Wall("sticky")), gravity=[g * math.sin(th), -g * math.cos(th)])
    frames = list(sim.frames(duration=duration, fps=10))
    x0 = frames[0].diagnostics["object_com"][0][0]
    last = frames[-1].diagnostics
    return last["object_com"][0][0] - x0, last["max_speed"], 1000.0 * g * h * math.sin(th)


def test_layer_on_a_slope_holds_below_its_yield_stress_and_flows_above():
    shift, speed, tau_b = slope_com_shift(yield_stress=3000.0)
    assert tau_b < 3000.0 / math.sqrt(3) / 4  # well below yield: 332 Pa against 1732 Pa
    assert abs(shift) < 2e-3  # elastic settling only (a tenth of a cell)
    flowing, fast, _ = slope_com_shift(yield_stress=200.0)  # yields in shear at 115 Pa < 332 Pa
    assert flowing > 2e-2  # control: the same layer above its yield stress runs downhill
    assert fast > 10 * speed


def test_toothpaste_fountain_quick_profile_runs():
    from pathlib import Path

    from experiments.scene import load_scene

    spec = load_scene(Path(__file__).resolve().parents[1] / "configs/scenes/toothpaste_fountain.yaml",
                      profile="quick")
    sim = spec.build(threads=2)
    sim.advance(0.3)  # raises SimulationDiverged if a check fails
    kind = sim.static_particle_data()["kind"][: sim.n_active]
    x = sim.particles(("x",))["x"][: sim.n_active]
    assert (kind == 5).sum() > 100 and (kind == 0).sum() > 100
    top = {k: np.nanmax(x[kind == k, 1]) for k in (0, 5)}
    assert top[5] > top[0]  # the paste ribbon stands higher than the water jet, which spreads at v^2 / 2g
    assert np.isfinite(sim.diagnostics()["total"])
