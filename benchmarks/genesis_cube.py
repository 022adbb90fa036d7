"""This engine against Genesis' MLS-MPM on one 3D scene built alike in both (optional: needs genesis-world).

The scene (throughput.py's `cube` row): a 0.25 m fixed-corotated elastic cube (E = 1e5 Pa, nu = 0.2,
1000 kg/m^3), 25^3 = 15,625 particles on a lattice (spacing 0.01 m, cell-centred in the cube), 64 grid
cells across a 1 m box with separating walls (slip, no velocity into the wall) on its faces and 3 cells of
grid beyond them, fixed dt 2e-4 s, f32, gravity 9.81 m/s^2 down, CPU backend. The cube starts with its
base 0.2 m above the floor and lands at 0.202 s (substep ~1010), inside the default timed window.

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
- per cpu-s: the rate over CPU/wall, particle-substeps per CPU-second (less sensitive to other load),
- engine / Genesis: the ratio of the rates,
- the centre-of-mass height after the timed substeps (both cubes have fallen and landed on the floor wall
  by then; `--trace K` also prints both heights every K substeps, side by side, from an untimed run).

`--profile` runs each side once more with its kernel profiler (Taichi's, quadrants') and prints the time
per kernel (the engine's substep is one kernel: its tasks are numbered in code order).

The two scenes are checked alike (particle count and the box the particles start in, cells between the
walls, wall positions, dt, timed substeps, material law and parameters) from what each side reports; a
difference is printed.

    python benchmarks/genesis_cube.py --genesis-python /work/genesis-venv/bin/python
    python benchmarks/genesis_cube.py --genesis-python PY --trace 100 --threads 1 2 4 --repeats 5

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

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from throughput import cube_scene, timed, use_checkout  # noqa: E402

SIDE, N_SIDE, LOW = 0.25, 25, (0.375, 0.2, 0.375)  # cube_scene's cube: edge, particles per edge, low corner (y up)
E, NU, RHO, N_CELLS, DT, G = 1e5, 0.2, 1000.0, 64, 2e-4, 9.81
PAD = 3  # grid cells beyond each wall (the engine's default Domain.padding)
WARMUP = 20


def drive(step, com, n: int, substeps: int, t_spawn: float, trace_every: int) -> dict:
    """One substep (cold start ends there), the warm-up, then the timed substeps; `step(k)` runs k substeps
    and returns when they are done, `com()` is the cube's centre-of-mass height. With trace_every > 0 the
    height is also sampled every that many substeps inside the timed window (then the rate is not clean)."""
    step(1)
    cold = time.time() - t_spawn
    step(WARMUP)
    trace, done = [], 0
    t0, c0 = time.perf_counter(), time.process_time()
    while done < substeps:
        k = min(trace_every or substeps, substeps - done)
        step(k)
        done += k
        if trace_every:
            trace.append([round((1 + WARMUP + done) * DT, 6), com()])
    return dict(timed(n, substeps, t0, c0), cold=cold, substeps=substeps, com_height=com(), trace=trace)


def start_box(x) -> list[float]:
    """Lowest and highest particle coordinates at the start, (x, y, z) with y up, in metres."""
    return [float(v) for v in (*x.min(axis=0), *x.max(axis=0))]


# ---------------------------------------------------------------- this engine (project interpreter)
def run_engine(threads: int, substeps: int, t_spawn: float, trace_every: int) -> dict:
    import taichi as ti

    from engine import Simulation, TimeStepping, Walls

    domain, objects, gravity, dt = cube_scene()
    sim = Simulation(domain, objects, walls=Walls.all("separate"), time=TimeStepping(fixed_dt=dt),
                     gravity=gravity, mass_model="consistent", threads=threads)

    def step(k: int) -> None:
        n0 = sim.step_count
        sim.advance(sim.t + k * dt)
        ti.sync()
        assert sim.step_count - n0 == k, f"engine ran {sim.step_count - n0} substeps, not {k}"

    x0 = sim.particles(("x",))["x"]
    out = drive(step, lambda: float(sim.particles(("x",))["x"][:, 1].mean()), sim.n_active, substeps, t_spawn,
                trace_every)
    mat = objects[0].material
    return dict(out, dt=dt, cells=list(domain.cells), nodes=[c + 2 * domain.padding + 2 for c in domain.cells],
                walls_m=[0.0, domain.size[1]], start_box_m=start_box(x0), threads=threads,
                law=f"{type(mat).__name__}({mat.model})",
                E=mat.E, nu=mat.nu, density=mat.density)


# ---------------------------------------------------------------- Genesis (its own interpreter)
def run_genesis(threads: int, substeps: int, t_spawn: float, trace_every: int) -> dict:
    os.environ["QD_NUM_THREADS"] = str(threads)  # read by gs.init
    import genesis as gs
    import quadrants as qd

    gs.init(backend=gs.cpu, precision="32", logging_level="warning")
    # Genesis puts its walls 3 cells inside [lower_bound, upper_bound]; this engine puts them on the faces of
    # its domain [0, 1] with 3 cells of grid beyond. Bounds 3 cells out put Genesis' walls at 0 and 1 too.
    pad = PAD / N_CELLS
    scene = gs.Scene(
        sim_options=gs.options.SimOptions(dt=DT, substeps=1, gravity=(0.0, 0.0, -G)),
        mpm_options=gs.options.MPMOptions(lower_bound=(-pad,) * 3, upper_bound=(1.0 + pad,) * 3,
                                          grid_density=N_CELLS, particle_size=SIDE / N_SIDE),
        show_viewer=False)
    low = (LOW[0], LOW[2], LOW[1])  # Genesis is z-up: the engine's (x, y, z) is Genesis' (x, z, y)
    cube = scene.add_entity(
        material=gs.materials.MPM.Elastic(E=E, nu=NU, rho=RHO, model="corotation", sampler="regular"),
        morph=gs.morphs.Box(lower=low, upper=tuple(v + SIDE for v in low)))
    scene.build()
    solver = scene.sim.mpm_solver

    def step(k: int) -> None:
        for _ in range(k):
            scene.step()
        qd.sync()

    def com() -> float:
        return float(cube.get_particles_pos().cpu().numpy().reshape(-1, 3)[:, 2].mean())

    x0 = cube.get_particles_pos().cpu().numpy().reshape(-1, 3)[:, [0, 2, 1]]  # to the engine's axes
    out = drive(step, com, cube.n_particles, substeps, t_spawn, trace_every)
    mat = cube.material
    return dict(out, dt=scene.sim.substep_dt, cells=[int(c) - 1 - 2 * PAD for c in solver._grid_res],
                nodes=[int(c) for c in solver._grid_res],
                walls_m=[float(solver.boundary.lower[2]), float(solver.boundary.upper[2])], start_box_m=start_box(x0),
                threads=int(qd.lang.impl.current_cfg().cpu_max_num_threads),
                law=f"{type(mat).__name__}({mat.model})", E=mat.E, nu=mat.nu, density=mat.rho)


# ---------------------------------------------------------------- driver
def has_genesis(python: str) -> bool:
    probe = "import importlib.util, sys; sys.exit(importlib.util.find_spec('genesis') is None)"
    return subprocess.run([python, "-c", probe], capture_output=True, check=False).returncode == 0


def measure(side: str, python: str, threads: int, substeps: int, empty_caches: bool = False,
            trace_every: int = 0, profile: bool = False) -> dict:
    cmd = [python, __file__, "--worker", side, "--threads", str(threads), "--substeps", str(substeps),
           "--trace-every", str(trace_every), "--tree", str(HERE.parent)] + (["--profile"] if profile else [])
    env = dict(os.environ, **({"TI_KERNEL_PROFILER": "1", "QD_KERNEL_PROFILER": "1"} if profile else {}))
    with tempfile.TemporaryDirectory(prefix="cold_cache_") as tmp:
        if empty_caches:  # Taichi's and quadrants' offline kernel caches, Genesis' own cache
            env.update(TI_OFFLINE_CACHE_FILE_PATH=f"{tmp}/ti", QD_OFFLINE_CACHE_FILE_PATH=f"{tmp}/qd",
                       GS_CACHE_FILE_PATH=f"{tmp}/gs")
        out = subprocess.run(cmd + ["--spawned", repr(time.time())], capture_output=True, text=True,
                             env=env, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{side} worker ({threads} threads) failed:\n{out.stderr[-3000:]}")
    lines = out.stdout.strip().splitlines()
    if profile:
        print(f"{side}, {threads} thread(s), {substeps} timed substeps:\n" + "\n".join(lines[:-1]))
    return json.loads(lines[-1])


def median(runs: list[dict], key: str) -> float:
    return statistics.median(r[key] for r in runs)


def load() -> list[float]:
    return [round(v, 2) for v in os.getloadavg()]


def same_scene(a: dict, b: dict) -> list[str]:
    """What differs between the two sides' scenes (empty when alike)."""
    diffs = [f"{k}: engine {a[k]} vs genesis {b[k]}" for k in ("n", "substeps", "cells", "E", "nu", "density")
             if a[k] != b[k]]
    for k in ("dt", "walls_m", "start_box_m"):
        x, y = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (a[k], b[k]))
        if x.shape != y.shape or not np.allclose(x, y, rtol=0, atol=1e-6):
            diffs.append(f"{k}: engine {a[k]} vs genesis {b[k]}")
    return diffs


