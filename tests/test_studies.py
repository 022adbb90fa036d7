"""The report's studies on their quick profiles: physics, regression on stored metrics, notebooks.

The quick sweeps run once per test session (through the `sweep` CLI, as a user would) into a temporary
directory; the tests then read what was stored.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from experiments import reference as ref
from experiments.config import load_plan
from experiments.summary import table

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ["youngs_modulus", "youngs_modulus_snow", "particle_count"]


@pytest.fixture(scope="session")
def quick(tmp_path_factory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("studies")
    out = {}
    for name in STUDIES:
        d = base / name
        proc = subprocess.run([sys.executable, "-m", "experiments.cli", "run", f"configs/{name}.yaml",
                               "--profile", "quick", "--jobs", "2", "--out", str(d)],
                              cwd=ROOT, capture_output=True, text=True, timeout=1200)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
        out[name] = d
    return out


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
@pytest.mark.parametrize("notebook,env", [
    ("youngs_modulus.ipynb", {"MPM_YOUNGS_MODULUS_DIR": "youngs_modulus", "MPM_SNOW_DIR": "youngs_modulus_snow"}),
    ("particle_count.ipynb", {"MPM_PARTICLE_COUNT_DIR": "particle_count", "MPM_REFINEMENT_DIR": None}),
])
def test_notebook_runs_top_to_bottom_on_quick_results(quick, notebook, env, tmp_path_factory):
    import nbformat
    from nbclient import NotebookClient

    saved = dict(os.environ)
    try:
        for var, name in env.items():
            if name is None:  # the refinement series: a small sweep of its own
                d = tmp_path_factory.mktemp("refine")
                proc = subprocess.run([sys.executable, "-m", "experiments.cli", "run",
                                       "configs/particle_count_refinement.yaml", "--profile", "quick",
                                       "--jobs", "2", "--out", str(d)], cwd=ROOT, capture_output=True,
                                      text=True, timeout=900)
                assert proc.returncode == 0, proc.stdout[-2000:]
                os.environ[var] = str(d)
            else:
                os.environ[var] = str(quick[name])
        nb = nbformat.read(ROOT / "analysis" / notebook, as_version=4)
        NotebookClient(nb, timeout=600, kernel_name="python3",
                       resources={"metadata": {"path": str(ROOT / "analysis")}}).execute()
    finally:
        os.environ.clear()
        os.environ.update(saved)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
