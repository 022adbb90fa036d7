"""Verification metrics of elastic bodies against analytic answers: the fixed-end bar, the sine-mode bar,
the wave front in a confined strip, the elastic column under gravity (docs/verification.md)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from . import register
from .verification_common import crossings, object_of, scene_of, wave_modulus

if TYPE_CHECKING:  # (only in annotations: planning a sweep imports every metric, not xarray)
    import xarray as xr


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
    i, _, o = object_of(run, scene, object)
    L = float(o["shape"]["size"][0])
    c = math.sqrt(wave_modulus(o["material"], modulus) / float(o["material"]["density"]))
    P = 4 * L / c
    t = run["time"].values.astype(float)
    v = run["com_velocity"].isel(object=i, axis=0).values.astype(float)
    v0 = float(o["velocity"][0])
    cr = crossings(t, v)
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
    i, _, o = object_of(run, scene, object)
    L = float(o["shape"]["size"][0])
    v0, k = _sine_mode(o, L)
    c = math.sqrt(wave_modulus(o["material"], modulus) / float(o["material"]["density"]))
    w, P = k * c, 4 * L / c
    t = run["time"].values.astype(float)
    v = run["com_velocity"].isel(object=i, axis=0).values.astype(float)
    cr = crossings(t, v)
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
    i, _, o = object_of(run, scene, object)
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
def column_reference(o: dict, y0: np.ndarray, rho: float, g: float, M: float) -> tuple[np.ndarray, float]:
    """(Y, H0): each particle's height in the unloaded column (m above its floor) and that column's height.

    Started unloaded (the default) the initial heights are Y and H0 is the shape's height. Started settled
    (`self_weight: confined`, experiments.scene.initial_state.confined_column_F) the shape is the loaded
    column of height h with the stretch s(y) = sqrt(1 - 2 k (h - y)), k = rho g / M; then
    Y = (s(y) - s(0)) / k and H0 = (1 - s(0)) / k, which the static answer below maps back to y."""
    h = float(o["shape"]["size"][1])
    if o.get("self_weight") is None:
        return y0, h
    k = rho * g / M
    s = np.sqrt(1.0 - 2.0 * k * (h - y0))
    s0 = math.sqrt(1.0 - 2.0 * k * h)
    return (s - s0) / k, (1.0 - s0) / k


def whole_periods(ts: np.ndarray, u_top: np.ndarray, periods: int | None = None) -> tuple[float, float]:
    """(window, P_h): the longest whole number of the ringing's measured periods P_h in the run, found from
    the crossings of u_top about its running mean (the discrete column rings at its own period, close to,
    not equal to, 4 H / c_p); `periods` fixes the number."""
    window, P_h = ts[-1], math.nan
    for _ in range(3):
        use = ts <= window + 1e-12
        mean = np.trapezoid(u_top[use], ts[use]) / ts[use][-1]
        cr = crossings(ts, u_top - mean)
        if len(cr) < 2:
            break
        P_h = 2.0 * float(np.mean(np.diff(cr)))
        k = periods or int(math.floor(ts[-1] / P_h + 1e-9))
        if k < 1:
            raise ValueError(f"elastic_column: the run ({ts[-1]:.3g} s) is shorter than one period ({P_h:.3g} s)")
        window = k * P_h
    return window, P_h


@register("elastic_column", units={"settlement_error": "1", "profile_error": "1", "stress_error": "1",
                                   "settlement": "m", "settlement_exact": "m",
                                   "period_error": "1", "max_speed": "1"})
def elastic_column(run: xr.Dataset, object: str | None = None, periods: int | None = None,
                   layers: int = 8) -> dict[str, float]:
    """Column of height H resting on y = 0 between slip side walls, under gravity switched on at t = 0.

    Static answer (uniaxial strain, M = lambda + 2 mu): u(Y) = -(rho g / M) (H Y - Y^2 / 2) at the height Y in
    the unloaded column, top settlement rho g H^2 / (2 M), sigma_yy = -rho g (H - Y) (for the corotated law
    exact at any strain in the nominal stress). Started unloaded, the column oscillates about it;
    displacements are averaged over the longest whole number of fundamental periods (every mode of the
    column has a whole number of periods in it); the period P_h is measured from the top's ringing
    (`period_error` against 4 H / c_p). Started settled (`self_weight: confined`) there is no ringing to
    measure (`period_error` NaN) and the average is over the whole run. `settlement_error`: particles of the
    top cell layer against u at their height; `profile_error`: RMS over all particles of (u_avg - u) /
    settlement; `stress_error`: RMS of (M du/dY - sigma_yy) / (rho g H) over `layers` layers (du/dY from the
    layer means, of the run and of the exact u alike); `max_speed`: the largest particle speed over the
    frames after t = 0, over sqrt(g H)."""
    scene = scene_of(run)
    i, _, o = object_of(run, scene, object)
    mat = o["material"]
    M = wave_modulus(mat, "p_wave")
    rho, g = float(mat["density"]), abs(float(scene["gravity"][1]))
    y_bottom = float(o["position"][1]) - 0.5 * float(o["shape"]["size"][1])
    ts = run["snapshot_time"].values.astype(float)
    sel = run["object"].values == i
    y_all = run["position"].isel(axis=1).values[:, sel].astype(float)
    y0, H = column_reference(o, y_all[0] - y_bottom, rho, g, M)
    P = 4 * H / math.sqrt(M / rho)
    dx = float(run.attrs["dx"])
    top = y0 > H - dx
    u_top = (y_all[:, top] - y_all[0, top]).mean(axis=1)
    settled = o.get("self_weight") is not None
    window, P_h = (ts[-1], math.nan) if settled else whole_periods(ts, u_top, periods)
    use = ts <= window + 1e-12
    y, tw = y_all[use], ts[use]
    # time average over [0, window] by the trapezoid rule, the last interval cut by linear interpolation
    if tw[-1] < window - 1e-12 and use.sum() < len(ts):
        nxt = int(use.sum())
        f = (window - tw[-1]) / (ts[nxt] - tw[-1])
        y = np.vstack([y, y[-1] + f * (y_all[nxt] - y[-1])])
        tw = np.append(tw, window)
    u = y - (y_bottom + y0 if settled else y[0])
    u_avg = np.trapezoid(u, tw, axis=0) / (tw[-1] - tw[0])
    exact = -(rho * g / M) * (H * y0 - 0.5 * y0 ** 2)
    s_exact = rho * g * H * H / (2 * M)
    settlement = -float(np.mean(u_avg[top]))
    s_top = -float(np.mean(exact[top]))
    edges = np.linspace(0.0, H, layers + 1)
    idx = np.clip(np.digitize(y0, edges) - 1, 0, layers - 1)
    ym = np.array([y0[idx == j].mean() for j in range(layers)])
    um = np.array([u_avg[idx == j].mean() for j in range(layers)])
    sigma = M * np.diff(um) / np.diff(ym)
    # the reference through the same layer means: exact for any layout of the particles (the midpoint value
    # -rho g (H - y_c) is exact only where every layer holds the same rows, as on the unloaded lattice; on
    # the settled start's rows, uneven in Y, it differed by up to 5e-4 of rho g H)
    ue = np.array([exact[idx == j].mean() for j in range(layers)])
    s_ref = M * np.diff(ue) / np.diff(ym)
    t, speed = run["time"].values, run["max_speed"].values.astype(float)
    return {"settlement_error": abs(settlement - s_top) / s_top,
            "profile_error": float(np.sqrt(np.mean((u_avg - exact) ** 2))) / s_exact,
            "stress_error": float(np.sqrt(np.mean((sigma - s_ref) ** 2))) / (rho * g * H),
            "settlement": settlement, "settlement_exact": s_exact, "period_error": abs(P_h - P) / P,
            "max_speed": float(np.max(speed[t > 0])) / math.sqrt(g * H)}
