"""The owned schedule (engine.owned_schedule) with its threads preempted at random: the bits of one thread.

Two pinned threads share every substep's phases; a thread the host takes off its core mid-phase comes back in
an older substep than the other's. Whatever it then does must change nothing: here two CPU hogs (as many as
the pinned threads; bursts of 0.5-4 ms with short sleeps) preempt the threads at random points while the same
scene runs again and again at two threads, each run against one thread's bits in the same process (the owned
schedule's thread count is a field: the same kernels either way). A falling block changes its grid box from
substep to substep (the slabs with nodes of the box come and go); the 3D cube runs the stress pass and its
fold, with Taichi's fast math off so that one thread and two give the same bits (see test_owned_schedule's
docstring).

Before the skipped slabs were marked with their generation, a thread held up in a grid update updated,
into the next substep's grid, the nodes that the next box had gained: 6 of 2,000 runs of the 2D block
differed on the 2-core machine, 17 of 3,000 in another run (CI: the batch test's run alone, about 1 in 25).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = """
import json, multiprocessing as mp, random, sys, time
import numpy as np
dim, reps = int(sys.argv[1]), int(sys.argv[2])
if dim == 3:  # exact arithmetic: one thread and two to the bit
    import taichi as ti
    _init = ti.init
    ti.init = lambda **kw: _init(**dict(kw, fast_math=False))
from engine import Domain, Elastic, ParticleSet, Simulation, TimeStepping, Walls

def hog(seed):
    r = random.Random(seed)
    while True:
        t = time.perf_counter() + r.uniform(0.0005, 0.004)
        while time.perf_counter() < t:
            pass
        time.sleep(r.uniform(0.0002, 0.003))

def lattice(n, lo, size):
    g = [lo[d] + (np.arange(n) + 0.5) / n * size for d in range(len(lo))]
    return np.stack([a.ravel() for a in np.meshgrid(*g, indexing="ij")], axis=1)

def scene():
    if dim == 2:  # test_batch's first world: a jelly block dropped on separating walls
        x = lattice(14, (0.4, 0.3), 0.2)
        body = ParticleSet("block", x, Elastic(E=1e4, nu=0.3), volume=0.04,
                           velocities=np.tile((0.0, -1.0), (len(x), 1)))
        return Simulation(Domain(dim=2, size=(1.0, 1.0), n_grid=32), [body], walls=Walls.all("separate")), 0.1
    x = lattice(6, (0.3, 0.2, 0.35), 0.25)  # a jelly cube thrown sideways: a costly update, the stress pass
    body = ParticleSet("cube", x, Elastic(E=1e4, nu=0.3), volume=0.25 ** 3,
                       velocities=np.tile((1.5, -1.0, 0.0), (len(x), 1)))
    return Simulation(Domain(dim=3, size=(1.0,) * 3, n_grid=16), [body], walls=Walls.all("separate"),
                      time=TimeStepping(fixed_dt=2e-3)), 0.2

def run(threads):
    sim, duration = scene()
    owned = sim.solver.scatter.owned
    owned.n_threads[None] = threads
    frames = list(sim.frames(duration, 100.0))
    p = sim.particles(("x", "v"))
    return ([np.asarray(f.diagnostics["total"], float) for f in frames], p["x"].copy(), p["v"].copy(),
            sim.step_count)

def same(a, b):
    return (a[3] == b[3] and all(np.array_equal(u, v) for u, v in zip(a[0], b[0], strict=True))
            and np.array_equal(a[1], b[1]) and np.array_equal(a[2], b[2]))

if __name__ == "__main__":
    sim, _ = scene()
    owned, stress = sim.solver.scatter.owned is not None, sim.structure.stress_pass
    one = run(1)
    hogs = [mp.Process(target=hog, args=(i,), daemon=True) for i in range(2)]
    for h in hogs:
        h.start()
    differ = sum(not same(one, run(2)) for _ in range(reps))
    for h in hogs:
        h.terminate()
    print(json.dumps({"owned": owned, "stress_pass": stress, "steps": one[3], "differ": differ}))
"""


def preempted(dim: int, reps: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPM_PIN_THREADS="1", MPM_THREADS="2")
    r = subprocess.run([sys.executable, "-c", SCRIPT, str(dim), str(reps)], capture_output=True, text=True,
                       env=env, cwd=ROOT, timeout=1200)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


multicore = pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two cores to pin two threads")


@multicore
@pytest.mark.parametrize("dim, reps", [(2, 600), pytest.param(2, 5000, marks=pytest.mark.slow),
                                       pytest.param(3, 1000, marks=pytest.mark.slow)])
def test_preempted_threads_give_one_threads_bits(dim, reps):
    """(The default run's 600 found the defect above in about 4 runs of 5; the slow ones' 5,000 always.)"""
    got = preempted(dim, reps)
    assert got["owned"] and got["stress_pass"] == (dim == 3)
    assert got["steps"] > 40
    assert got["differ"] == 0, f"{got['differ']} of {reps} runs at two threads differ from one thread's bits"
