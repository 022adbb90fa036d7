"""`sweep plot` and the figures `sweep run` leaves beside summary.csv, on the studies' quick sweeps (the
session's `quick` fixture) and on the tiny sweep of sweep_helpers."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image
from sweep_helpers import sweep, write

from experiments.cli import main
from experiments.figures import (
    SHEET_FILE,
    SHEET_MOMENTS,
    _power_of_ten,
    is_log_spaced,
    metric_figure,
    plot_sweep,
    sheet_tiles,
    sweep_units,
)
from experiments.summary import load_meta, table


def _figure_data(d):
    meta = load_meta(d)
    return table(d, meta), list(meta["aliases"]), sweep_units(d)


def test_log_spacing_is_recognised():
    assert is_log_spaced([1e3, 1e4, 1e5, 1e6, 1e7])
    assert is_log_spaced(np.logspace(3, 7, 17))
    assert is_log_spaced([5e2, 5e3, 5e4])
    assert not is_log_spaced(np.linspace(0.1, 1.0, 10))
    assert not is_log_spaced([32, 64, 96])
    assert not is_log_spaced(["water", "snow"])
    assert not is_log_spaced([-1.0, 10.0, 100.0])


def test_sweep_run_leaves_a_figure_per_metric_and_a_sheet_named_before_its_time_line(quick):
    d = quick["youngs_modulus"]
    *_, last, timing = (d.parent / "youngs_modulus.log").read_text().strip().splitlines()
    assert timing.startswith("time:") and "s of it drawing the figures" in timing  # the figures counted
    df, aliases, _ = _figure_data(d)
    metrics = [c for c in df.columns if c.startswith(("contact", "bounce", "max_c"))]
    assert metrics
    for m in metrics:
        assert (d / f"figure_{m}.png").is_file() and f"figure_{m}.png" in last
    assert (d / SHEET_FILE).is_file() and SHEET_FILE in last and str(d) in last.replace("\n", "")
    with Image.open(d / "figure_contact_duration.png") as im:
        assert im.size[0] > 400 and im.size[1] > 300


def test_metric_figure_log_axis_units_and_named_divergence(quick):
    df, aliases, units = _figure_data(quick["youngs_modulus"])
    fig = metric_figure(df, aliases, "contact_duration", units, "ym")
    ax = fig.axes[0]
    assert ax.get_xscale() == "log"  # E is log-spaced
    assert ax.get_xlabel() == "E (Pa)" and ax.get_ylabel() == "contact_duration (s)"
    line = ax.get_lines()[0]
    ok = df[df.status == "ok"].sort_values("E")
    np.testing.assert_allclose(line.get_ydata()[np.isfinite(line.get_ydata())], ok.contact_duration)
    # the collapsed soft block (E = 1e3, check j_range) is marked at its E with the check's name
    notes = [t for t in ax.texts if t.get_text() == "j_range"]
    assert len(notes) == len(df[df.diverged_check == "j_range"]) >= 1
    assert notes[0].xy[0] == pytest.approx(1e3)
    # the log axis's minor grid: a line at 2..9 times every power of ten inside the axis, none outside
    lo, hi = ax.get_xlim()
    minor = sorted(seg[0][0] for c in ax.collections for seg in c.get_segments())
    expected = [k * 10.0**n for n in range(-1, 9) for k in range(2, 10) if lo < k * 10.0**n < hi]
    np.testing.assert_allclose(minor, expected)
    assert len(expected) >= 30  # four decades of E
    # the major labels: the powers of ten inside the axis, as plain text with superscript exponents
    fig.canvas.draw()
    shown = {t.get_position()[0]: t.get_text() for t in ax.get_xticklabels() if lo <= t.get_position()[0] <= hi}
    powers = [10.0**n for n in range(-1, 9) if lo <= 10.0**n <= hi]
    assert sorted(shown) == pytest.approx(powers) and len(powers) >= 4
    assert shown[min(shown)].startswith("10") and "$" not in "".join(shown.values())
    assert shown[min(shown, key=lambda x: abs(x - 1e4))] == "10\u2074"


def test_power_of_ten_labels():
    assert [_power_of_ten(v) for v in (1e3, 1e-2, 1.0, 2e5, 2.5e-4)] == ["10\u00b3", "10\u207b\u00b2", "10\u2070",
                                                                          "2\u00d710\u2075", "2.5\u00d710\u207b\u2074"]
    assert _power_of_ten(999.9999999999) == "10\u00b3" and _power_of_ten(0.0) == _power_of_ten(np.nan) == ""


def test_metric_figure_draws_one_line_per_value_of_the_other_axes(quick):
    df, aliases, units = _figure_data(quick["particle_count"])
    fig = metric_figure(df, aliases, "penetration_depth", units, "pc")
    ax = fig.axes[0]
    assert ax.get_xlabel().startswith("N") and ax.get_xscale() == "log"
    assert ax.get_ylabel() == "penetration_depth (m)"
    labels = {t.get_text() for t in ax.get_legend().get_texts()}
    combos = {f"material={m}, mass_model={k}" for m, k in df[["material", "mass_model"]].drop_duplicates().values}
    assert labels == combos and len(labels) == 6  # 3 materials x 2 mass models


def test_sheet_shows_every_point_at_the_same_moments(quick):
    d = quick["youngs_modulus"]
    df, aliases, _ = _figure_data(d)
    times, images, labels = sheet_tiles(d, df, aliases)
    assert len(times) == SHEET_MOMENTS and times[0] == 0.0
    assert len(images) == len(labels) == SHEET_MOMENTS * len(df)
    rows = [labels[i * SHEET_MOMENTS:(i + 1) * SHEET_MOMENTS] for i in range(len(df))]
    for (_, point), row, imgs in zip(df.iterrows(), rows, np.split(np.array(images), len(df)), strict=True):
        assert all(lbl.startswith(f"E={point.E:.3g}") for lbl in row)
        assert "t = 0 s" in row[0]
        assert not np.array_equal(imgs[0], imgs[-1])  # the block has moved between the first and last tile
    soft = rows[int(np.flatnonzero(df.E.values == 1e3)[0])]
    assert all("[j_range]" in lbl for lbl in soft) and soft[-1].endswith("(end)")  # stopped early, said so
    with Image.open(d / SHEET_FILE) as im:  # 4 columns of 2.4 in panels at 150 dpi
        assert im.size[0] == 4 * 360


def test_sweep_plot_redraws_and_no_plot_skips(tmp_path, capsys):
    f = write(tmp_path)
    r = sweep("run", f, "--out", "out", "--no-plot", cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    out = tmp_path / "out"
    assert not list(out.glob("figure_*.png")) and not (out / SHEET_FILE).exists()
    last = r.stderr.strip().splitlines()[-1]  # the run ends with its timing line, no figures line
    assert last.startswith("time:") and not any(ln.startswith("figures (") for ln in r.stderr.splitlines())
    assert main(["plot", str(out)]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith("figures (") and "figure_max_speed.png" in line and SHEET_FILE in line
    assert (out / "figure_max_speed.png").is_file() and (out / "figure_drift.png").is_file()
    assert sorted(p.name for p in plot_sweep(out, sheet=False)) == sorted(
        p.name for p in out.glob("figure_*.png"))


def test_sweep_plot_of_a_directory_without_a_sweep_exits_2(tmp_path, capsys):
    assert main(["plot", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "not a sweep directory" in err and str(tmp_path) in err
