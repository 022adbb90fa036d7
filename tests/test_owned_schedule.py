"""One world on several threads: the pool's threads pinned one per core (engine.cpu_pool) and the substep
as one loop with each thread on its own slabs (engine.owned_schedule). Which thread scatters or gathers
what must change nothing: the results are those of one thread to the bit in 2D (3D: below), with image walls
(pinned threads, the pool's own schedule), when the pool's threads are not pinned, and when there are more runs
of slabs than threads to own them (the runs nobody owns are all taken over by the others: the path a late
or missing thread leaves to them), and with the particles left in their slots at re-binning (engine.owned_rebin
sorts only the index list then). On the owned schedule a launch runs several substeps, with dt, the
re-binning test and the step record on the device (engine.device_clock): the time stepping (every frame's
dt range and CFL numbers, the re-binnings) must be that of the host planning every substep, to the bit.
In 3D one thread and two agree to f32 round-off, not to the bit: the same functions inlined into the
owned loop and into the pool's loops are compiled with fast math, which may contract a sum of products into
fused multiply-adds in one and not the other (here 422 of 648 particles differ, by at most 1.8e-7 m, the
energies by 7e-9 of their value; the same with the code before the launches of several substeps; with
Taichi's fast math off the bits are the same, and the throughput rows 5-20 % slower, so it stays on).
Each case runs in its own process (one Taichi runtime per process)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = """
import json, sys
import numpy as np
exact = sys.argv[7] == "1"
if exact:  # exact arithmetic: Taichi's fast math off (no contraction into fused multiply-adds)
    import taichi as ti
    _init = ti.init
    ti.init = lambda **kw: _init(**dict(kw, fast_math=False))
from engine import Domain, Elastic, Numerics, ParticleSet, Simulation, Snow, Water, runtime
threads, runs, dim, boundary, keep = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
one_a_launch = sys.argv[6] == "1"
n = 10 if dim == 2 else 6
g = (np.arange(n) + 0.5) / n * 0.25
lattice = np.stack([a.ravel() for a in np.meshgrid(*([g] * dim), indexing="ij")], axis=1)
def at(*corner):
    return lattice + np.array(corner + (0.35,) * (dim - 2))
push = np.zeros_like(lattice)
push[:, 0] = 1.5  # the jelly thrown sideways: it travels far enough for re-binnings (3 cells in 2D)
kinds = [Water()] * 3 if exact else [Elastic(E=2e4), Snow(E=1.4e5), Water()]  # (exact: one kind, to compile)
objects = [ParticleSet("jelly", at(0.15, 0.5), kinds[0], volume=0.25 ** dim, velocities=push),
           ParticleSet("snow", at(0.6, 0.5), kinds[1], volume=0.25 ** dim),
           ParticleSet("water", at(0.35, 0.15), kinds[2], volume=0.25 ** dim)]
if keep == "1":  # every re-binning sorts the index list and leaves the particles in their slots
    import engine.upload  # (the value every upload starts a solver from)
    engine.upload.REORDER_MIN = 2**31 - 1
sim = Simulation(Domain(dim=dim, size=(1.0,) * dim, n_grid=32 if dim == 2 else 16), objects,
                 numerics=Numerics(boundary=boundary), threads=threads)
if one_a_launch and sim.solver.many is not None:  # the host plans every substep, as before engine.device_clock
    sim._most_substeps = 1
launches, rebins = [0], [0]
def counted(kernel, count):
    def call(*args):
        count[0] += 1
        return kernel(*args)
    return call
s = sim.solver
if s.many is not None:
    s.many = counted(s.many, launches)
else:
    s.substep = counted(s.substep, launches)
s.rebin = counted(s.rebin, rebins)
frames = list(sim.frames(0.04, 100.0))
owned = sim.solver.scatter.owned
if owned is not None and runs:  # more runs of slabs than pool threads from here on
    owned.n_threads[None] = runs
frames += list(sim.frames(0.08, 100.0))
x = sim.particles(("x", "v"))
slab_order = sim.solver.scatter.order.to_numpy()[:sim.n_active]
marked = None
if owned is not None:  # every slab of every phase claimed or marked in the last generation (none left to a
    claim, last = owned.claim.to_numpy()[:, :, 0], int(owned.gen[None])  # thread held up in an older one)
    marked = bool((claim[:-1].max(axis=0) == last).all() and (claim[-1] == last).all())
    empty = owned.sc.slab_start.to_numpy()[0]
    empty = int((empty[1:owned.sc.n_slabs + 1] == empty[:owned.sc.n_slabs]).sum())
stats = [[f.time, f.stats.substeps, f.stats.dt_min, f.stats.dt_max, f.stats.cfl_wave, f.stats.cfl_advective]
         for f in frames[1:]]
