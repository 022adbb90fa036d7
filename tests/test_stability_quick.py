"""The quick profile of configs/stability.yaml through `sweep run`: every hard case finishes with the adaptive
dt, finite and with bounded energy; the forced oversized dt cases end as expected divergences that name the
failed check."""

from __future__ import annotations

import pandas as pd
import pytest
from sweep_helpers import ROOT, sweep

# "total energy rising above its start plus external work by more than a few percent" (references.md s. 4)
ENERGY_TOL = 0.05
CHECKS = {"non_finite", "j_range", "outside_domain", "cfl", "energy"}  # SimulationDiverged.check values


@pytest.fixture(scope="module")
def summary(tmp_path_factory) -> pd.DataFrame:
    out = tmp_path_factory.mktemp("stability")
    r = sweep("run", ROOT / "configs" / "stability.yaml", "--profile", "quick", "--jobs", "1", "--no-plot",
              "--out", out, cwd=ROOT, timeout=400)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    df = pd.read_csv(out / "summary.csv")
    # read the check names verbatim (no NA guessing)
    df["diverged_check"] = pd.read_csv(out / "summary.csv", usecols=["diverged_check"], keep_default_na=False,
                                       dtype=str)["diverged_check"]
    return df


def test_adaptive_cases_complete_bounded(summary):
    adaptive = summary[~summary["case"].str.startswith("forced_")]
    assert len(adaptive) >= 8
    assert (adaptive["status"] == "ok").all(), adaptive[["case", "status", "message"]]
    assert (adaptive["finite_state"] == 1).all()
    assert (adaptive["energy_excess"] <= ENERGY_TOL).all(), adaptive[["case", "energy_excess"]]
    # the adaptive step keeps the wave CFL at its target 0.4 (never above it)
    assert (adaptive["max_cfl"] <= 0.4 + 1e-6).all()


def test_stiffness_costs_substeps(summary):
    # substeps per simulated second grow as sqrt(E) (references.md s. 3): E x 1e6 -> ~1e3 x the steps
    s = summary.set_index("case")
    rate = s["substeps"] / pd.Series({"elastic_E1e4": 0.40, "elastic_E1e10": 0.10})
    assert 300 < rate["elastic_E1e10"] / rate["elastic_E1e4"] < 3000


def test_forced_dt_diverges_as_expected(summary):
    forced = summary[summary["case"].str.startswith("forced_")]
    assert len(forced) == 2
    assert (forced["status"] == "diverged (expected)").all(), forced[["case", "status", "message"]]
    assert forced["diverged_check"].isin(CHECKS).all()
