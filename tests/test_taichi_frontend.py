"""The memo on Taichi's source excerpts (engine.taichi_frontend) must give Taichi's own text for every
statement of the engine's kernels: the excerpts end up in the IR, and the IR is the offline cache's key."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = """
import json
import numpy as np
import engine.taichi_frontend as fe
fe.VERIFY = True
from engine import Domain, Elastic, ParticleSet, Simulation, Snow, Water
g = (np.arange(8) + 0.5) / 8 * 0.2
lattice = np.stack([a.ravel() for a in np.meshgrid(g, g, indexing="ij")], axis=1)
objects = [ParticleSet("jelly", lattice + 0.2, Elastic(E=2e4), volume=0.04),
           ParticleSet("snow", lattice + [0.6, 0.3], Snow(E=1.4e5), volume=0.04),
           ParticleSet("water", lattice + [0.4, 0.6], Water(), volume=0.04)]
sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32), objects, threads=1)
frames = list(sim.frames(0.01, 400.0))
print(json.dumps({**fe.STATS, 'sources': fe.SOURCE_STATS}))
"""


def test_memoized_excerpts_are_taichis_own():
    r = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, cwd=ROOT, timeout=900,
                       env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "HOME": str(Path.home()),
                            "MPM_THREADS": "1"})
    assert r.returncode == 0, r.stderr[-3000:]
    stats = json.loads(r.stdout.strip().splitlines()[-1])
    assert stats["misses"] > 500  # every statement of the kernels went through it
    assert stats["hits"] > stats["misses"]  # and most were repeats (inlined funcs, static unrolling)
    assert stats["mismatches"] == 0
    sources = stats["sources"]  # each function's source read once (engine.taichi_frontend.memoize_sources)
    assert sources["misses"] > 20 and sources["hits"] > sources["misses"] and sources["mismatches"] == 0