print(json.dumps({"x": x["x"][:sim.n_active].tolist(), "v": x["v"][:sim.n_active].tolist(),
                  "energy": [f.diagnostics["total"] for f in frames], "owned": owned is not None,
                  "stats": stats, "t": sim.t, "steps": sim.step_count, "launches": launches[0],
                  "rebins": rebins[0],
                  "pinned": runtime.info()["pinned_cpus"],
                  "moved": bool((slab_order == np.arange(sim.n_active)).all()), "marked": marked,
                  "empty": empty if owned is not None else None}))
"""


def run(threads: int, runs: int = 0, dim: int = 2, boundary: str = "nodes", pin: bool = True,
        keep: bool = False, one_a_launch: bool = False, exact: bool = False) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPM_PIN_THREADS="1" if pin else "0")
    env.pop("MPM_THREADS", None)
    r = subprocess.run([sys.executable, "-c", SCRIPT, str(threads), str(runs), str(dim), boundary, str(int(keep)),
                        str(int(one_a_launch)), str(int(exact))],
                       capture_output=True, text=True, env=env, cwd=ROOT, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def same(a: dict, b: dict) -> bool:
    return a["x"] == b["x"] and a["v"] == b["v"] and a["energy"] == b["energy"]


def close(a: dict, b: dict) -> bool:
    """The same particles and energies to f32 round-off (3D, one thread against two: see the docstring)."""
    xa, xb, va, vb = np.array(a["x"]), np.array(b["x"]), np.array(a["v"]), np.array(b["v"])
    ea, eb = np.array(a["energy"]), np.array(b["energy"])
    return (xa.shape == xb.shape and np.abs(xa - xb).max() < 1e-5 and np.abs(va - vb).max() < 1e-3
            and np.abs(ea - eb).max() < 1e-6 * np.abs(ea).max())


def same_stepping(a: dict, b: dict) -> bool:
    """The same particles and energies, and the same time stepping (every frame's dt range and CFL numbers,
    the time, the substeps), to the bit."""
    return same(a, b) and all(a[k] == b[k] for k in ("stats", "t", "steps"))


multicore = pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two cores to pin two threads")


@multicore
@pytest.mark.parametrize("dim, boundary", [(2, "nodes"), (2, "image"), (3, "nodes")])
def test_two_pinned_threads_on_their_own_slabs_give_one_threads_bits(dim, boundary):
    one = run(1, dim=dim, boundary=boundary)
    two = run(2, dim=dim, boundary=boundary)
    assert sorted(two["pinned"]) == sorted(os.sched_getaffinity(0))[:2]  # the pool's threads, one per core
    assert not one["owned"]
    assert two["owned"] == (boundary == "nodes")  # image walls keep the pool's schedule (its compile time)
    assert same(one, two) if dim == 2 else close(one, two)
    assert len(one["x"]) == (300 if dim == 2 else 648)
    assert one["launches"] == one["steps"]  # one thread: a launch per substep, dt from the host
    if two["owned"]:  # several substeps a launch, with dt, the re-binning test and the record on the device
        assert two["launches"] < two["steps"] / 4 and two["rebins"] == one["rebins"]
        # every slab claimed or marked in every generation, the empty ones too (this scene leaves some):
        # a thread held up in an older substep takes nothing of the newer one's (unmarked, one held up in
        # the grid update updated the nodes the next box gained: a batch test's alone run, 1 in ~25 runs)
        assert two["marked"] and two["empty"] > 0
        assert two["rebins"] > 0  # launches ended for re-binnings
        planned = run(2, dim=dim, boundary=boundary, one_a_launch=True)  # the host's plan of every substep
        assert planned["launches"] == planned["steps"]
        assert same_stepping(two, planned)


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
def test_every_3d_schedule_adds_in_the_colours_order():
    """3D's four colours of columns (engine.slabs) run as four phases on the owned schedule, as two loops of
    major slabs on the pool's, and in one loop at one thread: each node's sum is added in the same order in
    all three, so with exact arithmetic (fast math off, see the docstring) the bits are the same. (Three
    water bodies: the order of sums is the material's business nowhere, and one kind compiles in a third
    of the time.)"""
    one = run(1, dim=3, exact=True)
    pool = run(2, dim=3, pin=False, exact=True)
    owned = run(2, dim=3, exact=True)
    assert not pool["owned"] and owned["owned"]
    assert same(one, pool) and same(one, owned)


@multicore
def test_particles_left_in_their_slots_change_nothing_either():
    one, two = run(1, keep=True), run(2, keep=True)
    assert two["owned"]
    assert not one["moved"] and not two["moved"]  # P2G read the particles through the slab-sorted index list
    assert same(one, two)
    assert run(2)["moved"]  # (by default the particles are moved: the index list is the identity)
