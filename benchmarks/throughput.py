"""Throughput of the engine against Taichi's own MPM examples, per CPU thread count, in one invocation.

Each measurement runs in its own process (one Taichi runtime per process) with the given CPU thread
count; reference, engine (and, with --baseline, the engine of another checkout) runs alternate, and the
median of the repeats is reported. Rows:

- mixed:  mpm128's scene (water, jelly, snow blocks; 9,000 particles; 128^2 grid; fixed dt 1e-4)
- water:  the same 9,000 particles all water, against the same mpm128 kernel (all-water reset)
- 3d:     mpm3d's scene (8,192 particles, 32^3 grid, dt 4e-4)
- scale-Q: mpm128 at quality Q (9e3 Q^2 particles, 128 Q grid, dt 1e-4 / Q) for the cost growth
- cube:   a compact 3D body (0.25 m fixed-corotated cube, E = 1e5 Pa, 15,625 particles, 64^3 grid,
          fixed dt 2e-4 s, f32; the scene shared with the Genesis comparison); engine only

Metric: particle-substeps per second (taichi_benchmark's). Each run (a process) times up to --windows windows
of the same substeps, each from the scene's start (the engine's next Simulation reuses its warm solver; the
example's own reset), and its rate is the fastest window's, as timeit takes the fastest of its repeats: the
host's speed moves in steps of seconds that its steal count does not show (best_window). `first` is the
speed-up from each run's first window alone, the statistic of the earlier sessions. Per row and thread count
the table gives the rates (medians of the repeats); the engine's speed-up over its own 1-thread rate (the median of each
repeat's pair: the thread counts and sides run in turn within a repeat, so a drift in the machine's speed
hits them alike); `machine`, the machine's own scaling to the most threads, measured once per repeat just
before its runs (benchmarks/core_scaling.py: n processes that share nothing against one alone; the ceiling
of any speed-up at that moment, about 2.0 on a quiet dedicated 2-core machine); the spread of the engine's
repeats ((max - min) / median: on a shared virtual machine it can pass 20 % at 2 threads, and a speed-up
then means little); CPU time over wall time of the timed substeps (how many cores were really busy); and
`steal`, the share of all CPUs' time the hypervisor gave to others during the engine's timed substeps
(median; /proc/stat's steal count, where the guest has one): a host that takes the vCPUs shows here, a
host that slows them (shared caches, memory, clock) does not. A run (either side) whose window had more
than --max-steal of the CPUs' time stolen (default 5 %) is run again, up to twice, and the row says how
many were: the host, not the code, made it slow (once 23 % on the 3D row at 2 threads, cpu/wall 1.49).
`startup` is the engine's seconds from process start to the end of its first substep (compilation or
cache load included). The load average is printed before and after: on a loaded machine the thread
scaling cannot show; so is how the idle CPUs wait (cpuidle: a virtual machine that halts an idle vCPU at
once costs the 2-thread rows a sixth or more). The last line printed is one JSON object.
A row whose engine runs came up with the pool's threads unpinned (engine.cpu_pool could not tell them
apart; the pool's own schedule then runs, at about 1.35x over one thread) says how many.

    python benchmarks/throughput.py                                   # every row, 1 and 2 threads, 3 repeats
    python benchmarks/throughput.py --rows cube 3d --threads 1 2 4 --repeats 5
    python benchmarks/throughput.py --engine-only --baseline /path/to/other/checkout   # before/after
    python benchmarks/throughput.py --windows 1                       # one window a run, as before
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

from core_scaling import core_scaling

START = time.perf_counter()

ROWS = {"mixed": dict(example="mpm128.py", quality=1), "water": dict(example="mpm128.py", quality=1),
        "3d": dict(example="mpm3d.py"), "scale-1": dict(example="mpm128.py", quality=1),
        "scale-3": dict(example="mpm128.py", quality=3), "scale-10": dict(example="mpm128.py", quality=10),
        "cube": dict(example=None)}
PAD = 3  # both examples apply walls on the 3 outermost grid nodes


def example_source(name: str) -> str:
    import taichi

    return (Path(taichi.__file__).parent / "examples" / "simulation" / name).read_text()


# ---------------------------------------------------------------- reference (Taichi's example)
def run_reference(row: str, threads: int, substeps: int, windows: int = 1, budget: float = 0.0,
                  max_steal: float = 1.0) -> dict:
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
    n = ns["n_particles"]
    if spec["example"] == "mpm128.py":
        ns["gravity"][None] = [0, -1]

    def window() -> dict:
        if spec["example"] == "mpm128.py":
            ns["reset"]()  # positions, velocities, deformation: the example's own reset
            if row == "water":
                ns["material"].fill(0)
        else:
            ns["init"]()  # positions and J; velocities and affine fields as at the example's start
            ns["F_v"].fill(0)
            ns["F_C"].fill(0)
        for _ in range(20):
            ns["substep"]()
        ti.sync()
        steal0, t0, c0 = host_steal(), time.perf_counter(), time.process_time()
        for _ in range(substeps):
            ns["substep"]()
        ti.sync()
        return timed(n, substeps, t0, c0, steal0)

    return best_window(window, windows, budget, max_steal)


def host_steal() -> tuple[int, int] | None:
    """(steal, total) jiffies of all CPUs so far (/proc/stat): the time the hypervisor ran something else
    while this guest's vCPUs wanted to run. None where there is no such count."""
    try:
        with open("/proc/stat") as f:
            fields = [int(v) for v in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    return (fields[7], sum(fields[:8])) if len(fields) >= 8 else None


def timed(n: int, substeps: int, t0: float, c0: float, steal0: tuple[int, int] | None = None) -> dict:
    """The rate and CPU/wall of `substeps` substeps of n particles since (t0, c0); with `steal0` (host_steal()
    at t0) also the share of the CPUs' time the host took meanwhile (None if not counted)."""
    wall = time.perf_counter() - t0
    out = {"n": n, "rate": n * substeps / wall, "cpu_wall": (time.process_time() - c0) / wall}
    steal1 = host_steal() if steal0 else None
    if steal1:
        out["steal"] = (steal1[0] - steal0[0]) / max(steal1[1] - steal0[1], 1)
    return out


def best_window(window, windows: int, budget: float, max_steal: float = 1.0) -> dict:
    """The fastest of up to `windows` runs of window() (each from the scene's start: the same substeps timed)
    whose host steal is within `max_steal` (any, if none is), with the first and all windows' rates beside it;
    no window begins once `budget` seconds have gone on them (at least one runs).

    Python's timeit takes the fastest of its repeats for the same reason: a slower one is the machine's doing.
    On this project's 2-core guest the host's speed moves in steps that last seconds, unseen in its steal
    count: one process of mixed at 2 threads ran 25 windows in plateaus of 14.7, 21-23 and 27.5e6
    particle-substeps/s, each some seconds long, and arithmetic pinned to each vCPU at once ran 157 on one and
    250 on the other (docs/benchmarks.md, twenty-fourth session). A single window draws one of those steps; a
    2-thread window needs both vCPUs fast and a 1-thread window one, so single windows' 2 / 1 thread speed-ups
    measured the host's steps as much as the engine."""
    runs, t0 = [], time.perf_counter()
    while len(runs) < max(1, windows) and (not runs or time.perf_counter() - t0 < budget):
        runs.append(window())
    calm = [r for r in runs if (r.get("steal") or 0.0) <= max_steal] or runs
    best = max(calm, key=lambda r: r["rate"])
    return dict(best, first_rate=runs[0]["rate"], window_rates=[r["rate"] for r in runs])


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


def cube_scene():
    import numpy as np

    from engine import Domain, Elastic, ParticleSet

    side, n_side = 0.25, 25
    g = (np.arange(n_side) + 0.5) / n_side * side
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3) + [0.375, 0.2, 0.375]
    domain = Domain(dim=3, size=(1.0, 1.0, 1.0), n_grid=64)
    return domain, [ParticleSet("cube", pos, Elastic(E=1e5, nu=0.2, density=1000.0), volume=side**3)], \
        (0.0, -9.81, 0.0), 2e-4