def describe(e: dict, g: dict, substeps: int) -> list[str]:
    t_land = (2 * LOW[1] / G) ** 0.5  # free fall of the cube's base onto the floor wall at height 0
    return [
        f"scene: {e['n']} vs {g['n']} particles, {e['cells']} vs {g['cells']} cells between the walls "
        f"({e['nodes']} vs {g['nodes']} grid nodes), floor/ceiling walls at {e['walls_m']} vs {g['walls_m']} m, "
        f"dt {e['dt']:g} vs {g['dt']:g} s, {e['substeps']} vs {g['substeps']} timed substeps, {e['law']} vs "
        f"{g['law']}, E {e['E']:g} vs {g['E']:g} Pa, nu {e['nu']} vs {g['nu']}, density {e['density']:g} vs "
        f"{g['density']:g} kg/m^3 (engine vs Genesis)",
        f"centre-of-mass height: start {LOW[1] + SIDE / 2:.4f} m, at rest on the floor {SIDE / 2:.4f} m; after "
        f"{(1 + WARMUP + substeps) * DT:.3f} s (landing at {t_land:.3f} s): engine {e['com_height']:.4f} m, "
        f"genesis {g['com_height']:.4f} m"]


def print_trace(e: dict, g: dict) -> None:
    print(f"{'t [s]':>7} {'engine com_y [m]':>16} {'genesis com_y [m]':>17} {'difference [m]':>14}")
    for (t, ye), (_, yg) in zip(e["trace"], g["trace"], strict=True):
        print(f"{t:>7.3f} {ye:>16.5f} {yg:>17.5f} {ye - yg:>14.1e}")


