"""The quick profiles of configs/verification/*.yaml, run through `sweep run`, with assertions on the
error metrics (experiments/metrics/verification.py). Each tolerance is documented beside its assertion:
either a literature/analytic bound or the convergence measured in the full profiles
(results/reference/full/verification_*.csv, docs/verification.md)."""

from __future__ import annotations

import math

import pandas as pd
import pytest
from sweep_helpers import ROOT, sweep

from experiments.metrics.verification import observed_order

CONFIGS = ROOT / "configs" / "verification"


@pytest.fixture(scope="module")
def run_quick(tmp_path_factory):
    cache: dict[str, pd.DataFrame] = {}

    def run(case: str) -> pd.DataFrame:
        if case not in cache:
            out = tmp_path_factory.mktemp(case)
            r = sweep("run", CONFIGS / f"{case}.yaml", "--profile", "quick", "--jobs", "1", "--no-plot", "--out", out,
                      cwd=ROOT, timeout=240)
            assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
            df = pd.read_csv(out / "summary.csv")
            assert (df["status"] == "ok").all(), df[["status", "message"]]
            cache[case] = df
        return cache[case]

    return run


def test_free_fall(run_quick):
    df = run_quick("free_fall")
    fixed = df[df["fixed_dt"].notna()]
    adaptive = df[df["fixed_dt"].isna()].sort_values("n_grid")
    # fixed dt: symplectic Euler reproduces y0 + v0 t + 1/2 g t (t + dt) exactly; what is left is float32
    # round-off, ~N eps with N = 1200 substeps and eps = 6e-8 -> 7e-5 of the drop at most (measured ~1e-6)
    assert (fixed["ff.discrete"] < 7e-5).all()
    # ... and the continuous solution is off by exactly 1/2 g t dt, i.e. dt / T of the drop at t = T
    dt, T = fixed["fixed_dt"].iloc[0], 0.3
    assert fixed["ff.continuous"].to_numpy() == pytest.approx(dt / T, rel=0.02)
    # momentum grows by M g t (float32 sums)
    assert (df["ff.momentum"] < 1e-5).all()
    # adaptive dt ~ dx: first-order convergence to the continuous solution (order 1 +- 0.15)
    order, _ = observed_order(1.0 / adaptive["n_grid"], adaptive["ff.continuous"])
    assert order == pytest.approx(1.0, abs=0.15)


def test_fixed_end_bar(run_quick):
    df = run_quick("fixed_end_bar").sort_values("n_grid")
    fine = df.iloc[-1]
    # period 4 L / c with c = sqrt(E / rho) (nu = 0): 1.7 % off at n_grid 32 in the full sweep, converging
    # at second order (docs/verification.md); 3 % allows the jittered sampling's scatter
    assert fine["bar.period_error"] < 0.03
    # the centre-of-mass velocity converges: observed order >= 1 between n_grid 16 and 32 (measured 1.6)
    order, _ = observed_order(1.0 / df["n_grid"], df["bar.vcom_error"])
    assert order > 1.0
    assert fine["bar.vcom_error"] < 0.12


def test_sine_bar(run_quick):
    df = run_quick("sine_bar").sort_values("n_grid")
    fine = df.iloc[-1]
    # first axial mode of the fixed-free bar (Steffen et al. 2008), image walls, lattice particles, f64: the
    # period and the displacement converge at second order (measured 0.17 % -> 0.043 %, order 2.0; 0.024 ->
    # 0.0064 of the amplitude, order 1.9); with the wall on its nodes only both are first order (1.6 % -> 0.8 %)
    order_p, _ = observed_order(1.0 / df["n_grid"], df["sine.period_error"])
    order_u, _ = observed_order(1.0 / df["n_grid"], df["sine.displacement_error"])
    assert order_p > 1.8 and order_u > 1.7
    assert fine["sine.period_error"] < 1e-3 and fine["sine.displacement_error"] < 0.01
    # v_com = (2 v0 / pi) cos(w t) within 2 % of its amplitude (measured 1.1 %)
    assert fine["sine.vcom_error"] < 0.02