def engine_simulation(row: str, threads: int):
    """(the row's Simulation on this engine, its fixed dt)."""
    from engine import Simulation, TimeStepping, Walls

    spec = ROWS[row]
    if row == "cube":
        domain, objects, gravity, dt = cube_scene()
    elif spec["example"] == "mpm3d.py":
        domain, objects, gravity, dt = mpm3d_scene()
    else:
        domain, objects, gravity, dt = mpm128_scene(spec["quality"], all_water=row == "water")
    mass_model = "consistent" if row == "cube" else "legacy"
    return Simulation(domain, objects, walls=Walls.all("separate"), time=TimeStepping(fixed_dt=dt),
                      gravity=gravity, mass_model=mass_model, threads=threads), dt


def run_engine(row: str, threads: int, substeps: int, windows: int = 1, budget: float = 0.0,
               rounds: int = 0, max_steal: float = 1.0) -> dict:
    """The engine's rate over `substeps` after 21, the best of `windows` (best_window); at more than one thread
    with the owned schedule, also `rounds` of in-process windows (in_process)."""
    import taichi as ti

    state = {}

    def window(owned_threads: int | None = None) -> dict:
        sim, dt = engine_simulation(row, threads)  # the second and later: the same solver, warm (its cache)
        owned = getattr(getattr(sim.solver, "scatter", None), "owned", None)
        if owned is not None:  # the owned schedule's thread count (a field: the same compiled kernels)
            owned.n_threads[None] = owned_threads or threads
        sim.advance(dt)
        ti.sync()
        state.setdefault("startup", time.perf_counter() - START)
        sim.advance(20 * dt)
        ti.sync()
        steps0 = sim.step_count
        steal0, t0, c0 = host_steal(), time.perf_counter(), time.process_time()
        sim.advance(sim.t + substeps * dt)
        ti.sync()
        out = timed(sim.n_active, sim.step_count - steps0, t0, c0, steal0)
        state["sim"], state["owned"] = sim, owned
        return out

    out = best_window(window, windows, budget, max_steal)
    schedule = ("serial" if threads == 1 else
                "owned" if state["owned"] is not None else "pool")  # pool: threads not pinned
    out = dict(out, startup=state["startup"], schedule=schedule)
    if rounds and threads > 1 and state["owned"] is not None:
        out["in_process"] = in_process(window, threads, rounds, budget)
    return out


