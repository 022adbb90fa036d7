"""Verification metrics: the error of a run against a known answer (docs/verification.md, references.md s. 6).

Every metric reads the resolved scene from the run's `scene` attribute, so the analytic answer follows the
swept parameters (E, nu, density, sizes, dt) without repeating them in the experiment file. Errors are
relative (dimensionless) unless the column says otherwise.

Cases (one config each in configs/verification/):
  free_fall        x_n = x0 + v0 t + 1/2 g t (t + dt) (discrete, fixed dt) and 1/2 g t^2 (continuous)
  fixed_end_bar    uniform v0 bar glued to a sticky wall: v_com is a triangle wave of period 4 L / c
  sine_bar         fixed-free bar started in its first mode v = v0 sin(pi x / 2L): period, v_com, displacement
  wave_front       step velocity at one end of a laterally confined strip: front at c_p
  elastic_column   settlement rho g H^2 / (2 M) and sigma_yy = -rho g (H - y), M = lambda + 2 mu
  spin_drift       spinning disk: angular momentum drift (APIC conserves it, PIC does not)
  dam_break        front Z = x / a against Martin & Moyce 1952 (T = t sqrt(2 g / a))
  granular_runout  (L_inf - L0) / L0 against Lube 2005 / Lajeunesse 2005 (a = H0 / L0)

By module: verification_elastic.py (fixed_end_bar, sine_bar, wave_front, elastic_column),
verification_flows.py (dam_break, granular_runout, MARTIN_MOYCE), this one (free_fall, spin_drift,
case_error); verification_common.py the helpers. `observed_order(h, err)` (not a metric) gives the
convergence order from a resolution sweep.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from . import register
from .verification_common import lame, object_of, observed_order, scene_of, wave_modulus
from .verification_elastic import fixed_end_bar
from .verification_flows import MARTIN_MOYCE, dam_break

if TYPE_CHECKING:  # (only in annotations: planning a sweep imports every metric, not xarray)
    import xarray as xr

__all__ = ["MARTIN_MOYCE", "case_error", "free_fall", "lame", "observed_order", "scene_of", "spin_drift",
           "wave_modulus"]


# ---------------------------------------------------------------------- free fall
@register("free_fall", units="1")
def free_fall(run: xr.Dataset, object: str | None = None) -> dict[str, float]:
    """Centre-of-mass fall against the exact answers, relative to the drop 1/2 |g| T^2.

    `discrete`: max |y - (y0 + v0 t + 1/2 g t (t + dt))| with a fixed dt (exact for symplectic Euler; NaN if
    the run's dt varied); `continuous`: max |y - (y0 + v0 t + 1/2 g t^2)| (O(dt)); `momentum`: max
    |p_y - (p0 + M g t)| / (M |g| T)."""
    scene = scene_of(run)
    i, _, _ = object_of(run, scene, object)
    g = float(scene["gravity"][1])
    t = run["time"].values.astype(float)
    y = run["com"].isel(object=i, axis=1).values.astype(float)
    vy = run["com_velocity"].isel(object=i, axis=1).values.astype(float)
    y0, v0, T = y[0], vy[0], t[-1]
    scale = 0.5 * abs(g) * T * T
    cont = float(np.max(np.abs(y - (y0 + v0 * t + 0.5 * g * t * t)))) / scale
    dt = (scene.get("time") or {}).get("fixed_dt")
    dmin, dmax = run["dt_min"].values[1:].astype(float), run["dt_max"].values[1:].astype(float)
    disc = math.nan
    if dt is not None and np.allclose(dmin, dt, rtol=1e-6) and np.allclose(dmax, dt, rtol=1e-6):
        disc = float(np.max(np.abs(y - (y0 + v0 * t + 0.5 * g * t * (t + dt))))) / scale
    mass = float(np.sum(run["mass"].values[run["object"].values == i]))
    p = run["momentum"].isel(axis=1).values.astype(float)
    mom = float(np.max(np.abs(p - (p[0] + mass * g * t)))) / (mass * abs(g) * T)
    return {"discrete": disc, "continuous": cont, "momentum": mom}


# ---------------------------------------------------------------------- spinning disk
@register("spin_drift", units="1")
def spin_drift(run: xr.Dataset) -> dict[str, float]:
    """`angular`: max |L(t) - L(0)| / |L(0)| (L about the origin, with the APIC affine part); `kinetic`:
    1 - K(T) / K(0), the kinetic energy lost (strain energy kept small by a stiff disk)."""
    L = run["angular_momentum"].values.astype(float)
    K = run["kinetic_energy"].values.astype(float)
    return {"angular": float(np.max(np.abs(L - L[0])) / abs(L[0])), "kinetic": float(1.0 - K[-1] / K[0])}


# ---------------------------------------------------------------------- speed against error
@register("case_error", units="1")
def case_error(run: xr.Dataset) -> float:
    """One error number per run for the speed-against-error sweep, picked by the first object's name:
    'bar' -> fixed_end_bar vcom_error, 'water' -> dam_break rms (against Martin & Moyce)."""
    name = str(run["object_name"].values[0])
    if name == "bar":
        return fixed_end_bar(run, object="bar")["vcom_error"]
    if name == "water":
        return dam_break(run, object="water")["rms"]
    raise ValueError(f"case_error: no reference answer for an object named {name!r} (use 'bar' or 'water')")
