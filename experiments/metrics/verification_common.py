"""What the verification metrics share: the run's scene, its object, elastic moduli, zero crossings, and
the observed order of convergence of a resolution sweep (experiments.metrics.verification lists the cases)."""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # (only in annotations: planning a sweep imports every metric, not xarray)
    import xarray as xr


def scene_of(run: xr.Dataset) -> dict:
    """The resolved scene the run was made from."""
    s = run.attrs["scene"]
    return json.loads(s) if isinstance(s, str | bytes) else dict(s)


def object_of(run: xr.Dataset, scene: dict, name: str | None) -> tuple[int, str, dict]:
    names = [str(n) for n in run["object_name"].values]
    name = name if name is not None else names[0]
    return names.index(name), name, scene["objects"][name]


def lame(E: float, nu: float) -> tuple[float, float]:
    return E / (2 * (1 + nu)), E * nu / ((1 + nu) * (1 - 2 * nu))


def wave_modulus(material: dict, kind: str) -> float:
    """Modulus (Pa) of a 1D wave in 2D plane strain: 'p_wave' lambda + 2 mu (laterally confined),
    'bar' E / (1 - nu^2) (laterally free plane-strain bar; = E for nu = 0), 'E' Young's modulus."""
    E, nu = float(material["E"]), float(material["nu"])
    mu, lam = lame(E, nu)
    if kind == "p_wave":
        return lam + 2 * mu
    if kind == "bar":
        return E / (1 - nu * nu)
    if kind == "E":
        return E
    raise ValueError(f"modulus: must be 'p_wave', 'bar' or 'E', got {kind!r}")


def crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Times where y changes sign (linear interpolation between samples)."""
    s = np.sign(y)
    idx = np.nonzero(s[:-1] * s[1:] < 0)[0]
    return t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])


def observed_order(h: Any, err: Any) -> tuple[float, list[float]]:
    """Observed order of convergence: least-squares slope of log(err) on log(h), and the pairwise orders
    log(e_i / e_{i+1}) / log(h_i / h_{i+1}) (h sorted from coarse to fine; non-positive errors dropped)."""
    h, err = np.asarray(h, float), np.asarray(err, float)
    keep = np.isfinite(h) & np.isfinite(err) & (h > 0) & (err > 0)
    h, err = h[keep], err[keep]
    o = np.argsort(-h)
    h, err = h[o], err[o]
    if len(h) < 2:
        return math.nan, []
    slope = float(np.polyfit(np.log(h), np.log(err), 1)[0])
    pair = [float(np.log(err[i] / err[i + 1]) / np.log(h[i] / h[i + 1])) for i in range(len(h) - 1)]
    return slope, pair
