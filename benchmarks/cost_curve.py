"""Cost per particle against particle count: particle-substeps per second from 1e4 to 1e6 particles (2D)
and 1e4 to 5e5 (3D), and the fitted exponent of substep time against N (1: flat cost per particle).

The scene grows with N at a fixed particle density: an elastic block (corotated, E = 1e5 Pa, 1000 kg/m^3,
side 0.4 m, a lattice of 4 particles per cell in 2D, 8 in 3D) falling onto the floor of a 1 m box whose
grid is refined with N, so particles per cell, the body's share of the box and the physics stay alike and
only the resolution changes. Each point runs in its own process (one Taichi runtime per process), at each
thread count in turn, `--repeats` times (the median rate is kept, with the range); with --baseline the
engine of another checkout is timed alternately beside it.

    python benchmarks/cost_curve.py                                  # 2D and 3D, 2 threads
    python benchmarks/cost_curve.py --threads 1 2 --repeats 3 --figure docs/figures/cost_curve.png
    python benchmarks/cost_curve.py --baseline /path/to/other/checkout   # before/after, same run

The last line printed is one JSON object (points, fitted exponents, load average before and after).
"""

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from throughput import timed, use_checkout  # noqa: E402 - the sibling benchmark's helpers

COUNTS = {2: [1e4, 3e4, 1e5, 3e5, 1e6], 3: [1e4, 3e4, 1e5, 2e5, 5e5]}
PPC = {2: 4, 3: 8}
SIDE = 0.4  # m, the block's side


def scene(dim: int, n_target: float):
    import numpy as np

    from engine import Domain, Elastic, ParticleSet

    per_side = max(2, round(n_target ** (1.0 / dim)))
    cells = per_side / PPC[dim] ** (1.0 / dim)  # cells across the block
    n_grid = max(16, round(cells / SIDE))
    g = (np.arange(per_side) + 0.5) / per_side * SIDE
    pos = np.stack(np.meshgrid(*[g] * dim, indexing="ij"), axis=-1).reshape(-1, dim) + 0.3
    pos[:, 1] -= 0.2  # start near the floor: a short fall, then a body on the floor
    domain = Domain(dim=dim, size=(1.0,) * dim, n_grid=n_grid)
    return domain, [ParticleSet("block", pos, Elastic(E=1e5, nu=0.3, density=1000.0), volume=SIDE**dim)]


def run_point(dim: int, n_target: float, threads: int, seconds: float) -> dict:
    from engine import Simulation

    domain, objects = scene(dim, n_target)
    sim = Simulation(domain, objects, threads=threads)
    sim.advance(1e-3)  # compiles, bins, settles the time step
    import taichi as ti

    ti.sync()
    steps = max(10, int(seconds * 3e6 / objects[0].n))  # about `seconds` at 3e6 particle-substeps/s
    dt = sim._next_dt(math.inf)[0]
    steps0 = sim.step_count
    t0, c0 = time.perf_counter(), time.process_time()
    sim.advance(sim.t + steps * dt)
    ti.sync()
    out = timed(sim.n_active, sim.step_count - steps0, t0, c0)
    return dict(out, dim=dim, n_grid=domain.n_grid, nodes=int(math.prod(sim.grid_shape)))


def measure(dim: int, n: float, threads: int, seconds: float, tree: str | None) -> dict:
    tree = str(Path(tree or Path(__file__).resolve().parents[1]).resolve())  # default: this checkout
    cmd = [sys.executable, __file__, "--worker", str(dim), str(n), "--threads", str(threads),
           "--seconds", str(seconds), "--tree", tree]
    out = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{dim}D N={n:g} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def exponent(points: list[dict]) -> float:
    """Least-squares slope of log(substep time) against log(N)."""
    import numpy as np

    n = np.array([p["n"] for p in points], float)
    t = n / np.array([p["rate"] for p in points], float)
    return float(np.polyfit(np.log(n), np.log(t), 1)[0])


