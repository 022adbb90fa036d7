"""The GPU path (arch=cuda: atomic scatter): agreement with the CPU, and batched worlds on the GPU.

Skipped where Taichi cannot start on CUDA (every CI machine of this project so far). Each arch runs in a
child process of its own (benchmarks/device_run.py): a process's Taichi runtime is fixed at its first start.
"""

import json
import subprocess
import sys

import numpy as np
import pytest
from sweep_helpers import ROOT

from engine.runtime import device_available

pytestmark = pytest.mark.skipif(not device_available("cuda"), reason="no CUDA device")

SCENE = ["--scene", "configs/studies/block_drop.yaml", "--profile", "quick", "--duration", "0.1"]
POINTS = ["--set", "objects.block.material.E=1e4", "--set", "objects.block.material.E=1e5",
          "--set", "objects.block.material.E=1e6"]


def device_run(*args: str) -> dict:
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "device_run.py"), *SCENE, *POINTS, *args],
                         capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def assert_close(a: dict, b: dict, com_atol: float, energy_rtol: float) -> None:
    for pa, pb in zip(a["points"], b["points"], strict=True):
        assert pa["error"] == pb["error"]
        assert pa["substeps"] == pytest.approx(pb["substeps"], rel=0.02)
        np.testing.assert_allclose(pa["com"][-1], pb["com"][-1], atol=com_atol)
        np.testing.assert_allclose(pa["total"], pb["total"], rtol=energy_rtol, atol=1e-6)


def test_cuda_agrees_with_the_cpu():
    cpu, gpu = device_run("--arch", "cpu"), device_run("--arch", "cuda")
    assert gpu["arch"] == "cuda"
    # float32 sums in another order (atomic adds against the CPU's slabs): round-off, grown over 0.1 s of a
    # falling, bouncing block; 0.1 mm in a 0.2 m block and 0.1 % of the energy bound it
    assert_close(cpu, gpu, com_atol=1e-4, energy_rtol=1e-3)


def test_cuda_batch_agrees_with_points_alone():
    alone, batch = device_run("--arch", "cuda"), device_run("--arch", "cuda", "--batch")
    assert batch["arch"] == "cuda" and batch["batch"]
    assert_close(alone, batch, com_atol=1e-4, energy_rtol=1e-3)  # atomics: in the GPU's order each run
