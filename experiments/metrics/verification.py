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

`observed_order(h, err)` (not a metric) gives the convergence order from a resolution sweep.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import xarray as xr

from . import register

# Martin & Moyce 1952, Phil. Trans. R. Soc. A 244:312, Fig. 3 (n^2 = 2: column 2a tall and a wide),
# T = t sqrt(2 g / a) against Z = z / a, as digitised in the public pysph project
# (pypr/pysph, pysph/examples/db_exp_data.py, mm_data_1: a = 1.125 in, mm_data_2: a = 2.25 in).
MARTIN_MOYCE = {
    "mm1": np.array([
        [0.849, 1.245], [1.212, 1.443], [1.602, 1.884], [2.283, 2.689], [2.950, 3.728],
        [3.598, 4.528], [3.905, 4.999], [4.592, 5.841], [4.961, 6.271], [5.316, 6.717]]),
    "mm2": np.array([
        [0.832, 1.217], [1.219, 1.474], [1.997, 2.292], [2.547, 2.995], [3.345, 4.134],
        [4.034, 4.944], [4.418, 5.881], [5.091, 6.980], [5.685, 7.945], [6.306, 8.966],
        [6.822, 9.986], [7.439, 10.963], [8.031, 11.977], [8.633, 13.005], [9.237, 13.970]]),
}

# Granular collapse runout (L_inf - L0) / L0 = l1 a for a < a0 (references.md s. 6).
LUBE_L1 = 1.2  # Lube et al. 2005
LAJEUNESSE_L1 = 1.8  # Lajeunesse et al. 2005


# ---------------------------------------------------------------------- helpers
def scene_of(run: xr.Dataset) -> dict:
    """The resolved scene the run was made from."""
    s = run.attrs["scene"]
    return json.loads(s) if isinstance(s, str | bytes) else dict(s)


def _obj(run: xr.Dataset, scene: dict, name: str | None) -> tuple[int, str, dict]:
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


def _crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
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


# ---------------------------------------------------------------------- free fall
@register("free_fall", units="1")
def free_fall(run: xr.Dataset, object: str | None = None) -> dict[str, float]:
    """Centre-of-mass fall against the exact answers, relative to the drop 1/2 |g| T^2.

    `discrete`: max |y - (y0 + v0 t + 1/2 g t (t + dt))| with a fixed dt (exact for symplectic Euler; NaN if
    the run's dt varied); `continuous`: max |y - (y0 + v0 t + 1/2 g t^2)| (O(dt)); `momentum`: max
    |p_y - (p0 + M g t)| / (M |g| T)."""
    scene = scene_of(run)
    i, _, _ = _obj(run, scene, object)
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


# ---------------------------------------------------------------------- fixed-end bar
def triangle(t: np.ndarray, period: float) -> np.ndarray:
    """Triangle wave with value 1 at t = 0, 0 at P/4, -1 at P/2 (v_com / v0 of the fixed-end bar)."""
    ph = np.mod(t / period, 1.0)
    return np.where(ph < 0.5, 1.0 - 4.0 * ph, -3.0 + 4.0 * ph)


@register("fixed_end_bar", units={"period_error": "1", "vcom_error": "1", "energy_error": "1", "period": "s",
                                  "period_exact": "s"})
def fixed_end_bar(run: xr.Dataset, object: str | None = None, modulus: str = "bar") -> dict[str, float]:
    """Bar of length L (shape size[0]) glued to a sticky wall at x = 0 with uniform initial velocity v0.

    Exact (1D wave, c = sqrt(M / rho)): v_com / v0 is a triangle wave of period 4 L / c. `period` from the
    zero crossings of v_com; `period_error` |P - 4L/c| / (4L/c); `vcom_error` RMS over frames of
    (v_com - v0 tri(t)) / v0; `energy_error` max |E_total - E0| / E0 (E0 = 1/2 m v0^2)."""
    scene = scene_of(run)
    i, _, o = _obj(run, scene, object)
    L = float(o["shape"]["size"][0])
    c = math.sqrt(wave_modulus(o["material"], modulus) / float(o["material"]["density"]))
    P = 4 * L / c
    t = run["time"].values.astype(float)
    v = run["com_velocity"].isel(object=i, axis=0).values.astype(float)
    v0 = float(o["velocity"][0])
    cr = _crossings(t, v)
    period = 2.0 * float(np.mean(np.diff(cr))) if len(cr) >= 2 else (4.0 * cr[0] if len(cr) else math.nan)
    e = run["total_energy"].values.astype(float)
    return {"period_error": abs(period - P) / P, "vcom_error": float(np.sqrt(np.mean((v - v0 * triangle(t, P)) ** 2)))
            / abs(v0), "energy_error": float(np.max(np.abs(e - e[0])) / abs(e[0])), "period": period,
            "period_exact": P}


