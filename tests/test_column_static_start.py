"""An elastic column started in its static state stays there (issue 12 item 6): the initial deformation
gradient of `engine.ParticleSet` (`F`), the scene key `self_weight: confined` that fills it with the exact
static F of a laterally confined corotated column, and the `elastic_column` metric on such a start
(configs/verification/elastic_column.yaml, profile `static`; docs/verification.md)."""

from __future__ import annotations

import copy
import math

import numpy as np
import pandas as pd
import pytest
import yaml
from sweep_helpers import ROOT, sweep

from engine import Domain, ParticleSet, Simulation, make_material
from experiments.errors import ConfigError
from experiments.scene import load_scene

CONFIG = ROOT / "configs" / "verification" / "elastic_column.yaml"
G = 9.81
P_WAVE_MODULUS = 1.0e5 * 0.7 / (1.3 * 0.4)  # lambda + 2 mu of E = 1e5 Pa, nu = 0.3 (the config's column)


def column_scene(**column) -> dict:
    scene = copy.deepcopy(yaml.safe_load(CONFIG.read_text())["scene"])
    scene["objects"]["column"].update(column)
    return scene


def quick_column(tmp_path, *sets: str) -> pd.Series:
    """The quick profile's n_grid 16 point (two periods of the column's ringing, 4 ppc)."""
    args = [a for s in sets for a in ("--set", s)]
    r = sweep("run", CONFIG, "--profile", "quick", "--only", "n_grid=16", "--jobs", "1", "--no-plot", "--out",
              tmp_path, *args, cwd=ROOT, timeout=240)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    df = pd.read_csv(tmp_path / "summary.csv")
    row = df[df["n_grid"] == 16].iloc[0]
    assert row["status"] == "ok", row["message"]
    return row


def test_static_start_stays_at_rest_and_beats_the_loaded_start(tmp_path):
    static = quick_column(tmp_path / "static", "scene.objects.column.self_weight=confined")
    loaded = quick_column(tmp_path / "loaded")
    # started settled the column does not ring: its largest speed over two periods stays below 1e-3 sqrt(g H)
    # (measured 2.7e-5; the pool's target, issue 12 item 3), where the column loaded at t = 0 swings at
    # about 0.18 sqrt(g H) (the settlement's own amplitude)
    assert static["col.max_speed"] < 1e-3
    assert loaded["col.max_speed"] > 0.1
    assert math.isnan(static["col.period_error"])  # nothing rings, so no period is measured
    # the static answer: settlement, displacement profile and stress profile within 2e-4 (of the settlement,
    # of rho g H; measured 1.8e-5, 1.1e-5, 4.6e-5), a bound the loaded start misses over two periods (1.05e-3,
    # 8.0e-4, 8.7e-4 measured) and over eight (its 2-6e-4 residual, docs/verification.md)
    assert static["col.settlement_error"] < 2e-4
    assert static["col.stress_error"] < 2e-4
    assert static["col.profile_error"] < 2e-4
    assert loaded["col.settlement_error"] > 2e-4 and loaded["col.stress_error"] > 2e-4
    assert loaded["col.profile_error"] > 2e-4
    # the settled shape is the loaded column: the unloaded one it came from is taller by rho g h^2 / (2 M)
    k = 1000 * G / P_WAVE_MODULUS
    h0 = (1 - math.sqrt(1 - 2 * k * 0.5)) / k
    assert loaded["col.settlement_exact"] == pytest.approx(k * 0.5**2 / 2, rel=1e-9)  # 9.11 mm
    assert static["col.settlement_exact"] == pytest.approx(k * h0**2 / 2, rel=1e-9)  # 9.46 mm


