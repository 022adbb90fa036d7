"""Figures of a stored sweep: one PNG per metric against the swept axes, and a contact sheet of snapshots.

    paths = plot_sweep("results/youngs_modulus")   # DIR/figure_<metric>.png ..., DIR/snapshots.png

Each metric figure puts the axis with the most numeric values on x (log-scaled when its values are
log-spaced), draws one line per value of the other axes, marks the points that diverged at their x with
the name of the failed check, and labels both axes with the units stored in metrics.nc. The contact sheet
shows every point (a row) at the same moments of simulated time (the columns).
"""

from __future__ import annotations

import math
import os
import re
import textwrap
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from . import points
from .api import open_sweep
from .render.outputs import frame_width
from .status import DIVERGED, EXPECTED, FAILED
from .storage import RUN_FILE
from .summary import load_meta, table

FIGURE_PREFIX = "figure_"
SHEET_FILE = "snapshots.png"
SHEET_MOMENTS = 4
SHEET_MAX_POINTS = 40
SHEET_PANEL = 2.4  # inches a panel of the contact sheet (360 px at its 150 dpi)
SHEET_TILE = 2 * frame_width(SHEET_PANEL)  # px a tile is drawn wide: twice its frame in the sheet, halved there
# (each pixel the mean of four: smooth, antialiased)
LINE_STYLES = ("-", "--", ":", "-.")
GRID_COLOR = "#b0b0b0"  # matplotlib's default grid colour


def is_log_spaced(values) -> bool:
    """True for positive numbers spread over at least a decade more evenly in log than in linear steps."""
    v = np.unique(np.asarray([x for x in values if _number(x)], float))
    if len(v) < 2 or (v <= 0).any() or v[-1] / v[0] < 10:
        return False
    if len(v) == 2:
        return v[-1] / v[0] >= 100
    lin, log = np.diff(v), np.diff(np.log(v))
    return np.std(log) / np.mean(log) < np.std(lin) / np.mean(lin)


def _number(x) -> bool:
    return isinstance(x, int | float | np.number) and not isinstance(x, bool | np.bool_) and math.isfinite(x)


def _label(name: str, units: str) -> str:
    return name if units in ("", "1", "-", "unknown") else f"{name} ({units})"


def _fmt(v) -> str:
    """An axis value for labels: numbers to 3 digits, a null axis value (NaN in the table) as None."""
    if isinstance(v, float) and math.isnan(v):
        return "None"
    return f"{v:.3g}" if _number(v) else str(v)


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "_", name).strip("_")


def x_axis(df, aliases: list[str]) -> str:
    """The alias drawn on x: the numeric one with the most distinct values (else the first alias)."""
    numeric = [a for a in aliases if df[a].map(lambda x: _number(x) or x is None).all() and df[a].notna().any()]
    pool = numeric or aliases
    return max(pool, key=lambda a: df[a].nunique())


def shown_aliases(df, aliases: list[str]) -> list[str]:
    """The aliases worth naming: those that vary, less zip partners (an alias whose value follows from an
    alias before it, e.g. `target_material` zipped with `material`)."""
    keep: list[str] = []
    for a in aliases:
        values = df[a].astype(str)
        if values.nunique() < 2:
            continue
        if any((values.groupby(df[b].astype(str)).nunique() == 1).all() for b in keep):
            continue
        keep.append(a)
    return keep


def metric_columns(df, aliases: list[str]) -> list[str]:
    skip = {*aliases, "status", "wall_time", "substeps", "diverged_check", "diverged_time", "point", "message"}
    return [c for c in df.columns if c not in skip and df[c].dtype.kind in "fiu" and df[c].notna().any()]


def _x_positions(df, x: str) -> tuple[np.ndarray, list | None]:
    """Plot positions of the x alias: the values themselves, or category indices with their labels."""
    vals = df[x].tolist()
    if all(_number(v) for v in vals):
        return np.asarray(vals, float), None
    cats = list(dict.fromkeys(map(str, vals)))
    return np.asarray([cats.index(str(v)) for v in vals], float), cats


