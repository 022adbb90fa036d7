"""Shared test set-up: one Taichi CPU runtime per test process, two threads at most; the studies' quick
sweeps, run once per session."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

os.environ.setdefault("MPM_THREADS", "2")
os.environ.setdefault("MPLBACKEND", "Agg")

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ["youngs_modulus", "youngs_modulus_snow", "particle_count"]


@pytest.fixture(scope="session")
def quick(tmp_path_factory) -> dict[str, Path]:
    """The quick sweeps of the studies, run through the CLI (figures included); each one's output (stderr)
    is kept beside its directory as <name>.log."""
    base = tmp_path_factory.mktemp("studies")
    out = {}
    for name in STUDIES:
        d = base / name
        proc = subprocess.run([sys.executable, "-m", "experiments.cli", "run", f"configs/{name}.yaml",
                               "--profile", "quick", "--jobs", "2", "--out", str(d)],
                              cwd=ROOT, capture_output=True, text=True, timeout=1200)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
        (base / f"{name}.log").write_text(proc.stderr)  # the run prints its progress and summary there
        out[name] = d
    return out