def figure(results: dict, path: str, names: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9.0, 4.6))
    keys = sorted({(dim, threads) for dim, _, threads in results})
    colours = {k: f"C{i}" for i, k in enumerate(keys)}  # a colour per dimension and thread count
    for (dim, side, threads), pts in results.items():
        if not pts:
            continue
        rate = [p["rate"] for p in pts]
        spread = [[r - p["rate_range"][0] for r, p in zip(rate, pts, strict=True)],
                  [p["rate_range"][1] - r for r, p in zip(rate, pts, strict=True)]]
        ax.errorbar([p["n"] for p in pts], rate, yerr=spread, capsize=3, color=colours[(dim, threads)],
                    marker="o" if side == "engine" else "s", linestyle="-" if side == "engine" else "--",
                    label=f"{dim}D, {threads} thread{'s' * (threads > 1)}, {names[side]} "
                          f"(time ~ N^{exponent(pts):.2f})")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("particles N")
    ax.set_ylabel("particle-substeps per second")
    ax.set_title("Cost per particle against N (elastic block, fixed particles per cell)\n"
                 "median of the repeats, bars: their range", fontsize="medium")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dims", nargs="+", type=int, default=[2, 3], choices=[2, 3])
    ap.add_argument("--threads", type=int, nargs="+", default=[2],
                    help="CPU thread counts, each point run at each in turn (default 2)")
    ap.add_argument("--seconds", type=float, default=3.0, help="rough timed seconds per point")
    ap.add_argument("--repeats", type=int, default=1, help="runs per point and side, in turn (the median is kept)")
    ap.add_argument("--baseline", metavar="CHECKOUT", help="also time the engine of another checkout, alternating")
    ap.add_argument("--baseline-name", default="baseline", help="the baseline's name in the figure")
    ap.add_argument("--figure", metavar="PNG", help="draw rate against N into this file")
    ap.add_argument("--worker", nargs=2, help=argparse.SUPPRESS)
    ap.add_argument("--tree", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        if args.tree:
            use_checkout(args.tree)
        print(json.dumps(run_point(int(args.worker[0]), float(args.worker[1]), args.threads[0], args.seconds)))
        return 0
    load_before = os.getloadavg()
    print(f"load average before: {load_before[0]:.2f}  threads {' '.join(map(str, args.threads))}")
    results: dict = {}
    sides = [("engine", None)] + ([("baseline", args.baseline)] if args.baseline else [])
    for dim in args.dims:
        for n in COUNTS[dim]:
            runs: dict = {}
            for _ in range(args.repeats):  # every thread count and side in turn, then again
                for threads in args.threads:
                    for side, tree in sides:
                        p = measure(dim, n, threads, args.seconds, tree)
                        runs.setdefault((dim, side, threads), []).append(p)
                        print(f"{dim}D {side:<8} T={threads} N={p['n']:>8} grid {p['n_grid']:>5}^{dim} "
                              f"rate {p['rate']:.3e} cpu/wall {p['cpu_wall']:.2f} load {os.getloadavg()[0]:.2f}",
                              flush=True)
            for key, ps in runs.items():  # the median run of each (its rate the median of the repeats)
                rates = [q["rate"] for q in ps]
                median = sorted(ps, key=lambda q: q["rate"])[(len(ps) - 1) // 2]
                results.setdefault(key, []).append(dict(median, rate=statistics.median(rates),
                                                        rate_range=[min(rates), max(rates)]))
    summary = {f"{dim}d_{side}_{threads}t": {"exponent": exponent(pts),
                                             "rate_ratio_last_first": pts[-1]["rate"] / pts[0]["rate"],
                                             "points": pts} for (dim, side, threads), pts in results.items()}
    for key, v in summary.items():
        print(f"{key}: time ~ N^{v['exponent']:.3f}, rate at the largest N over the smallest "
              f"{v['rate_ratio_last_first']:.2f}")
    if args.figure:
        figure(results, args.figure, {"engine": "this engine", "baseline": args.baseline_name})
    load_after = os.getloadavg()
    print(json.dumps({"unit": "particle-substeps/s", "threads": args.threads, "load_before": load_before,
                      "load_after": load_after, "curves": summary}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