# ---------------------------------------------------------------------- sine-mode bar
def _sine_mode(o: dict, L: float) -> tuple[float, float]:
    """(v0, k) of an object's sine `velocity_field` along x, checked to be the first mode of the bar fixed at
    its left end x0 = position - L / 2: sin(pi (x - x0) / 2L)."""
    f = o.get("velocity_field") or {}
    if f.get("type") != "sine" or f.get("axis", "x") != "x":
        raise ValueError("sine_bar: the object needs a velocity_field of type sine along x")
    k = f["wavenumber"] if f.get("wavenumber") is not None else 2 * math.pi / f["wavelength"]
    x0 = float(o["position"][0]) - 0.5 * L
    if abs(k * 2 * L / math.pi - 1) > 1e-6 or abs(f.get("origin", 0.0) - x0) > 1e-9 or f.get("phase", 0.0) != 0:
        raise ValueError(f"sine_bar: the field is not the first mode sin(pi (x - {x0:g}) / 2L) of the bar "
                         f"(L = {L:g} m: wavelength 4 L, origin at the fixed end, phase 0)")
    return float(f["amplitude"][0]), k


@register("sine_bar", units={"period_error": "1", "vcom_error": "1", "displacement_error": "1",
                             "energy_error": "1", "period": "s", "period_exact": "s", "max_cell_travel": "1"})
def sine_bar(run: xr.Dataset, object: str | None = None, modulus: str = "bar") -> dict[str, float]:
    """Bar of length L on [0, L] glued to a sticky wall at x = 0, free at x = L, started in its first mode
    v = v0 sin(pi x / 2L) with no strain (Steffen et al. 2008). Exact (1D wave, c = sqrt(M / rho), linear
    for a nu = 0 corotated bar at any amplitude): u(X, t) = (v0 / w) sin(pi X / 2L) sin(w t), w = pi c / 2L,
    period 4 L / c, v_com = (2 v0 / pi) cos(w t).

    `period` from the zero crossings of v_com; `period_error` |P - 4L/c| / (4L/c); `vcom_error` RMS over
    frames of (v_com - exact) / (2 v0 / pi); `displacement_error` max over snapshots of the RMS over particles
    of (u - exact) / (v0 / w), u = x - X with X the initial position; `energy_error` max |E - E0| / E0;
    `max_cell_travel` the largest displacement amplitude v0 / w in cells (cell crossing adds quadrature error)."""
    scene = scene_of(run)
    i, _, o = _obj(run, scene, object)
    L = float(o["shape"]["size"][0])
    v0, k = _sine_mode(o, L)
    c = math.sqrt(wave_modulus(o["material"], modulus) / float(o["material"]["density"]))
    w, P = k * c, 4 * L / c
    t = run["time"].values.astype(float)
    v = run["com_velocity"].isel(object=i, axis=0).values.astype(float)
    cr = _crossings(t, v)
    period = 2.0 * float(np.mean(np.diff(cr))) if len(cr) >= 2 else (4.0 * cr[0] if len(cr) else math.nan)
    amp = 2 * v0 / math.pi
    vcom = float(np.sqrt(np.mean((v - amp * np.cos(w * t)) ** 2))) / abs(amp)
    sel = run["object"].values == i
    x = run["position"].isel(axis=0).values[:, sel].astype(np.float64)
    ts = run["snapshot_time"].values.astype(float)
    X = x[0] - float(o["position"][0]) + 0.5 * L  # material coordinate from the bar's fixed end
    exact = (v0 / w) * np.sin(k * X)[None, :] * np.sin(w * ts)[:, None]
    disp = float(np.max(np.sqrt(np.mean((x - x[0] - exact) ** 2, axis=1)))) / abs(v0 / w)
    e = run["total_energy"].values.astype(float)
    return {"period_error": abs(period - P) / P, "vcom_error": vcom, "displacement_error": disp,
            "energy_error": float(np.max(np.abs(e - e[0])) / abs(e[0])), "period": period, "period_exact": P,
            "max_cell_travel": abs(v0 / w) / float(run.attrs["dx"])}