def slim(run: dict) -> dict:
    return {k: run[k] for k in ("rate", "cpu_wall", "cpu_rate", "cold", "com_height", "threads")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--genesis-python", metavar="PY",
                    help="interpreter with genesis-world (and torch) installed (default: this one, if it has it)")
    ap.add_argument("--threads", nargs="+", type=int, default=[1, 2], help="CPU thread counts (default 1 2)")
    ap.add_argument("--repeats", type=int, default=3, help="runs per side and thread count (median; default 3)")
    ap.add_argument("--substeps", type=int, default=1200,
                    help="timed substeps after 20 warm-up ones (default 1200: the fall and the landing)")
    ap.add_argument("--no-empty-cache", action="store_true", help="skip the cold starts with empty kernel caches")
    ap.add_argument("--trace", type=int, default=0, metavar="K",
                    help="also run each side once more (untimed) printing the centre-of-mass height every K "
                         "substeps, side by side")
    ap.add_argument("--profile", action="store_true",
                    help="also run each side once more with its kernel profiler and print the time per kernel")
    ap.add_argument("--worker", choices=["engine", "genesis"], help=argparse.SUPPRESS)
    ap.add_argument("--tree", help=argparse.SUPPRESS)
    ap.add_argument("--spawned", type=float, help=argparse.SUPPRESS)
    ap.add_argument("--trace-every", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        if args.worker == "engine":
            use_checkout(args.tree)
        run = run_engine if args.worker == "engine" else run_genesis
        res = run(args.threads[0], args.substeps, args.spawned, args.trace_every)
        if args.profile:  # the kernel profiler was switched on through the environment (measure)
            prof = __import__("taichi" if args.worker == "engine" else "quadrants").profiler
            prof.print_kernel_profiler_info("count")
        print(json.dumps(res))
        return 0

    genesis_python = args.genesis_python or sys.executable
    if not has_genesis(genesis_python):
        print(f"genesis_cube: skipped, no genesis-world in {genesis_python} (give --genesis-python PY)")
        return 0
    load_before = load()
    print(f"load average before: {' '.join(map(str, load_before))}  ({os.cpu_count()} cores)")
    print(f"{'side':<8} {'threads':>7} {'particles':>9} {'rate':>10} {'cpu/wall':>8} {'cold':>7} "
          f"{'per cpu-s':>10} {'com_y [m]':>9} {'engine/genesis':>14}")
    pythons = {"engine": sys.executable, "genesis": genesis_python}
    rows, first = [], {}
    for threads in args.threads:
        runs = {"engine": [], "genesis": []}
        for _ in range(args.repeats):  # alternate so drifts in machine load hit both sides alike
            for side in runs:
                run = measure(side, pythons[side], threads, args.substeps)
                runs[side].append(dict(run, cpu_rate=run["rate"] / run["cpu_wall"]))
        first = first or {side: r[0] for side, r in runs.items()}
        ratio = median(runs["engine"], "rate") / median(runs["genesis"], "rate")
        for side, r in runs.items():
            shown = format(ratio, ".2f") if side == "engine" else ""
            print(f"{side:<8} {threads:>7} {r[0]['n']:>9} {median(r, 'rate'):>10.3e} {median(r, 'cpu_wall'):>8.2f} "
                  f"{median(r, 'cold'):>7.1f} {median(r, 'cpu_rate'):>10.3e} {median(r, 'com_height'):>9.4f} "
                  f"{shown:>14}", flush=True)
            rows.append({"side": side, "threads": threads, "particles": r[0]["n"], "rate": median(r, "rate"),
                         "cpu_wall": median(r, "cpu_wall"), "cold_s": median(r, "cold"),
                         "rate_per_cpu_second": median(r, "cpu_rate"),
                         "com_height_m": median(r, "com_height"), "runs": [slim(x) for x in r],
                         "engine_over_genesis": ratio if side == "engine" else None})
    cold_empty = {}
    if not args.no_empty_cache:
        for side in ("engine", "genesis"):
            cold_empty[side] = measure(side, pythons[side], args.threads[0], 1, empty_caches=True)["cold"]
        print(f"cold start with empty kernel caches, {args.threads[0]} thread(s): "
              f"engine {cold_empty['engine']:.1f} s, genesis {cold_empty['genesis']:.1f} s")
    e, g = first["engine"], first["genesis"]
    diffs = same_scene(e, g)
    verdict = (f"scenes differ: {'; '.join(diffs)}" if diffs else
               "scenes alike: particles and where they start, cells, walls, dt, substeps, law")
    print("\n".join(describe(e, g, args.substeps) + [verdict]))
    if args.trace:
        traced = {side: measure(side, pythons[side], args.threads[0], args.substeps, trace_every=args.trace)
                  for side in ("engine", "genesis")}
        print_trace(traced["engine"], traced["genesis"])
    if args.profile:
        for side in ("engine", "genesis"):
            measure(side, pythons[side], args.threads[0], args.substeps, profile=True)
    load_after = load()
    print(f"load average after: {' '.join(map(str, load_after))}")
    print(json.dumps({"unit": "particle-substeps/s", "load_before": load_before, "load_after": load_after,
                      "cores": os.cpu_count(), "scene_differences": diffs, "rows": rows,
                      "cold_empty_cache_s": cold_empty}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