def test_sine_bar_image_wall_is_the_symmetry_plane(run_quick, tmp_path):
    """With image walls the sticky end is exactly the centre of a free-free bar twice as long (no wall at
    all, profile quick_free_free: the coarse quick point's dx and ppc)."""
    fixed = run_quick("sine_bar").sort_values("n_grid").iloc[0]
    r = sweep("run", CONFIGS / "sine_bar.yaml", "--profile", "quick_free_free", "--jobs", "1", "--out", tmp_path,
              cwd=ROOT, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    free = pd.read_csv(tmp_path / "summary.csv").iloc[0]
    assert free["n_grid"] == 2 * fixed["n_grid"] and free["ppc"] == fixed["ppc"]
    for col in ("sine.period_error", "sine.displacement_error", "sine.vcom_error"):  # measured equal to 0.1 %
        assert fixed[col] == pytest.approx(free[col], rel=0.02), col
    # ... while with the wall on its nodes the same bar's period is 9x further off (1.6 %, docs/verification.md)
    assert fixed["sine.period_error"] < 0.003


def test_wave_front(run_quick):
    df = run_quick("wave_front").sort_values("n_grid")
    fine = df.iloc[-1]
    c_p, c_bar = 3.669, math.sqrt(1.0e4 / 1000)
    # the confined strip carries the P wave, not the bar wave (16 % slower): the front speed must be nearer c_p
    assert abs(fine["wave.speed"] - c_p) < 0.5 * abs(c_p - c_bar)
    # front (half-amplitude level) within 4 % of c_p at n_grid 64 (measured 2.4 %, first order);
    # momentum-based speed within 1 % (measured 0.4 %)
    assert fine["wave.speed_error"] < 0.04
    assert fine["wave.momentum_speed_error"] < 0.01
    assert df["wave.speed_error"].iloc[-1] < df["wave.speed_error"].iloc[0]


def test_elastic_column(run_quick):
    df = run_quick("elastic_column").sort_values("n_grid")
    # settlement rho g H^2 / (2 M) with lattice particles and image walls: measured 0.22 % at n_grid 8 with
    # 4 ppc (3.5-3.8 % with jittered particles and walls on their nodes, profile `nodes`): 0.6 % bound
    assert (df["col.settlement_error"] < 0.006).all()
    # the measured settlement is the static one, not the peak of the ringing (2x): within 5 % of 9.11 mm
    assert df["col.settlement"].to_numpy() == pytest.approx(df["col.settlement_exact"].to_numpy(), rel=0.05)
    # sigma_yy = -rho g (H - y) from M du/dy of the averaged displacements: RMS within 3 % of rho g H
    assert (df["col.stress_error"] < 0.03).all()


def test_spinning_disk(run_quick):
    df = run_quick("spinning_disk")
    apic, pic = df[df["transfer"] == "apic"], df[df["transfer"] == "pic"]
    # APIC (MLS-MPM) conserves angular momentum exactly up to float32 round-off (measured < 1e-6)
    assert (apic["spin.angular"] < 1e-4).all()
    # PIC is the control that fails: it loses most of the spin (Jiang et al. 2015)
    assert (pic["spin.angular"] > 0.5).all()


def test_dam_break(run_quick):
    df = run_quick("dam_break")
    row = df.iloc[0]
    # the front never outruns Ritter's frictionless shallow-water bound Z = 1 + 2T over the data's time range
    # (measured margin 1.2-1.5 in Z)
    assert row["dam.ritter_margin"] > 0
    # RMS distance to Martin & Moyce (mm2) below 0.4 in Z at n_grid 32 (measured 0.315 with slip walls and
    # the hydrostatic start, 0.52 with the old separating walls that let the column sink a cell; the
    # inviscid, frictionless model runs ahead of the experiment, see docs/verification.md)
    assert row["dam.rms"] < 0.4


def test_sand_collapse(run_quick):
    row = run_quick("sand_collapse").iloc[0]
    # runout near the experimental band l1 a, l1 = 1.2 (Lube 2005) .. 1.8 (Lajeunesse 2005), widened by 10 %
    # for the definition of the deposit's tip (0.995 quantile of x) and, below, by 20 % for this coarse grid:
    # since the floor holds its face node (and its friction acts there) n_grid 32 gives 1.02 (1.24 before);
    # the runout still grows with resolution (docs/verification.md), so the band is not a convergence claim
    assert 0.8 * row["sand.lube"] <= row["sand.runout"] <= 1.1 * row["sand.lajeunesse"]
    # the deposit has come to rest: max speed below 5 % of sqrt(g H0)
    assert row["sand.speed"] < 0.05