# ---------------------------------------------------------------------- wave front
def _front(x: np.ndarray, v: np.ndarray, v0: float, dx: float, level: float) -> float:
    """Leftmost x where the binned mean velocity rises past level * v0 (the wave front leaving x = 0)."""
    edges = np.arange(0.0, x.max() + dx, dx)
    idx = np.clip(np.digitize(x, edges) - 1, 0, len(edges) - 2)
    cnt = np.bincount(idx, minlength=len(edges) - 1)
    mean = np.bincount(idx, weights=v, minlength=len(edges) - 1) / np.maximum(cnt, 1)
    centre = 0.5 * (edges[:-1] + edges[1:])
    ok = cnt > 0
    centre, f = centre[ok], mean[ok] / v0 - level
    above = np.nonzero(f > 0)[0]
    if len(above) == 0 or above[0] == 0:
        return math.nan if len(above) == 0 else float(centre[0])
    j = above[0]
    return float(centre[j - 1] - f[j - 1] * (centre[j] - centre[j - 1]) / (f[j] - f[j - 1]))


@register("wave_front", units={"speed_error": "1", "momentum_speed_error": "1", "speed": "m/s",
                               "speed_exact": "m/s"})
def wave_front(run: xr.Dataset, object: str | None = None, modulus: str = "p_wave", level: float = 0.5,
               window: list[float] | None = None) -> dict[str, float]:
    """Strip of length L moving at v0 away from a sticky wall at x = 0 (a velocity step -v0 at that end).

    The front (where the binned velocity passes level * v0) travels at c = sqrt(M / rho); `speed` is the
    least-squares slope of front position against time for fronts inside `window` (fractions of L, default
    0.15..0.85); `momentum_speed_error` uses p(t) = m v0 (1 - c t / L) instead (integral, smoother)."""
    scene = scene_of(run)
    i, _, o = _obj(run, scene, object)
    L = float(o["shape"]["size"][0])
    c = math.sqrt(wave_modulus(o["material"], modulus) / float(o["material"]["density"]))
    v0 = float(o["velocity"][0])
    dx = float(run.attrs["dx"])
    sel = run["object"].values == i
    ts = run["snapshot_time"].values.astype(float)
    lo, hi = window or (0.15, 0.85)
    pts = []
    for k in range(len(ts)):
        x = run["position"].isel(snapshot=k, axis=0).values[sel].astype(float)
        v = run["velocity"].isel(snapshot=k, axis=0).values[sel].astype(float)
        xf = _front(x, v, v0, dx, level)
        if np.isfinite(xf) and lo * L <= xf <= hi * L:
            pts.append((ts[k], xf))
    speed = float(np.polyfit(*np.asarray(pts).T, 1)[0]) if len(pts) >= 2 else math.nan
    t = run["time"].values.astype(float)
    p = run["momentum"].isel(axis=0).values.astype(float)
    m = float(run["total_mass"].values[0])
    use = t < hi * L / c
    cm = -float(np.polyfit(t[use], p[use], 1)[0]) * L / (m * v0) if use.sum() >= 2 else math.nan
    return {"speed_error": abs(speed - c) / c, "momentum_speed_error": abs(cm - c) / c, "speed": speed,
            "speed_exact": c}


# ---------------------------------------------------------------------- elastic column
@register("elastic_column", units={"settlement_error": "1", "profile_error": "1", "stress_error": "1",
                                   "settlement": "m", "settlement_exact": "m",
                                   "period_error": "1"})