def metric_figure(df, aliases: list[str], metric: str, units: dict[str, str], title: str) -> Figure:
    """One metric against the x axis, one line per combination of the other aliases; diverged points marked."""
    x = x_axis(df, aliases)
    others = [a for a in shown_aliases(df, [x, *[a for a in aliases if a != x]]) if a != x]
    log = is_log_spaced(df[x].tolist())
    pos, cats = _x_positions(df, x)
    fig = Figure(figsize=(6.4, 4.2), dpi=110, constrained_layout=True)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    groups = df.groupby(others, dropna=False, sort=False) if others else [((), df)]
    for k, (key, sub) in enumerate(groups):
        key = key if isinstance(key, tuple) else (key,)
        order = np.argsort(pos[sub.index.to_numpy()], kind="stable")
        rows = sub.iloc[order]
        xs = pos[rows.index.to_numpy()]
        label = ", ".join(f"{a}={_fmt(v)}" for a, v in zip(others, key, strict=True)) or None
        line, = ax.plot(xs, rows[metric].to_numpy(float), marker="o", ms=4,
                        ls=LINE_STYLES[(k // 10) % len(LINE_STYLES)], label=label)
        bad = rows["status"].isin((DIVERGED, EXPECTED, FAILED)).to_numpy()
        for xv, (_, row) in zip(xs[bad], rows[bad].iterrows(), strict=True):
            check = row["diverged_check"] if isinstance(row["diverged_check"], str) else row["status"]
            ax.plot([xv], [0.03], marker="x", ms=8, mew=2, color=line.get_color(),
                    transform=ax.get_xaxis_transform(), clip_on=False)
            ax.annotate(check, (xv, 0.06), xycoords=ax.get_xaxis_transform(), rotation=90, fontsize=7,
                        ha="center", va="bottom", color=line.get_color())
    if log:
        ax.set_xscale("log")
    if cats is not None:
        ax.set_xticks(range(len(cats)), cats)
    values = df[metric].to_numpy(float)
    finite = values[np.isfinite(values)]
    if len(finite) > 1 and (finite > 0).all() and finite.max() / finite.min() > 100:
        ax.set_yscale("log")
    ax.set_xlabel(_label(x, units.get(x, "")))
    ax.set_ylabel(_label(metric, units.get(metric, "")))
    n_bad = int(df["status"].isin((DIVERGED, EXPECTED, FAILED)).sum())
    ax.set_title(f"{title}: {metric}" + (f"   (x: {n_bad} diverged/failed, check named)" if n_bad else ""),
                 fontsize=9)
    ax.grid(True, alpha=0.25)
    _log_minor_grid(ax)
    if others:
        ax.legend(fontsize=7, title=", ".join(others), title_fontsize=7)
    return fig


def _log_minor_grid(ax) -> None:
    """The minor grid of the log-scaled axes (2..9 times each power of ten), drawn as one line collection
    per axis with the minor tick marks off: the same lines as `grid(which="both")`, without the forty-odd
    minor Tick objects (two lines and two texts each) that it laid out twice a figure, about 40 % of the
    metric figures' drawing time; and their major labels as plain text (`_power_of_ten`)."""
    from matplotlib.collections import LineCollection
    from matplotlib.ticker import FuncFormatter, LogLocator

    for axis, log, lims in ((0, ax.get_xscale() == "log", ax.get_xlim()), (1, ax.get_yscale() == "log", ax.get_ylim())):
        if not log:
            continue
        lo, hi = sorted(lims)
        at = [t for t in LogLocator(subs=np.arange(2, 10)).tick_values(lo, hi) if lo < t < hi]
        segments = [[(t, 0), (t, 1)] if axis == 0 else [(0, t), (1, t)] for t in at]
        transform = ax.get_xaxis_transform() if axis == 0 else ax.get_yaxis_transform()
        grid = LineCollection(segments, transform=transform, colors=GRID_COLOR, linewidths=0.6, alpha=0.25,
                              zorder=0.5)
        ax.add_collection(grid, autolim=False)
        (ax.xaxis if axis == 0 else ax.yaxis).set_major_formatter(FuncFormatter(_power_of_ten))
    ax.minorticks_off()
    ax.set_xlim(ax.get_xlim())  # as autoscaled before the grid was added
    ax.set_ylim(ax.get_ylim())


_SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")


def _power_of_ten(value: float, _pos=None) -> str:
    """A log axis' major tick label as plain text, 10 and a superscript exponent ("10\u00b3", "10\u207b\u00b2"):
    what matplotlib's default labels show, without its mathtext parser (a third of a metric figure's drawing
    time: every label parsed at each of the figure's draws)."""
    if not value > 0 or not math.isfinite(value):
        return ""
    exponent = math.floor(math.log10(value) + 1e-9)
    mantissa = value / 10.0**exponent
    power = "10" + str(exponent).translate(_SUPERSCRIPT)
    if abs(mantissa - 1.0) < 1e-9:
        return power
    return f"{mantissa:.3g}\u00d7{power}"  # a short axis' ticks between the powers: 2x10^5 as matplotlib writes it


def plot_metric(df, aliases: list[str], metric: str, units: dict[str, str], path: Path, title: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    metric_figure(df, aliases, metric, units, title).savefig(path)
    return path


def sweep_units(sweep_dir: Path) -> dict[str, str]:
    ds = open_sweep(sweep_dir)
    return {name: str(var.attrs.get("units", "")) for name, var in {**ds.coords, **ds.data_vars}.items()}


def _point_tiles(run_file: Path, times: np.ndarray, width: int,
                 canvases: dict | None = None) -> list[tuple[np.ndarray, float]]:
    """The run's snapshots nearest to each of `times`, drawn as `sweep scene` draws them, with their times.
    `canvases`: figures already made, by domain and particle spacing, to draw on again (a sweep's points
    mostly share their domain: making the figure is 20 ms a point, a quarter of drawing its tiles)."""
    from .render import Canvas, Colorer, from_run

    src = from_run(run_file)
    try:
        key = (tuple(np.asarray(src.size, float).tolist()), float(src.spacing), width)
        canvas = (canvases or {}).get(key) or Canvas(src.size, src.spacing, width=width)
        if canvases is not None:
            canvases[key] = canvas
        colorer = Colorer(src, "object")
        tiles = []
        for t in times:
            i = int(np.argmin(np.abs(src.times - t)))
            x = src.position(i)
            keep = np.isfinite(x).all(axis=1)
            tiles.append((canvas.render(x[keep], colorer(i, keep)), float(src.times[i])))
        return tiles
    finally:
        src.close()


def _end_time(run_file: Path) -> float | None:
    from .run_file_reader import last_snapshot_time

    return last_snapshot_time(run_file)


def sheet_tiles(sweep_dir: Path, df, aliases: list[str], moments: int = SHEET_MOMENTS,
                width: int = SHEET_TILE) -> tuple[np.ndarray, list[np.ndarray], list[str]] | None:
    """The contact sheet's moments and its tiles (row by row: the first SHEET_MAX_POINTS points, each at
    every moment) with their labels; None when no point stored snapshots. The moments run from 0 to the end
    of the longest run; a run that ended earlier shows its last snapshot, labelled "(end)"."""
    rows = df.head(SHEET_MAX_POINTS)
    aliases = shown_aliases(df, aliases) or aliases[:1]
    files = [points.point_dir(sweep_dir, key) / RUN_FILE for key in rows["point"]]
    ends = [_end_time(f) if f.is_file() else None for f in files]
    if all(e is None for e in ends):
        return None
    times = np.linspace(0.0, max(e for e in ends if e is not None), moments)
    images, labels, blank, canvases = [], [], None, {}
    for (_, row), f, end in zip(rows.iterrows(), files, ends, strict=True):
        name = textwrap.fill(", ".join(f"{a}={_fmt(row[a])}" for a in aliases), 26)
        check = row["diverged_check"] if isinstance(row["diverged_check"], str) else row["status"]
        status = "" if row["status"] == "ok" else f"[{check}] "
        tiles = _point_tiles(f, times, width, canvases) if end is not None else [(None, math.nan)] * len(times)
        for t, (image, shown) in zip(times, tiles, strict=True):
            if image is None:
                images.append(None)
                labels.append(f"{name}\n{status}no stored run")
                continue
            blank = np.full_like(image, 16) if blank is None else blank
            images.append(image)
            late = end < t - 1e-9 and shown >= end  # the run stopped before this moment
            labels.append(f"{name}\n{status}t = {shown:.3g} s" + (" (end)" if late else ""))
    return times, [blank if im is None else im for im in images], labels


def contact_sheet_of_sweep(sweep_dir: Path, df, aliases: list[str], path: Path, title: str,
                           moments: int = SHEET_MOMENTS, width: int = SHEET_TILE) -> Path | None:
    """Rows: points; columns: the same moments of simulated time (see `sheet_tiles`)."""
    from .render import contact_sheet

    tiles = sheet_tiles(sweep_dir, df, aliases, moments, width)
    if tiles is None:
        return None
    times, images, labels = tiles
    n = min(len(df), SHEET_MAX_POINTS)
    shown_points = f"{n} of {len(df)} points" if n < len(df) else f"{len(df)} points"
    return contact_sheet(path, images, labels, columns=len(times), panel_width=SHEET_PANEL,
                         title=f"{title}: {shown_points}, snapshots at the same moments")


def _beside():
    """A one-process pool forked from this one, to draw metric figures while this process draws the
    contact sheet (about 2 s each for the main job); None where forking is not safe or would not help: no
    fork start method, one core, or other threads running (a fork copies their locks, not them)."""
    import multiprocessing
    import threading
    from concurrent.futures import ProcessPoolExecutor

    if ("fork" not in multiprocessing.get_all_start_methods() or (os.cpu_count() or 1) < 2
            or threading.active_count() > 1):
        return None
    return ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork"))


def plot_sweep(sweep_dir: str | os.PathLike, *, sheet: bool = True) -> list[Path]:
    """Write every metric figure and the snapshot contact sheet next to DIR/summary.csv; return their paths.
    Where it can fork, a second process draws the metric figures in turn while this one draws the sheet,
    then this one draws, from the last, those the other has not begun."""
    sweep_dir = Path(sweep_dir)
    meta = load_meta(sweep_dir)
    aliases = list(meta["aliases"])
    df = table(sweep_dir, meta)
    units = sweep_units(sweep_dir)
    title = meta.get("name", sweep_dir.name) + (f" ({meta['profile']})" if meta.get("profile") else "")
    jobs = [(m, sweep_dir / f"{FIGURE_PREFIX}{_safe(m)}.png") for m in metric_columns(df, aliases)] if aliases else []
    pool = _beside() if jobs and sheet else None
    try:
        futures = [pool.submit(plot_metric, df, aliases, m, units, p, title) for m, p in jobs] if pool else []
        path = contact_sheet_of_sweep(sweep_dir, df, aliases, sweep_dir / SHEET_FILE, title) if sheet else None
        mine = len(jobs)  # jobs[mine:] are this process's
        while mine > 0 and (not futures or futures[mine - 1].cancel()):
            mine -= 1
        for m, p in jobs[mine:]:
            plot_metric(df, aliases, m, units, p, title)
        written = [f.result() for f in futures[:mine]] + [p for _, p in jobs[mine:]]
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return written + ([path] if path is not None else [])


def describe(paths: list[Path]) -> str:
    """One line naming the figures (`sweep plot` prints it; `sweep run` ends with it)."""
    if not paths:
        return "figures: none (no metric values and no stored snapshots yet)"
    return f"figures ({len(paths)}) in {paths[0].parent}: " + ", ".join(p.name for p in paths)


def plot_after_run(sweep_dir: str | os.PathLike) -> str:
    """plot_sweep for the end of `sweep run`: the line naming the figures, or why there are none (a plotting
    error does not undo a finished sweep; `sweep plot DIR` retries)."""
    try:
        return describe(plot_sweep(sweep_dir))
    except Exception as err:  # noqa: BLE001 - reported on the run's last line
        return f"figures: failed ({type(err).__name__}: {err}); retry with `sweep plot {sweep_dir}`"


__all__ = ["FIGURE_PREFIX", "SHEET_FILE", "contact_sheet_of_sweep", "describe", "is_log_spaced", "metric_figure",
           "plot_after_run", "plot_metric", "plot_sweep", "sheet_tiles", "shown_aliases", "sweep_units",
           "x_axis"]
