"""A pool at rest stays at rest (issue 12 item 3): configs/verification/pool_at_rest.yaml, metric `pool_rest`
(experiments/metrics/pool.py), and the set-up it needs (docs/verification.md, "A pool at rest")."""

from __future__ import annotations

import copy
import math

import numpy as np
import pandas as pd
import pytest
import yaml
from sweep_helpers import ROOT, sweep

from experiments.scene import load_scene

CONFIG = ROOT / "configs" / "verification" / "pool_at_rest.yaml"
G, H = 9.81, 0.4
TARGET = 1e-3  # max speed over sqrt(g H) after 1 s (issue 12 item 3)


def pool(n_grid=16, boundary="image", method="lattice"):
    scene = copy.deepcopy(yaml.safe_load(CONFIG.read_text())["scene"])
    scene["domain"]["n_grid"] = n_grid
    scene["numerics"]["boundary"] = boundary
    scene["objects"]["pool"]["sampling"]["method"] = method
    return load_scene(scene)


def largest_speed(spec) -> float:
    """Largest particle speed over sqrt(g H) over the frames of the scene's 1 s."""
    sim = spec.build()
    return max(f.diagnostics["max_speed"] for f in sim.frames(1.0, 10)) / math.sqrt(G * H)


def test_quick_profile_pool_stays_at_rest(tmp_path):
    r = sweep("run", CONFIG, "--profile", "quick", "--jobs", "1", "--no-plot", "--out", tmp_path, cwd=ROOT,
              timeout=240)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    row = pd.read_csv(tmp_path / "summary.csv").iloc[0]
    assert row["status"] == "ok"
    assert row["rest.wave_speed"] == pytest.approx(math.sqrt(G * H))
    # image walls, lattice particles, hydrostatic start: measured 2.4e-5 at n_grid 16 (2.1e-5 / 2.9e-5 at
    # 32 / 64, the full profile), 40x below the target
    assert row["rest.max_speed"] < TARGET
    assert row["rest.final_speed"] <= row["rest.max_speed"]


@pytest.mark.parametrize("boundary, method", [("nodes", "lattice"), ("image", "jitter")])
def test_pool_rings_without_image_walls_or_lattice(boundary, method):
    # each ingredient is needed: walls on their nodes (the first interior node's B-spline reaches past the
    # face, the wall reaction falls short) measured 1.3e-2; jittered particles (an uneven surface and
    # quadrature) 1.6e-2, both at n_grid 16; with both fixed 2.4e-5 (test above)
    assert largest_speed(pool(boundary=boundary, method=method)) > 5 * TARGET


def test_lattice_pool_pressure_vanishes_at_the_top_of_its_cells():
    spec = pool(n_grid=16)
    (water,) = spec.sample()
    s = spec.spacing("pool")
    y = water.positions[:, 1]
    # H = 0.4 m is 12.8 spacings (1/32 m): the lattice keeps the partial 13th row, so the particles fill
    # the cells up to 13 s = 0.40625 m, and the pressure K (1 - J) of each row is rho g times its depth
    # below that surface (to first order in rho g d / K)
    top = y.max() + s / 2
    assert top == pytest.approx(13 * s)
    np.testing.assert_allclose(1e6 * (1 - water.J), 1000 * G * (top - y), rtol=2e-3)
    # the hull's top instead (0.4 m) left the pool out of balance: max speed 1.5e-3 at n_grid 32 (measured)
    assert np.min(1e6 * (1 - water.J)) == pytest.approx(1000 * G * s / 2, rel=2e-3)