def in_process(window, threads: int, rounds: int, budget: float) -> list[float]:
    """Rounds of four windows in one process, at 1, T, T and 1 threads of the owned schedule (its thread count
    is a field, so the same compiled kernels, pinned threads and particles; the bits are the same whichever
    count, tests/test_thread_counts.py): per round, the T-thread windows' rate over the 1-thread windows'.
    A round takes about a second of a small row, inside one of the host's steps (best_window) rather than
    across two, as a pair of processes a few seconds apart can be. At one thread the owned schedule runs as
    fast as the serial build (docs/benchmarks.md, twenty-third session). Rounds stop once `budget` x 2
    seconds have gone on them (at least one)."""
    ratios, t0 = [], time.perf_counter()
    while len(ratios) < rounds and (not ratios or time.perf_counter() - t0 < 2 * budget):
        one, many, many2, one2 = window(1), window(threads), window(threads), window(1)
        ratios.append((many["rate"] + many2["rate"]) / (one["rate"] + one2["rate"]))
    return ratios


# ---------------------------------------------------------------- driver
def use_checkout(tree: str) -> None:
    """Import `engine` from another checkout (ahead of this one's editable install)."""
    sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in str(getattr(f, "__module__", "")).lower()
                        and "editable" not in str(getattr(f, "__name__", "")).lower()]
    sys.path.insert(0, str(Path(tree).resolve()))


STEAL_RETRIES = 2  # runs again, at most, of one whose window the host took more than --max-steal of


def measure_unstolen(kind: str, row: str, threads: int, substeps: int, max_steal: float,
                     tree: str | None = None) -> dict:
    """`measure`, run again (up to STEAL_RETRIES times) while the host stole more than `max_steal` of the
    CPUs' time in its window; the last run, with `retries` (how many were run again) added."""
    for k in range(STEAL_RETRIES + 1):
        out = measure(kind, row, threads, substeps, tree=tree)
        if (out.get("steal") or 0.0) <= max_steal:
            break
    return dict(out, retries=k)


WORKER_ARGS: list[str] = []  # the driver's --windows, --window-budget, --rounds and --max-steal, for its workers


def worker_cmd(kind: str, row: str, threads: int, substeps: int, tree: str | None = None) -> list[str]:
    tree = str(Path(tree or Path(__file__).resolve().parents[1]).resolve())  # default: this checkout
    return [sys.executable, __file__, "--worker", kind, "--row", row, "--threads", str(threads),
            "--substeps", str(substeps), "--tree", tree, *WORKER_ARGS]


