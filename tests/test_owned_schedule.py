"""One world on several threads: the pool's threads pinned one per core (engine.cpu_pool) and the substep
as one loop with each thread on its own slabs (engine.owned_schedule). Which thread scatters or gathers
what must change nothing: the results are those of one thread to the bit, in 2D and 3D, with image walls
(pinned threads, the pool's own schedule), when the pool's threads are not pinned, and when there are more runs
of slabs than threads to own them (the runs nobody owns are all taken over by the others: the path a late
or missing thread leaves to them), and with the particles left in their slots at re-binning (engine.owned_rebin
sorts only the index list then). Each case runs in its own process (one Taichi runtime per process)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = """
import json, sys
import numpy as np
from engine import Domain, Elastic, Numerics, ParticleSet, Simulation, Snow, Water, runtime
threads, runs, dim, boundary, keep = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
n = 10 if dim == 2 else 6
g = (np.arange(n) + 0.5) / n * 0.25
lattice = np.stack([a.ravel() for a in np.meshgrid(*([g] * dim), indexing="ij")], axis=1)
def at(*corner):
    return lattice + np.array(corner + (0.35,) * (dim - 2))
objects = [ParticleSet("jelly", at(0.15, 0.5), Elastic(E=2e4), volume=0.25 ** dim),
           ParticleSet("snow", at(0.6, 0.5), Snow(E=1.4e5), volume=0.25 ** dim),
           ParticleSet("water", at(0.35, 0.15), Water(), volume=0.25 ** dim)]
if keep == "1":  # every re-binning sorts the index list and leaves the particles in their slots
    import engine.upload  # (the value every upload starts a solver from)
    engine.upload.REORDER_MIN = 2**31 - 1
sim = Simulation(Domain(dim=dim, size=(1.0,) * dim, n_grid=32 if dim == 2 else 16), objects,
                 numerics=Numerics(boundary=boundary), threads=threads)
frames = list(sim.frames(0.04, 100.0))
owned = sim.solver.scatter.owned
if owned is not None and runs:  # more runs of slabs than pool threads from here on
    owned.n_threads[None] = runs
frames += list(sim.frames(0.08, 100.0))
x = sim.particles(("x", "v"))
slab_order = sim.solver.scatter.order.to_numpy()[:sim.n_active]
print(json.dumps({"x": x["x"][:sim.n_active].tolist(), "v": x["v"][:sim.n_active].tolist(),
                  "energy": [f.diagnostics["total"] for f in frames], "owned": owned is not None,
                  "pinned": runtime.info()["pinned_cpus"],
                  "moved": bool((slab_order == np.arange(sim.n_active)).all())}))
"""


def run(threads: int, runs: int = 0, dim: int = 2, boundary: str = "nodes", pin: bool = True,
        keep: bool = False) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPM_PIN_THREADS="1" if pin else "0")
    env.pop("MPM_THREADS", None)
    r = subprocess.run([sys.executable, "-c", SCRIPT, str(threads), str(runs), str(dim), boundary, str(int(keep))],
                       capture_output=True, text=True, env=env, cwd=ROOT, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def same(a: dict, b: dict) -> bool:
    return a["x"] == b["x"] and a["v"] == b["v"] and a["energy"] == b["energy"]


multicore = pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two cores to pin two threads")


@multicore
@pytest.mark.parametrize("dim, boundary", [(2, "nodes"), (2, "image"), (3, "nodes")])
def test_two_pinned_threads_on_their_own_slabs_give_one_threads_bits(dim, boundary):
    one = run(1, dim=dim, boundary=boundary)
    two = run(2, dim=dim, boundary=boundary)
    assert sorted(two["pinned"]) == sorted(os.sched_getaffinity(0))[:2]  # the pool's threads, one per core
    assert not one["owned"]
    assert two["owned"] == (boundary == "nodes")  # image walls keep the pool's schedule (its compile time)
    assert same(one, two)
    assert len(one["x"]) == (300 if dim == 2 else 648)


@multicore
def test_unpinned_threads_and_runs_nobody_owns_change_nothing():
    one = run(1)
    unpinned = run(2, pin=False)
    assert not unpinned["owned"] and unpinned["pinned"] == []  # the pool's own schedule
    assert same(one, unpinned)
    orphaned = run(2, runs=5)  # five runs of slabs, two threads: three runs are all taken over
    assert orphaned["owned"]
    assert same(one, orphaned)


@multicore
def test_particles_left_in_their_slots_change_nothing_either():
    one, two = run(1, keep=True), run(2, keep=True)
    assert two["owned"]
    assert not one["moved"] and not two["moved"]  # P2G read the particles through the slab-sorted index list
    assert same(one, two)
    assert run(2)["moved"]  # (by default the particles are moved: the index list is the identity)
