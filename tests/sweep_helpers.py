"""Shared set-up of the sweep tests: a tiny 2D scene and experiment files, and a CLI runner."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]

SCENE = {
    "name": "tiny",
    "domain": {"dim": 2, "size": [1.0, 1.0], "n_grid": 16},
    "time": {"duration": 0.1, "fps": 20, "fixed_dt": 2.0e-3},
    "objects": {"block": {"shape": {"type": "box", "size": [0.25, 0.25]}, "position": [0.5, 0.3],
                          "sampling": {"count": 48, "seed": 1},
                          "material": {"type": "elastic", "E": 1.0e3, "nu": 0.3, "density": 1000.0}}},
    "profiles": {"quick": {"time": {"duration": 0.05}}},
}

JET = {"position": [0.3, 0.8], "direction": [1.0, 0.0], "width": 0.05, "speed": 1.0, "rate": 400.0, "stop": 0.15,
       "material": {"type": "water", "bulk_modulus": 2.0e4, "density": 1000.0}}  # an emitter for SCENE

EXPERIMENT = {
    "name": "tiny-sweep",
    "scene": "scene.yaml",
    "sweep": [{"alias": "E", "path": "objects.block.material.E", "values": [1.0e3, 2.0e3]}],
    "metrics": [{"name": "max_speed"}, {"name": "final_time"}, {"name": "energy_drift", "as": "drift"}],
    "record": {"fields": ["position"], "every": 1},
}


def write(tmp: Path, experiment: dict | None = None, scene: dict | None = None, name: str = "exp.yaml") -> Path:
    (tmp / "scene.yaml").write_text(yaml.safe_dump(scene or SCENE, sort_keys=False))
    path = tmp / name
    path.write_text(yaml.safe_dump(experiment or EXPERIMENT, sort_keys=False))
    return path


def env() -> dict:
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    e.pop("MPM_THREADS", None)
    return e


def sweep(*args: str, cwd: Path, timeout: float = 150, **kw) -> subprocess.CompletedProcess:
    """Run the `sweep` CLI in a subprocess (Taichi: one runtime per process)."""
    return subprocess.run([sys.executable, "-m", "experiments.cli", *map(str, args)], cwd=cwd, env=env(),
                          capture_output=True, text=True, timeout=timeout, **kw)
