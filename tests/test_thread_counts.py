"""Thread counts share compiled kernels: Taichi's offline-cache key holds `cpu_max_num_threads`, so a new
thread count used to compile every kernel again (about 20-40 s per structure). engine.runtime sizes the
thread pool by the requested count and keeps the cache-keyed value fixed, so a process with another thread
count above one loads every kernel of its schedule from the cache. One thread compiles its own variant once, every loop
serial (engine.runtime.serial_loops); the results are the same to the bit whatever the thread count."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = """
import sys
import numpy as np
from engine import Domain, Elastic, ParticleSet, Simulation
g = (np.arange(12) + 0.5) / 12 * 0.3 + 0.35
x = np.stack([a.ravel() for a in np.meshgrid(g, g, indexing="ij")], axis=1)
sim = Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=24), [ParticleSet("block", x, Elastic(E=1e4), volume=0.09)],
                 threads=int(sys.argv[1]))
frames = list(sim.frames(0.05, 100.0))
print(repr(float(sim.particles(("x",))["x"][:sim.n_active].sum())), frames[-1].diagnostics["total"])
"""


def run(threads: int, cache: Path) -> str:
    env = dict(os.environ, TI_OFFLINE_CACHE_FILE_PATH=str(cache), PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-c", SCRIPT, str(threads)], capture_output=True, text=True, env=env,
                       cwd=ROOT, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout.strip().splitlines()[-1]


def cached(cache: Path) -> set[str]:
    return {p.name for p in cache.rglob("*.tic")}


def test_a_new_thread_count_compiles_nothing_and_changes_nothing(tmp_path):
    """Thread counts up to the cores share the kernels of the owned schedule (pool threads pinned one per
    core: engine.owned_schedule), counts above them share the pool's own schedule (unpinned: two threads on
    a core must not wait busily on each other), one thread its serial variant; all give the same bits."""
    cache = tmp_path / "ticache"
    cores = len(os.sched_getaffinity(0))
    two = run(2, cache)
    first = cached(cache)
    assert first, "the first process wrote no kernels into its cache"
    if cores >= 3:
        assert run(3, cache) == two
        assert cached(cache) == first  # the 3-thread process compiled no kernel of its own
    over = run(cores + 1, cache)  # more threads than cores: the pool's schedule, compiled once
    assert over == two  # positions and energy identical to the bit
    pool = cached(cache)
    assert run(cores + 2, cache) == two
    assert cached(cache) == pool  # and another count above the cores compiles nothing
    one = run(1, cache)
    serial = cached(cache) - pool
    assert serial, "one thread compiled no serial variant"
    assert one == two
    run(1, cache)
    assert cached(cache) == pool | serial  # and compiles it only once