def elastic_column(run: xr.Dataset, object: str | None = None, periods: int | None = None,
                   layers: int = 8) -> dict[str, float]:
    """Column of height H resting on y = 0 between slip side walls, under gravity switched on at t = 0.

    Static answer (uniaxial strain, M = lambda + 2 mu): u(y) = -(rho g / M) (H y - y^2 / 2), top settlement
    rho g H^2 / (2 M), sigma_yy = -rho g (H - y). Undamped, the column oscillates about it; displacements are
    averaged over the longest whole number of fundamental periods (every mode of the column has a whole
    number of periods in it); the period P_h is measured from the top's ringing (`period_error` against
    4 H / c_p). `settlement_error`: particles of the top cell layer against u at their height;
    `profile_error`: RMS over all particles of (u_avg - u) / settlement; `stress_error`: RMS of
    (M du/dy - sigma_yy) / (rho g H) over `layers` layers (du/dy from the layer means)."""
    scene = scene_of(run)
    i, _, o = _obj(run, scene, object)
    mat = o["material"]
    M = wave_modulus(mat, "p_wave")
    rho, g = float(mat["density"]), abs(float(scene["gravity"][1]))
    H = float(o["shape"]["size"][1])
    y_bottom = float(o["position"][1]) - 0.5 * H
    c = math.sqrt(M / rho)
    P = 4 * H / c
    ts = run["snapshot_time"].values.astype(float)
    sel = run["object"].values == i
    y_all = run["position"].isel(axis=1).values[:, sel].astype(float)
    y0 = y_all[0] - y_bottom
    dx = float(run.attrs["dx"])
    top = y0 > H - dx
    u_top = (y_all[:, top] - y_all[0, top]).mean(axis=1)
    # the discrete column rings at its own period P_h (close to, not equal to, P): average over whole
    # measured periods, found from the crossings of u_top about its running mean
    window, P_h = ts[-1], math.nan
    for _ in range(3):
        use = ts <= window + 1e-12
        mean = np.trapezoid(u_top[use], ts[use]) / ts[use][-1]
        cr = _crossings(ts, u_top - mean)
        if len(cr) < 2:
            break
        P_h = 2.0 * float(np.mean(np.diff(cr)))
        k = periods or int(math.floor(ts[-1] / P_h + 1e-9))
        if k < 1:
            raise ValueError(f"elastic_column: the run ({ts[-1]:.3g} s) is shorter than one period ({P_h:.3g} s)")
        window = k * P_h
    use = ts <= window + 1e-12
    y, tw = y_all[use], ts[use]
    # time average over [0, window] by the trapezoid rule, the last interval cut by linear interpolation
    if tw[-1] < window - 1e-12 and use.sum() < len(ts):
        nxt = int(use.sum())
        f = (window - tw[-1]) / (ts[nxt] - tw[-1])
        y = np.vstack([y, y[-1] + f * (y_all[nxt] - y[-1])])
        tw = np.append(tw, window)
    u = y - y[0]
    u_avg = np.trapezoid(u, tw, axis=0) / (tw[-1] - tw[0])
    exact = -(rho * g / M) * (H * y0 - 0.5 * y0 ** 2)
    s_exact = rho * g * H * H / (2 * M)
    settlement = -float(np.mean(u_avg[top]))
    s_top = -float(np.mean(exact[top]))
    edges = np.linspace(0.0, H, layers + 1)
    idx = np.clip(np.digitize(y0, edges) - 1, 0, layers - 1)
    ym = np.array([y0[idx == j].mean() for j in range(layers)])
    um = np.array([u_avg[idx == j].mean() for j in range(layers)])
    strain = np.diff(um) / np.diff(ym)
    yc = 0.5 * (ym[1:] + ym[:-1])
    sigma = M * strain
    s_ref = -rho * g * (H - yc)
    return {"settlement_error": abs(settlement - s_top) / s_top,
            "profile_error": float(np.sqrt(np.mean((u_avg - exact) ** 2))) / s_exact,
            "stress_error": float(np.sqrt(np.mean((sigma - s_ref) ** 2))) / (rho * g * H),
            "settlement": settlement, "settlement_exact": s_exact, "period_error": abs(P_h - P) / P}


# ---------------------------------------------------------------------- spinning disk
@register("spin_drift", units="1")
def spin_drift(run: xr.Dataset) -> dict[str, float]:
    """`angular`: max |L(t) - L(0)| / |L(0)| (L about the origin, with the APIC affine part); `kinetic`:
    1 - K(T) / K(0), the kinetic energy lost (strain energy kept small by a stiff disk)."""
    L = run["angular_momentum"].values.astype(float)
    K = run["kinetic_energy"].values.astype(float)
    return {"angular": float(np.max(np.abs(L - L[0])) / abs(L[0])), "kinetic": float(1.0 - K[-1] / K[0])}