def test_self_weight_F_holds_the_weight_above_each_particle():
    scene = load_scene(column_scene(self_weight="confined"), sets={"domain.n_grid": 16})
    (col,) = scene.sample()
    rho = 1000.0
    y = col.positions[:, 1]
    s = col.F[:, 1, 1]
    # a vertical stretch only, the sides confined
    assert np.all(col.F[:, 0, 0] == 1.0) and np.all(col.F[:, 0, 1] == 0.0) and np.all(col.F[:, 1, 0] == 0.0)
    assert np.all((s < 1) & (s > 0.96))
    # the corotated Cauchy stress in uniaxial strain, (lambda + 2 mu)(s - 1), carries the weight of the particles
    # above (their reference masses rho0 V / (N det F)) per unit width, to within half a particle row
    sigma = P_WAVE_MODULUS * (s - 1)
    mass = rho * col.volume / col.n / np.linalg.det(col.F)
    width, rows = 0.25, np.unique(y)
    row_weight = G * np.array([mass[y == r].sum() for r in rows]) / width
    above = np.cumsum(row_weight[::-1])[::-1] - 0.5 * row_weight  # the weight above each row's centre
    sigma_row = np.array([sigma[y == r].mean() for r in rows])
    assert sigma_row == pytest.approx(-above, abs=0.5 * row_weight.max())
    # the total mass is the unloaded column's, rho0 w H0, H0 = (1 - s(0)) / k > the settled 0.5 m
    k = rho * G / P_WAVE_MODULUS
    h0 = (1 - math.sqrt(1 - 2 * k * 0.5)) / k
    assert mass.sum() == pytest.approx(rho * width * h0, rel=1e-6)  # midpoint rule over the rows: 4e-8
    assert h0 > 0.5


def test_default_column_has_no_initial_F():
    (col,) = load_scene(column_scene(), sets={"domain.n_grid": 16}).sample()
    assert col.F is None  # the engine then starts from the identity, as before


def test_initial_F_reaches_the_solver_and_sets_the_reference_volume():
    x = np.stack(np.meshgrid(np.linspace(0.3, 0.5, 8), np.linspace(0.3, 0.5, 8)), -1).reshape(-1, 2)
    F = np.tile(np.array([[1.0, 0.0], [0.02, 0.98]]), (len(x), 1, 1))
    mat = make_material("elastic", E=1.0e5, nu=0.3, density=1000.0)
    sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=16), [ParticleSet("b", x, mat, volume=0.04, F=F)],
                     gravity=(0.0, 0.0))
    assert sim.particles(("F",))["F"][: sim.n_active] == pytest.approx(F, abs=1e-7)
    # positions and volume are the deformed state: each particle's mass is rho0 times its share / det F
    assert float(sim.solver.mass.to_numpy()[: sim.n_active].sum()) == pytest.approx(1000.0 * 0.04 / 0.98, rel=1e-6)


@pytest.mark.parametrize("F, message", [
    (np.tile(np.diag([1.0, -1.0]), (4, 1, 1)), "det F > 0"),  # a reflection
    (np.zeros((4, 2, 2)), "det F > 0"),
    (np.full((4, 2, 2), np.nan), "finite"),
    (np.tile(np.eye(2), (3, 1, 1)), "shape (4, 2, 2)"),
    (np.tile(np.eye(3), (4, 1, 1)), "shape (4, 2, 2)"),
])
def test_bad_initial_F_is_refused(F, message):
    mat = make_material("elastic")
    with pytest.raises(ValueError, match=r"b: F must .*" + message.replace("(", r"\(").replace(")", r"\)")):
        ParticleSet("b", np.full((4, 2), 0.5), mat, volume=0.01, F=F)


def test_initial_F_needs_a_material_with_F():
    with pytest.raises(ValueError, match="an initial F is for materials with a deformation gradient, got water"):
        ParticleSet("b", np.full((4, 2), 0.5), make_material("water"), volume=0.01,
                    F=np.tile(np.eye(2), (4, 1, 1)))


@pytest.mark.parametrize("column, message", [
    ({"material": {"type": "water"}}, "needs an elastic material of model corotated"),
    ({"material": {"type": "elastic", "model": "neo_hookean"}}, "needs an elastic material of model corotated"),
    ({"self_weight": "free"}, "must be one of 'confined'"),
    ({"material": {"type": "elastic", "E": 1.0e3}}, "too small to hold a body"),
])
def test_bad_self_weight_is_a_config_error(column, message):
    scene = column_scene(self_weight="confined")
    scene["objects"]["column"].update(column)
    with pytest.raises(ConfigError, match=message) as info:
        load_scene(scene, sets={"domain.n_grid": 16})
    assert "objects.column.self_weight" in str(info.value)
