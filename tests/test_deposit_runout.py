"""The deposit runout of a granular collapse (experiments/metrics/runout.py): the edge where the deposit
thins below a threshold, not the tip of a thin sheet (docs/verification.md, "Sand collapse runout")."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from experiments.metrics import get

L0 = H0 = 0.2


def deposit_run(x: np.ndarray, y: np.ndarray, dim: int = 2) -> xr.Dataset:
    """A stored run whose last snapshot holds particles at (x, y), of an L0 x H0 box object `sand`."""
    scene = {"domain": {"dim": dim, "size": [1.0, 0.5]},
             "objects": {"sand": {"shape": {"type": "box", "size": [L0, H0]}, "position": [0.1, 0.1]}}}
    last = np.stack([x, y], axis=1)
    return xr.Dataset({"position": (("snapshot", "particle", "axis"), np.stack([last, last])),
                       "object": ("particle", np.zeros(len(x), int)), "object_name": ("object_id", ["sand"])},
                      attrs={"scene": json.dumps(scene)})


def wedge(length: float, spacing: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Particles on a lattice filling h(x) = h0 (1 - x / length), h0 chosen so that the area is L0 H0."""
    h0 = 2 * L0 * H0 / length
    gx, gy = np.meshgrid(np.arange(spacing / 2, length, spacing), np.arange(spacing / 2, h0, spacing))
    inside = gy < h0 * (1 - gx / length)
    return gx[inside], gy[inside]


def test_edge_of_a_wedge_is_where_it_thins_below_the_threshold():
    metric = get("deposit_runout").func
    x, y = wedge(0.5)
    h0 = 2 * L0 * H0 / 0.5
    for threshold in (0.05, 0.1):
        r = metric(deposit_run(x, y), threshold=threshold, bin=0.01)
        edge = 0.5 * (1 - threshold * H0 / h0)  # h(x) = threshold H0
        assert r["edge"] == pytest.approx(edge, abs=0.01)  # within a bin
        assert r["runout"] == pytest.approx((r["edge"] - L0) / L0)


def test_a_thin_sheet_moves_the_quantile_not_the_deposit_edge():
    x, y = wedge(0.5)
    # 1 % of the particles spread as a sheet one particle (1 mm, 0.005 H0) thick from the tip to x = 0.9 m
    sheet = np.linspace(0.5, 0.9, int(0.01 * len(x)))
    xs, ys = np.concatenate([x, sheet]), np.concatenate([y, np.full(len(sheet), 5e-4)])
    run, alone = deposit_run(xs, ys), deposit_run(x, y)
    deposit = get("deposit_runout").func
    assert deposit(run)["runout"] == pytest.approx(deposit(alone)["runout"], abs=0.05)
    q_sheet = (np.quantile(xs, 0.995) - L0) / L0
    q_alone = (np.quantile(x, 0.995) - L0) / L0
    assert q_sheet > q_alone + 0.8  # the 0.995 quantile (metric granular_runout) follows the sheet


def test_deposit_runout_refuses_3d():
    x, y = wedge(0.5, spacing=5e-3)
    with pytest.raises(ValueError, match="2D runs only"):
        get("deposit_runout").func(deposit_run(x, y, dim=3))