# ---------------------------------------------------------------------- dam break
@register("dam_break", units={"rms": "1", "max": "1", "rms_mm1": "1", "ritter_margin": "1"})
def dam_break(run: xr.Dataset, object: str | None = None, data: str = "mm2", z_max: float | None = None,
              surge: bool = True) -> dict[str, float]:
    """Water column a wide (shape size[0], against the wall x = 0) and 2a tall collapsing on the floor.

    Front Z = x_front / a against Martin & Moyce's T = t sqrt(2 g / a) data (`data` mm1 or mm2) for points
    with Z <= z_max (default: 0.5 a short of the far wall). x_front is the furthest particle (bbox max) plus
    half a particle spacing. `rms`, `max`: RMS and max |Z_sim - Z_exp|; `rms_mm1` against the other series;
    `ritter_margin`: min over the data's time range of (1 + 2 T - Z_sim) (>= 0: slower than the frictionless bound)."""
    scene = scene_of(run)
    i, _, o = _obj(run, scene, object)
    a = float(o["shape"]["size"][0])
    g = abs(float(scene["gravity"][1]))
    width = float(scene["domain"]["size"][0])
    zmax = z_max if z_max is not None else (width - 0.5 * a) / a
    t = run["time"].values.astype(float)
    dim = int(run.attrs["dim"])
    n = int(np.sum(run["object"].values == i))
    half = 0.5 * (a * 2 * a / n) ** (1.0 / dim)
    x = run["bbox_max"].isel(object=i, axis=0).values.astype(float) + half
    T, Z = t * math.sqrt(2 * g / a), x / a

    def err(key: str) -> np.ndarray:
        d = MARTIN_MOYCE[key]
        d = d[(d[:, 1] <= zmax) & (d[:, 0] <= T[-1])]
        return np.interp(d[:, 0], T, Z) - d[:, 1]

    e, e1 = err(data), err("mm1" if data == "mm2" else "mm2")
    inside = (T >= MARTIN_MOYCE[data][0, 0]) & (T <= MARTIN_MOYCE[data][:, 0].max())
    return {"rms": float(np.sqrt(np.mean(e ** 2))), "max": float(np.max(np.abs(e))),
            "rms_mm1": float(np.sqrt(np.mean(e1 ** 2))),
            "ritter_margin": float(np.min((1 + 2 * T - Z)[inside & (Z <= zmax)]))}


# ---------------------------------------------------------------------- granular collapse
@register("granular_runout", units="1")
def granular_runout(run: xr.Dataset, object: str | None = None, quantile: float = 0.995) -> dict[str, float]:
    """Sand column L0 wide (against the wall x = 0) and H0 tall: normalised runout (L_inf - L0) / L0 at the
    last frame, L_inf the `quantile` of the particles' x (a few grains roll ahead of the deposit), against
    l1 a (a = H0 / L0 < 3) with Lube 2005 (l1 = 1.2) and Lajeunesse 2005 (l1 = 1.8). `speed`: max particle
    speed in the last frame over sqrt(g H0) (near 0 once the deposit has stopped)."""
    scene = scene_of(run)
    i, _, o = _obj(run, scene, object)
    L0, H0 = (float(s) for s in o["shape"]["size"][:2])
    aspect = H0 / L0
    sel = run["object"].values == i
    x = run["position"].isel(snapshot=-1, axis=0).values[sel].astype(float)
    L_inf = float(np.quantile(x, quantile))
    r = (L_inf - L0) / L0
    g = abs(float(scene["gravity"][1]))
    return {"runout": r, "aspect": aspect, "lube": LUBE_L1 * aspect, "lajeunesse": LAJEUNESSE_L1 * aspect,
            "error_lube": abs(r - LUBE_L1 * aspect) / (LUBE_L1 * aspect),
            "error_lajeunesse": abs(r - LAJEUNESSE_L1 * aspect) / (LAJEUNESSE_L1 * aspect),
            "speed": float(run["max_speed"].values[-1]) / math.sqrt(g * H0)}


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
