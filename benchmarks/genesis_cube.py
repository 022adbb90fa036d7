"""This engine against Genesis' MLS-MPM on one 3D scene built alike in both (optional: needs genesis-world).

The scene (throughput.py's `cube` row): a 0.25 m fixed-corotated elastic cube (E = 1e5 Pa, nu = 0.2,
1000 kg/m^3), 25^3 = 15,625 particles on a lattice (spacing 0.01 m, cell-centred in the cube), grid of 64
cells per metre over a 1 m box with separating (slip, inelastic) walls 3 cells in from each face, fixed
dt 2e-4 s, f32, gravity 9.81 m/s^2 down, CPU backend. The cube starts with its base 0.2 m above the box
floor, falls and lands on the wall within the default timed window (free fall to the wall at 3 dx takes
~880 substeps).

Genesis (`genesis-world`, its `gs.materials.MPM.Elastic(model="corotation", sampler="regular")` in a
`gs.morphs.Box`, one substep per `scene.step()`) runs in a separate interpreter given by
`--genesis-python` (it must not be imported into the project's venv: it pins its own Taichi fork,
`quadrants`, and needs `torch`, which it does not declare); its CPU thread count is set through
`QD_NUM_THREADS`. The engine runs with this interpreter from this checkout. Each measurement is its own
process; the two sides alternate, and the median of the repeats is reported per side and thread count:

- rate: particle-substeps per second over the timed substeps (after 20 warm-up substeps),
- cpu/wall: CPU time over wall time of the timed substeps (how many cores were really busy),
- cold: seconds from the process's start to the end of its first substep (imports, scene build, kernel
  compilation or cache load), with the kernel caches as found; once per side also with empty caches,
- engine / Genesis: the ratio of the rates,
- the centre-of-mass height after the timed substeps (both cubes must have fallen and be resting on the
  floor wall; a free fall through it would put it far lower).

    python benchmarks/genesis_cube.py --genesis-python /work/genesis-venv/bin/python
    python benchmarks/genesis_cube.py --genesis-python PY --threads 1 2 4 --repeats 5 --substeps 1500

Without Genesis (no `--genesis-python` and no `genesis` in this interpreter) it prints one line saying so
and exits 0. The load average is printed before and after; the last line printed is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from throughput import cube_scene, timed, use_checkout  # noqa: E402

SIDE, N_SIDE, LOW = 0.25, 25, (0.375, 0.2, 0.375)  # cube_scene's cube: edge, particles per edge, low corner (y up)
E, NU, RHO, N_CELLS, DT, G = 1e5, 0.2, 1000.0, 64, 2e-4, 9.81
WARMUP = 20


def cold_since(t_spawn: float) -> float:
    return time.time() - t_spawn


# ---------------------------------------------------------------- this engine (project interpreter)
def run_engine(threads: int, substeps: int, t_spawn: float) -> dict:
    import taichi as ti

    from engine import Simulation, TimeStepping, Walls

    domain, objects, gravity, dt = cube_scene()
    sim = Simulation(domain, objects, walls=Walls.all("separate"), time=TimeStepping(fixed_dt=dt),
                     gravity=gravity, mass_model="consistent", threads=threads)
    sim.advance(dt)
    ti.sync()
    cold = cold_since(t_spawn)
    sim.advance(sim.t + WARMUP * dt)
    ti.sync()
    steps0 = sim.step_count
    t0, c0 = time.perf_counter(), time.process_time()
    sim.advance(sim.t + substeps * dt)
    ti.sync()
    out = timed(sim.n_active, sim.step_count - steps0, t0, c0)
    x = sim.particles(("x",))["x"]
    return dict(out, cold=cold, substeps=sim.step_count - steps0, dt=dt, cells=list(domain.cells),
                nodes=list(domain.shape), com_height=float(x[:, 1].mean()), threads=threads,
                law=f"{type(objects[0].material).__name__}({objects[0].material.model})",
                E=objects[0].material.E, nu=objects[0].material.nu, density=objects[0].material.density)


# ---------------------------------------------------------------- Genesis (its own interpreter)
def run_genesis(threads: int, substeps: int, t_spawn: float) -> dict:
    os.environ["QD_NUM_THREADS"] = str(threads)  # read by gs.init
    import genesis as gs
    import quadrants as qd

    gs.init(backend=gs.cpu, precision="32", logging_level="warning")
    dx = 1.0 / N_CELLS
    scene = gs.Scene(
        sim_options=gs.options.SimOptions(dt=DT, substeps=1, gravity=(0.0, 0.0, -G)),
        mpm_options=gs.options.MPMOptions(lower_bound=(0.0, 0.0, 0.0), upper_bound=(1.0, 1.0, 1.0),
                                          grid_density=N_CELLS, particle_size=SIDE / N_SIDE),
        show_viewer=False)
    # Genesis is z-up: the engine's (x, y, z) low corner is Genesis' (x, z, y)
    low = (LOW[0], LOW[2], LOW[1])
    cube = scene.add_entity(
        material=gs.materials.MPM.Elastic(E=E, nu=NU, rho=RHO, model="corotation", sampler="regular"),
        morph=gs.morphs.Box(lower=low, upper=tuple(v + SIDE for v in low)))
    scene.build()
    scene.step()
    qd.sync()
    cold = cold_since(t_spawn)
    for _ in range(WARMUP):
        scene.step()
    qd.sync()
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(substeps):
        scene.step()
    qd.sync()
    solver = scene.sim.mpm_solver
    out = timed(cube.n_particles, substeps, t0, c0)
    pos = cube.get_particles_pos().cpu().numpy().reshape(-1, 3)
    mat = cube.material
    return dict(out, cold=cold, substeps=substeps, dt=scene.sim.substep_dt, cells=[N_CELLS] * 3,
                nodes=[int(n) for n in solver._grid_res], com_height=float(pos[:, 2].mean()),
                threads=int(qd.lang.impl.current_cfg().cpu_max_num_threads),
                law=f"{type(mat).__name__}({mat.model})", E=mat.E, nu=mat.nu, density=mat.rho,
                boundary_padding_cells=round(solver.boundary_padding / dx), dx=solver._dx)


# ---------------------------------------------------------------- driver
def has_genesis(python: str) -> bool:
    probe = "import importlib.util, sys; sys.exit(importlib.util.find_spec('genesis') is None)"
    return subprocess.run([python, "-c", probe], capture_output=True, check=False).returncode == 0


def measure(side: str, python: str, threads: int, substeps: int, empty_caches: bool = False) -> dict:
    cmd = [python, __file__, "--worker", side, "--threads", str(threads), "--substeps", str(substeps),
           "--tree", str(HERE.parent)]
    env = dict(os.environ)
    with tempfile.TemporaryDirectory(prefix="cold_cache_") as tmp:
        if empty_caches:  # Taichi's and quadrants' offline kernel caches, Genesis' own cache
            env.update(TI_OFFLINE_CACHE_FILE_PATH=f"{tmp}/ti", QD_OFFLINE_CACHE_FILE_PATH=f"{tmp}/qd",
                       GS_CACHE_FILE_PATH=f"{tmp}/gs")
        out = subprocess.run(cmd + ["--spawned", repr(time.time())], capture_output=True, text=True,
                             env=env, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{side} worker ({threads} threads) failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def median(runs: list[dict], key: str) -> float:
    return statistics.median(r[key] for r in runs)


def load() -> list[float]:
    return [round(v, 2) for v in os.getloadavg()]


def same_scene(a: dict, b: dict) -> list[str]:
    """What differs between the two sides' scenes (empty when alike)."""
    diffs = [f"{k}: engine {a[k]} vs genesis {b[k]}" for k in ("n", "substeps", "cells", "E", "nu", "density")
             if a[k] != b[k]]
    if abs(a["dt"] - b["dt"]) > 1e-12:
        diffs.append(f"dt: engine {a['dt']} vs genesis {b['dt']}")
    return diffs