def measure(kind: str, row: str, threads: int, substeps: int, tree: str | None = None) -> dict:
    out = subprocess.run(worker_cmd(kind, row, threads, substeps, tree), capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{kind} {row} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def cpu_idle() -> str:
    """How this machine's idle CPUs wait (Linux cpuidle), where it matters to thread scaling: a virtual
    machine's `haltpoll` driver with `guest_halt_poll_ns` 0 halts an idle vCPU at once, and the engine's
    pool threads, asleep between substeps, then wait for a vCPU to wake at every substep (docs/benchmarks.md,
    thirteenth session: water at 2 threads 1.26-1.37x plain against 1.64-1.80x polling 200 us)."""
    base = Path("/sys/devices/system/cpu/cpuidle")
    try:
        driver = (base / "current_driver").read_text().strip()
    except OSError:
        return ""
    poll = Path("/sys/module/haltpoll/parameters/guest_halt_poll_ns")
    if driver == "haltpoll" and poll.is_file():
        ns = poll.read_text().strip()
        note = ": an idle vCPU halts at once (2-thread speed-ups suffer; see docs/benchmarks.md)" if ns == "0" else ""
        return f"haltpoll, guest_halt_poll_ns {ns}{note}"
    return driver


def median(runs: list[dict], key: str) -> float | None:
    return statistics.median(r[key] for r in runs) if runs else None


def fmt(x: float | None, spec: str = ".3e") -> str:
    return "-" if x is None else format(x, spec)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rows", nargs="+", default=list(ROWS), choices=list(ROWS), help="rows to measure")
    ap.add_argument("--threads", nargs="+", type=int, default=[1, 2], help="CPU thread counts (default 1 2)")
    ap.add_argument("--repeats", type=int, default=3, help="runs per row, thread count and side (median)")
    ap.add_argument("--substeps", type=int, default=400, help="timed substeps (divided by quality^2)")
    ap.add_argument("--engine-only", action="store_true", help="skip Taichi's examples")
    ap.add_argument("--max-steal", type=float, default=0.05, metavar="SHARE",
                    help="run a measurement again (up to twice) when the host stole more than this share of the "
                         "CPUs' time in its window (default 0.05)")
    ap.add_argument("--baseline", metavar="CHECKOUT", help="also time the engine of another checkout "
                    "(e.g. a git worktree of main), alternating, and report new / baseline")
    ap.add_argument("--windows", type=int, default=5, help="timed windows per run, each from the scene's start; "
                    "the fastest counts (default 5; 1: a run's single window, as before the twenty-fourth session)")
    ap.add_argument("--window-budget", type=float, default=3.0, metavar="S",
                    help="no further window begins once a run's windows have taken S seconds (default 3)")
    ap.add_argument("--rounds", type=int, default=3, help="in-process rounds (windows at 1, T, T, 1 threads) in "
                    "each engine run at T > 1 threads: the `in proc.` speed-up (default 3; 0: none)")
    ap.add_argument("--worker", choices=["reference", "engine"], help=argparse.SUPPRESS)
    ap.add_argument("--row", choices=list(ROWS), help=argparse.SUPPRESS)
    ap.add_argument("--tree", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    WORKER_ARGS[:] = ["--windows", str(args.windows), "--window-budget", str(args.window_budget),
                      "--rounds", str(args.rounds), "--max-steal", str(args.max_steal)]
    if args.worker:
        if args.tree:
            use_checkout(args.tree)
        if args.worker == "reference":
            out = run_reference(args.row, args.threads[0], args.substeps, args.windows, args.window_budget,
                                args.max_steal)
        else:
            out = run_engine(args.row, args.threads[0], args.substeps, args.windows, args.window_budget,
                             args.rounds, args.max_steal)
        print(json.dumps(out))
        return 0
    load_before = os.getloadavg()
    print(f"load average before: {load_before[0]:.2f} {load_before[1]:.2f} {load_before[2]:.2f}  "
          f"({os.cpu_count()} cores)")
    idle = cpu_idle()
    if idle:
        print(f"cpuidle: {idle}")
    print(f"{'row':<9} {'threads':>7} {'particles':>9} {'taichi':>10} {'engine':>10} {'ratio':>6} "
          f"{'speedup':>7} {'machine':>7} {'first':>6} {'in proc.':>8} {'spread':>7} {'cpu/wall':>8} {'steal':>6} "
          f"{'startup':>7}"
          + (f" {'baseline':>10} {'new/base':>8}" if args.baseline else ""))
    results, most = [], max(args.threads)
    for row in args.rows:
        steps = max(20, args.substeps // ROWS[row].get("quality", 1) ** 2)
        with_ref = ROWS[row]["example"] is not None and not args.engine_only
        runs = {t: ([], [], []) for t in args.threads}  # per thread count: reference, engine, baseline runs
        machine = []  # the machine's own scaling to the most threads, once per repeat (benchmarks/core_scaling.py)
        for _ in range(args.repeats):  # alternate sides and thread counts so drifts in the machine's speed
            if most > 1 and (r := core_scaling(most)) is not None:
                machine.append(r)
            for threads in args.threads:  # hit every side and every thread count alike
                ref, ours, base = runs[threads]
                if with_ref:
                    ref.append(measure_unstolen("reference", row, threads, steps, args.max_steal))
                ours.append(measure_unstolen("engine", row, threads, steps, args.max_steal))
                if args.baseline:
                    base.append(measure_unstolen("engine", row, threads, steps, args.max_steal, tree=args.baseline))
        for threads in args.threads:
            ref, ours, base = runs[threads]
            r_ref, r_ours, r_base = median(ref, "rate"), median(ours, "rate"), median(base, "rate")
            one = runs[1][1] if 1 in runs else []
            # the speed-up over one thread: the median of each repeat's pair, run one after the other
            speedup = statistics.median(a["rate"] / b["rate"] for a, b in zip(ours, one, strict=True)) if one else None
            rates = [r["rate"] for r in ours]
            spread = (max(rates) - min(rates)) / r_ours  # of the engine's repeats, over their median
            cores = statistics.median(machine) if machine and threads == most else None
            # in one process: the median of every run's rounds (in_process)
            rounds = [x for r in ours for x in r.get("in_process", [])]
            in_proc = statistics.median(rounds) if rounds else None
            # the same from each run's first window alone (the statistic before the twenty-fourth session)
            first = (statistics.median(a["first_rate"] / b["first_rate"] for a, b in zip(ours, one, strict=True))
                     if one else None)
            res = {"row": row, "threads": threads, "particles": ours[0]["n"], "reference_rate": r_ref,
                   "engine_rate": r_ours, "ratio": r_ours / r_ref if r_ref else None, "speedup_vs_1": speedup,
                   "engine_spread": spread, "engine_rates": rates, "machine_scaling": cores,
                   "machine_scalings": machine if threads == most else [],
                   "speedup_first_window": first, "speedup_in_process": in_proc, "in_process_rounds": rounds,
                   "engine_window_rates": [r["window_rates"] for r in ours],
                   "reference_window_rates": [r["window_rates"] for r in ref],
                   "engine_cpu_wall": median(ours, "cpu_wall"), "reference_cpu_wall": median(ref, "cpu_wall"),
                   "engine_steal": median([r for r in ours if "steal" in r], "steal"),
                   "startup_s": median(ours, "startup"), "baseline_rate": r_base,
                   "new_over_baseline": r_ours / r_base if r_base else None,
                   "engine_schedules": [r.get("schedule") for r in ours],
                   "retried_for_steal": sum(r.get("retries", 0) for r in (*ref, *ours, *base))}
            results.append(res)
            line = (f"{row:<9} {threads:>7} {ours[0]['n']:>9} {fmt(r_ref):>10} {fmt(r_ours):>10} "
                    f"{fmt(res['ratio'], '.2f'):>6} {fmt(speedup, '.2f'):>7} {fmt(cores, '.2f'):>7} "
                    f"{fmt(first, '.2f'):>6} {fmt(in_proc, '.2f'):>8} {100 * spread:>5.0f} % "
                    f"{fmt(res['engine_cpu_wall'], '.2f'):>8} "
                    f"{fmt(None if res['engine_steal'] is None else 100 * res['engine_steal'], '.1f'):>4} % "
                    f"{fmt(res['startup_s'], '.1f'):>7}")
            if args.baseline:
                line += f" {fmt(r_base):>10} {fmt(res['new_over_baseline'], '.2f'):>8}"
            unpinned = res["engine_schedules"].count("pool")
            if unpinned:  # the pool's threads could not be told apart at start-up: the pool's own schedule
                line += f"   ({unpinned} of {len(ours)} runs unpinned: the pool's schedule)"
            if res["retried_for_steal"]:
                line += f"   ({res['retried_for_steal']} runs again: host steal over {100 * args.max_steal:.0f} %)"
            print(line, flush=True)
    load_after = os.getloadavg()
    print(f"load average after: {load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f}")
    print(json.dumps({"unit": "particle-substeps/s", "load_before": load_before, "load_after": load_after,
                      "cores": os.cpu_count(), "cpuidle": idle, "rows": results}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
