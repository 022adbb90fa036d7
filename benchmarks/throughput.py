"""Throughput of the engine against Taichi's own MPM examples, measured in the same invocation.

Each measurement runs in its own process (one Taichi runtime per process) with the same CPU thread
count; reference and engine runs alternate, and the median of the repeats is reported. Rows:

- mixed:  mpm128's scene (water, jelly, snow blocks; 9,000 particles; 128^2 grid; fixed dt 1e-4)
- water:  the same 9,000 particles all water, against the same mpm128 kernel (all-water reset)
- 3d:     mpm3d's scene (8,192 particles, 32^3 grid, dt 4e-4)
- scale-Q: mpm128 at quality Q (9e3 Q^2 particles, 128 Q grid, dt 1e-4 / Q) for the cost growth

Metric: particle-substeps per second (taichi_benchmark's). The last line printed is one JSON object.

    python benchmarks/throughput.py --threads 1 2 --repeats 3
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROWS = {"mixed": dict(example="mpm128.py", quality=1), "water": dict(example="mpm128.py", quality=1),
        "3d": dict(example="mpm3d.py"), "scale-1": dict(example="mpm128.py", quality=1),
        "scale-3": dict(example="mpm128.py", quality=3), "scale-10": dict(example="mpm128.py", quality=10)}
PAD = 3  # both examples apply walls on the 3 outermost grid nodes


def example_source(name: str) -> str:
    import taichi

    return (Path(taichi.__file__).parent / "examples" / "simulation" / name).read_text()


# ---------------------------------------------------------------- reference (Taichi's example)
def run_reference(row: str, threads: int, substeps: int) -> dict:
    spec = ROWS[row]
    src = example_source(spec["example"])
    src = src.replace("ti.init(arch=ti.gpu)", f"ti.init(arch=ti.cpu, cpu_max_num_threads={threads})")
    if spec["example"] == "mpm128.py":
        src = src.replace("quality = 1 ", f"quality = {spec['quality']} ")
        src = src.split('print("[Hint]')[0]  # cut the GUI loop away
    else:
        src = src.split("def T(a):")[0]
    import runpy
    import tempfile

    # Taichi reads kernel source from the file, so the trimmed example is written out and run from there
    path = Path(tempfile.mkdtemp()) / f"reference_{spec['example']}"
    path.write_text(src)
    ns = runpy.run_path(str(path), run_name="reference")
    ti = ns["ti"]
    if spec["example"] == "mpm128.py":
        ns["reset"]()
        ns["gravity"][None] = [0, -1]
        if row == "water":
            ns["material"].fill(0)
        n = ns["n_particles"]
    else:
        ns["init"]()
        n = ns["n_particles"]
    for _ in range(20):
        ns["substep"]()
    ti.sync()
    t0 = time.perf_counter()
    for _ in range(substeps):
        ns["substep"]()
    ti.sync()
    return {"n": n, "rate": n * substeps / (time.perf_counter() - t0)}


# ---------------------------------------------------------------- this engine
def mpm128_scene(quality: int, all_water: bool):
    import numpy as np

    from engine import Domain, Elastic, ParticleSet, Snow, Water

    n_grid, n = 128 * quality, 9000 * quality**2
    dx = 1.0 / n_grid
    E, nu = 5e3, 0.2
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    rng = np.random.default_rng(0)
    group = n // 3
    shift = PAD * dx  # the examples' interior [3 dx, 1 - 3 dx] is this domain's [0, size]
    mats = [Water(bulk_modulus=lam, density=1.0), Elastic(E=0.3 * E, nu=nu, density=1.0),
            Snow(E=E, nu=nu, density=1.0, theta_c=2.5e-2, theta_s=4.5e-3, xi=10, h_min=0.1, h_max=5.0)]
    objects = []
    for g in range(3):
        pos = rng.random((group, 2)) * 0.2 + [0.3 + 0.1 * g, 0.05 + 0.32 * g] - shift
        objects.append(ParticleSet(f"block{g}", pos, mats[0] if all_water else mats[g], volume=0.04))
    domain = Domain(dim=2, size=(1.0 - 2 * shift,) * 2, n_grid=n_grid - 2 * PAD, padding=PAD)
    return domain, objects, (0.0, -30.0), 1e-4 / quality


def mpm3d_scene():
    import numpy as np

    from engine import Domain, ParticleSet, Water

    n_grid = 32
    dx = 1.0 / n_grid
    n = n_grid**3 // 4
    shift = PAD * dx
    pos = np.random.default_rng(0).random((n, 3)) * 0.4 + 0.15 - shift
    domain = Domain(dim=3, size=(1.0 - 2 * shift,) * 3, n_grid=n_grid - 2 * PAD, padding=PAD)
    return domain, [ParticleSet("cube", pos, Water(bulk_modulus=400.0, density=1.0), volume=0.064)], \
        (0.0, -9.8, 0.0), 4e-4


def run_engine(row: str, threads: int, substeps: int) -> dict:
    from engine import Simulation, TimeStepping, Walls

    spec = ROWS[row]
    if spec["example"] == "mpm3d.py":
        domain, objects, gravity, dt = mpm3d_scene()
    else:
        domain, objects, gravity, dt = mpm128_scene(spec["quality"], all_water=row == "water")
    sim = Simulation(domain, objects, walls=Walls.all("separate"), time=TimeStepping(fixed_dt=dt),
                     gravity=gravity, mass_model="legacy", threads=threads)
    sim.advance(20 * dt)
    import taichi as ti

    ti.sync()
    t_start = sim.t
    t0 = time.perf_counter()
    sim.advance(t_start + substeps * dt)
    ti.sync()
    elapsed = time.perf_counter() - t0
    return {"n": sim.n_active, "rate": sim.n_active * (sim.step_count - 20) / elapsed}


# ---------------------------------------------------------------- driver
def measure(kind: str, row: str, threads: int, substeps: int) -> dict:
    cmd = [sys.executable, __file__, "--worker", kind, "--row", row, "--threads", str(threads),
           "--substeps", str(substeps)]
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{kind} {row} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rows", nargs="+", default=list(ROWS), choices=list(ROWS))
    ap.add_argument("--threads", nargs="+", type=int, default=[2, 1])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--substeps", type=int, default=400)
    ap.add_argument("--worker", choices=["reference", "engine"])
    ap.add_argument("--row", choices=list(ROWS))
    args = ap.parse_args(argv)
    if args.worker:
        fn = run_reference if args.worker == "reference" else run_engine
        print(json.dumps(fn(args.row, args.threads[0], args.substeps)))
        return 0
    results = []
    print(f"{'row':<10} {'threads':>7} {'particles':>10} {'taichi example':>16} {'engine':>14} {'ratio':>6}")
    for row in args.rows:
        steps = max(20, args.substeps // ROWS[row].get("quality", 1) ** 2)
        for threads in args.threads:
            ref, ours = [], []
            for _ in range(args.repeats):  # alternate so drifts in machine load hit both alike
                ref.append(measure("reference", row, threads, steps))
                ours.append(measure("engine", row, threads, steps))
            r_ref = statistics.median(r["rate"] for r in ref)
            r_ours = statistics.median(r["rate"] for r in ours)
            res = {"row": row, "threads": threads, "particles": ours[0]["n"], "reference_rate": r_ref,
                   "engine_rate": r_ours, "ratio": r_ours / r_ref}
            results.append(res)
            print(f"{row:<10} {threads:>7} {ours[0]['n']:>10} {r_ref:>16.3e} {r_ours:>14.3e} {r_ours / r_ref:>6.2f}",
                  flush=True)
    print(json.dumps({"unit": "particle-substeps/s", "rows": results}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
