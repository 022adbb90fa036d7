"""Every shipped scene's quick profile takes real steps without diverging (a short slice of it)."""

from pathlib import Path

import numpy as np
import pytest

from experiments.scene import load_scene

SCENES = Path(__file__).resolve().parents[1] / "configs" / "scenes"
SHIPPED = ["fountain", "tricolor_fountain", "material_fountains", "four_jets", "elastic_horse", "material_balls",
           "ball_vs_three", "shapes_into_fluid"]
SLICE = 0.08  # s of simulated time per scene: enough for jets to leave their nozzles and bodies to move


@pytest.mark.parametrize("name", SHIPPED)
def test_quick_profile_runs_without_divergence(name):
    spec = load_scene(SCENES / f"{name}.yaml", profile="quick")
    sim = spec.build(threads=2)
    x0 = sim.particles(("x",))["x"][: sim.n_initial].copy()
    stats = sim.advance(min(SLICE, spec.duration))  # raises SimulationDiverged if a check fails
    assert stats.substeps >= 20
    d = sim.diagnostics()
    assert np.isfinite(d["total"]) and d["max_speed"] > 0.1
    if spec.emitters:
        assert sim.n_active > sim.n_initial + 50
    if spec.objects and any(spec.gravity):  # (four_jets has no gravity: its block waits for the jets)
        moved = np.linalg.norm(sim.particles(("x",))["x"][: sim.n_initial] - x0, axis=1)
        assert np.nanmax(moved) > 0.2 * spec.dx
    x = sim.particles(("x",))["x"][: sim.n_active]
    assert (x >= -spec.dx).all() and (x <= np.asarray(spec.domain.size) + spec.dx).all()
