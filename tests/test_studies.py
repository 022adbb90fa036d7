"""The report's studies on their quick profiles: physics, regression on stored metrics, notebooks.

The quick sweeps run once per test session (the `quick` fixture in conftest.py: through the `sweep` CLI, as
a user would) into a temporary directory; the tests then read what was stored.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import STUDIES

from experiments import reference as ref
from experiments.config import load_plan
from experiments.summary import table

ROOT = Path(__file__).resolve().parents[1]


def summary(quick, name) -> pd.DataFrame:
    return table(quick[name])


# ---------------------------------------------------------------- physics of the studies
def test_contact_time_falls_with_E_near_the_half_power_law(quick):
    df = summary(quick, "youngs_modulus").sort_values("E")
    ok = df[df.status == "ok"]
    assert (np.diff(ok.contact_duration.values) < 0).all()  # stiffer blocks leave the floor sooner
    stiff = ok[ok.max_compression > 0.9]
    slope = np.polyfit(np.log10(stiff.E), np.log10(stiff.contact_duration), 1)[0]
    # -1/2 from t_c ~ 2 L / c; the coarse quick grid resolves the contact layer to about one cell, which
    # puts a floor of ~dx / v under t_c at the stiffest point and flattens the slope (measured -0.34)
    assert -0.6 < slope < -0.3
    assert (np.diff(ok.max_compression.values) > 0).all()  # and deform less
    soft = df[df.E < 8e3]
    assert (soft.status == "diverged (expected)").all()  # the collapse is named, not silent


def test_snow_explodes_only_with_the_fixed_time_step(quick):
    df = summary(quick, "youngs_modulus_snow")
    adaptive, fixed = df[df.dt.isna()], df[df.dt.notna()]
    assert (adaptive.status == "ok").all()  # the adaptive step never explodes, at any E
    assert (adaptive.max_cfl <= 0.4 + 1e-6).all()
    stiffest = fixed[fixed.E == fixed.E.max()].iloc[0]
    assert stiffest.status == "diverged (expected)" and stiffest.diverged_check in ("non_finite", "j_range", "cfl",
                                                                                   "outside_domain", "energy")
    assert (adaptive.bounced[adaptive.E <= 1e5] == 0).all()  # soft snow does not bounce


def test_legacy_mass_makes_the_target_denser_with_N_and_consistent_mass_does_not(quick):
    df = summary(quick, "particle_count")
    legacy, consistent = df[df.mass_model == "legacy"], df[df.mass_model == "consistent"]
    assert np.allclose(consistent.mass_factor, 1.0, rtol=1e-4)
    dx = 1.0 / 64  # the quick grid
    k = legacy.N * (dx / 2) ** 2 / 0.25
    # k = N p_vol / V with the sampled count, which `count: N` hits to within 1 % (0.6 % here at N = 5000)
    np.testing.assert_allclose(legacy.mass_factor, k, rtol=0.01)
    for mat in ("elastic", "snow", "water"):
        leg = legacy[legacy.material == mat].sort_values("N")
        assert leg.penetration_depth.iloc[-1] < leg.penetration_depth.iloc[0]  # the report's trend ...
    el = consistent[consistent.material == "elastic"].sort_values("N")
    # ... which the consistent model does not show between the two resolved counts (>= 1 particle per cell)
    d1, d2 = el.penetration_depth.iloc[-2], el.penetration_depth.iloc[-1]
    assert abs(d1 - d2) < 0.5 * max(d1, d2)


# ---------------------------------------------------------------- regression on stored metrics
@pytest.mark.parametrize("name", STUDIES)
def test_metrics_match_the_committed_reference(quick, name):
    plan = load_plan(ROOT / "configs" / f"{name}.yaml", profile="quick")
    new = ref.trim(summary(quick, name), plan.aliases)
    old = ref.read_reference(ref.reference_path(name, "quick"))
    diff = ref.compare(new, old, plan.aliases, ref.load_tolerances(f"{name}-quick"),
                       ref.read_per_point(name, "quick"))
    bad = diff[~diff.ok]
    assert bad.empty, bad.to_string()


def test_a_metric_moved_beyond_its_tolerance_is_caught(quick):
    name = "youngs_modulus"
    plan = load_plan(ROOT / "configs" / f"{name}.yaml", profile="quick")
    new = ref.trim(summary(quick, name), plan.aliases)
    old = ref.read_reference(ref.reference_path(name, "quick"))
    tol = ref.load_tolerances(f"{name}-quick")
    assert "contact_duration" in tol
    moved = old.copy()
    i = moved.contact_duration.notna().idxmax()
    t = tol["contact_duration"]  # the experiment-wide tolerance bounds every per-point one
    moved.loc[i, "contact_duration"] += 2 * (t.abs + t.rel * abs(moved.loc[i, "contact_duration"])) + 1e-12
    diff = ref.compare(new, moved, plan.aliases, tol, ref.read_per_point(name, "quick"))
    assert list(diff[~diff.ok].metric) == ["contact_duration"]


# ---------------------------------------------------------------- notebooks
def execute(notebook: str, env: dict[str, str]):
    """Run analysis/<notebook> top to bottom (nbclient) with these environment variables; its code cells."""
    import nbformat
    from nbclient import NotebookClient

    saved = dict(os.environ)
    try:
        os.environ.update(env)
        nb = nbformat.read(ROOT / "analysis" / notebook, as_version=4)
        NotebookClient(nb, timeout=600, kernel_name="python3",
                       resources={"metadata": {"path": str(ROOT / "analysis")}}).execute()
    finally:
        os.environ.clear()
        os.environ.update(saved)
    cells = [c for c in nb.cells if c.cell_type == "code"]
    errors = [o for c in cells for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors, errors[0]
    return cells


def printed(cells) -> str:
    return "".join(o.get("text", "") for c in cells for o in c.get("outputs", []) if o.get("output_type") == "stream")


@pytest.fixture(scope="session")
def refinement(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("refine")
    proc = subprocess.run([sys.executable, "-m", "experiments.cli", "run", "configs/particle_count_refinement.yaml",
                           "--profile", "quick", "--jobs", "2", "--no-plot", "--out", str(d)], cwd=ROOT,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return d


def test_youngs_modulus_notebook_runs_top_to_bottom_on_quick_results(quick):
    cells = execute("youngs_modulus.ipynb", {"MPM_YOUNGS_MODULUS_DIR": str(quick["youngs_modulus"]),
                                             "MPM_SNOW_DIR": str(quick["youngs_modulus_snow"])})
    text = printed(cells)
    assert "fitted slope of contact duration against E" in text and "Snow with the fixed" in text
    assert "no sweep here yet" not in text


def test_particle_count_notebook_runs_top_to_bottom_on_quick_results(quick, refinement):
    cells = execute("particle_count.ipynb", {"MPM_PARTICLE_COUNT_DIR": str(quick["particle_count"]),
                                             "MPM_REFINEMENT_DIR": str(refinement)})
    assert "observed order of convergence" in printed(cells)


@pytest.mark.parametrize("notebook,present,missing,config,flag", [
    ("youngs_modulus.ipynb", ("MPM_YOUNGS_MODULUS_DIR", "youngs_modulus"), "MPM_SNOW_DIR",
     "configs/youngs_modulus_snow.yaml", "HAVE_SNOW"),
    ("youngs_modulus.ipynb", ("MPM_SNOW_DIR", "youngs_modulus_snow"), "MPM_YOUNGS_MODULUS_DIR",
     "configs/youngs_modulus.yaml", "HAVE_E"),
    ("particle_count.ipynb", ("MPM_PARTICLE_COUNT_DIR", "particle_count"), "MPM_REFINEMENT_DIR",
     "configs/particle_count_refinement.yaml", "HAVE_REFINE"),
])
def test_notebook_with_a_sweep_missing_prints_the_command_that_makes_it(quick, tmp_path, notebook, present,
                                                                        missing, config, flag):
    absent = tmp_path / "not_run_yet"
    cells = execute(notebook, {present[0]: str(quick[present[1]]), missing: str(absent)})
    assert f"sweep run {config} --out {absent}" in printed(cells)  # the command that makes the missing sweep
    guarded = [c for c in cells if c.source.startswith("if HAVE_")]
    skipped = [c for c in guarded if c.source.startswith(f"if {flag}:")]
    assert skipped and not any(c.get("outputs") for c in skipped)  # the missing sweep's cells did nothing
    assert any(c.get("outputs") for c in guarded if c not in skipped)  # the present sweep's cells ran


@pytest.mark.parametrize("notebook", ["verification.ipynb", "speed_vs_error.ipynb"])
def test_verification_notebooks_run_on_the_committed_reference(notebook):
    figures = sorted((ROOT / "docs" / "figures").glob("*.png"))
    before = {f: f.stat().st_mtime_ns for f in figures}
    cells = execute(notebook, {"MPM_EXPORT_FIGURES": ""})
    assert any(o.get("output_type") in ("execute_result", "display_data") for c in cells for o in c.outputs)
    assert {f: f.stat().st_mtime_ns for f in figures} == before  # without MPM_EXPORT_FIGURES nothing is saved
