"""The Dask executor (LocalCluster) gives the same summary as the local executor."""

from __future__ import annotations

import pandas as pd
import pytest
from sweep_helpers import sweep, write

pytest.importorskip("distributed")


def test_dask_matches_local(tmp_path):
    f = write(tmp_path)
    local = sweep("run", f, "--jobs", "2", "--out", "local", cwd=tmp_path)
    assert local.returncode == 0, local.stderr
    r = sweep("run", f, "--jobs", "2", "--out", "dask", "--executor", "dask", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    a = pd.read_csv(tmp_path / "local" / "summary.csv").drop(columns=["wall_time"])
    b = pd.read_csv(tmp_path / "dask" / "summary.csv").drop(columns=["wall_time"])
    pd.testing.assert_frame_equal(a, b)  # same points, same statuses, bit-identical metrics (1 thread each)
    assert sorted(p.name for p in (tmp_path / "dask" / "points").iterdir()) == sorted(a["point"])