def row_line(side: str, threads: int, runs: list[dict], ratio: float | None) -> str:
    r = runs[0]
    return (f"{side:<8} {threads:>7} {r['n']:>9} {median(runs, 'rate'):>10.3e} {median(runs, 'cpu_wall'):>8.2f} "
            f"{median(runs, 'cold'):>7.1f} {median(runs, 'com_height'):>9.4f} "
            f"{'' if ratio is None else format(ratio, '.2f'):>6}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--genesis-python", metavar="PY",
                    help="interpreter with genesis-world (and torch) installed (default: this one, if it has it)")
    ap.add_argument("--threads", nargs="+", type=int, default=[1, 2], help="CPU thread counts (default 1 2)")
    ap.add_argument("--repeats", type=int, default=3, help="runs per side and thread count (median; default 3)")
    ap.add_argument("--substeps", type=int, default=1200,
                    help="timed substeps after 20 warm-up ones (default 1200: the fall and the landing)")
    ap.add_argument("--no-empty-cache", action="store_true", help="skip the cold starts with empty kernel caches")
    ap.add_argument("--worker", choices=["engine", "genesis"], help=argparse.SUPPRESS)
    ap.add_argument("--tree", help=argparse.SUPPRESS)
    ap.add_argument("--spawned", type=float, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        if args.worker == "engine":
            use_checkout(args.tree)
            res = run_engine(args.threads[0], args.substeps, args.spawned)
        else:
            res = run_genesis(args.threads[0], args.substeps, args.spawned)
        print(json.dumps(res))
        return 0

    genesis_python = args.genesis_python or sys.executable
    if not has_genesis(genesis_python):
        print(f"genesis_cube: skipped, no genesis-world in {genesis_python} (give --genesis-python PY)")
        return 0
    load_before = load()
    print(f"load average before: {' '.join(map(str, load_before))}  ({os.cpu_count()} cores)")
    print(f"{'side':<8} {'threads':>7} {'particles':>9} {'rate':>10} {'cpu/wall':>8} {'cold':>7} "
          f"{'com_y [m]':>9} {'ratio':>6}")
    pythons = {"engine": sys.executable, "genesis": genesis_python}
    rows, first = [], {}
    for threads in args.threads:
        runs = {"engine": [], "genesis": []}
        for _ in range(args.repeats):  # alternate so drifts in machine load hit both sides alike
            for side in runs:
                runs[side].append(measure(side, pythons[side], threads, args.substeps))
        first = first or {side: r[0] for side, r in runs.items()}
        diffs = same_scene(runs["engine"][0], runs["genesis"][0])
        if diffs:
            print("scenes differ: " + "; ".join(diffs))
        ratio = median(runs["engine"], "rate") / median(runs["genesis"], "rate")
        for side, r in runs.items():
            print(row_line(side, threads, r, ratio if side == "engine" else None), flush=True)
            rows.append({"side": side, "threads": threads, "particles": r[0]["n"], "rate": median(r, "rate"),
                         "cpu_wall": median(r, "cpu_wall"), "cold_s": median(r, "cold"),
                         "com_height_m": median(r, "com_height"), "runs": r,
                         "engine_over_genesis": ratio if side == "engine" else None})
    cold_empty = {}
    if not args.no_empty_cache:
        for side in ("engine", "genesis"):
            cold_empty[side] = measure(side, pythons[side], args.threads[0], 1, empty_caches=True)["cold"]
        print(f"cold start with empty kernel caches, {args.threads[0]} thread(s): "
              f"engine {cold_empty['engine']:.1f} s, genesis {cold_empty['genesis']:.1f} s")
    e, g = first["engine"], first["genesis"]
    t_fall = ((LOW[1] - 3 / N_CELLS) * 2 / G) ** 0.5
    print(f"scene: {e['n']} vs {g['n']} particles, {e['cells']} vs {g['cells']} cells ({e['nodes']} vs {g['nodes']} "
          f"nodes), dt {e['dt']:g} vs {g['dt']:g} s, {e['substeps']} vs {g['substeps']} timed substeps, "
          f"{e['law']} vs {g['law']}, E {e['E']:g} vs {g['E']:g} Pa, nu {e['nu']} vs {g['nu']}, "
          f"density {e['density']:g} vs {g['density']:g} kg/m^3; Genesis walls {g['boundary_padding_cells']} cells in")
    t_end = (1 + WARMUP + args.substeps) * DT
    print(f"centre of mass height: start {LOW[1] + SIDE / 2:.4f} m, resting on the floor wall "
          f"{3 / N_CELLS + SIDE / 2:.4f} m, after {t_end:.3f} s (landing at {t_fall:.3f} s): "
          f"engine {e['com_height']:.4f} m, genesis {g['com_height']:.4f} m")
    load_after = load()
    print(f"load average after: {' '.join(map(str, load_after))}")
    print(json.dumps({"unit": "particle-substeps/s", "load_before": load_before, "load_after": load_after,
                      "cores": os.cpu_count(), "scene_differences": same_scene(e, g), "rows": rows,
                      "cold_empty_cache_s": cold_empty}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
