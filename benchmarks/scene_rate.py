"""Substep rate of the study scenes as a sweep runs them, before/after: this checkout against another.

Each scene runs in its own process (one Taichi runtime per process) with the given thread count: built
from its YAML (with the sweep point's `--set` overrides), stepped for `--warmup` s of simulated time
(compilation, the first binning), then timed over the next `--span` s with the scene's own adaptive time
step. Sides alternate (this checkout, then `--baseline`), repeated `--repeats` times; the median is
reported. Metric: particle-substeps per second, with the ms per substep, CPU time over wall time, and the
share of the grid's nodes the substeps touch (the touched box, where the checkout has one).

Default scenes: the block drop of the Young's modulus study (6,400 particles in a 128 x 168 node grid) and
the particle-count study's ball into target at N = 5,000 and 50,000 (elastic target, consistent masses).

    python benchmarks/scene_rate.py --baseline /path/to/old/checkout
    python benchmarks/scene_rate.py --threads 2 --repeats 5

The last line printed is one JSON object.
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from throughput import timed, use_checkout  # noqa: E402 - the sibling benchmark's helpers

ROOT = Path(__file__).resolve().parents[1]
SCENES = {
    "block_drop": ("configs/studies/block_drop.yaml", {}),
    "ball_target_5k": ("configs/studies/ball_into_target.yaml", {"objects.target.sampling.count": 5000}),
    "ball_target_50k": ("configs/studies/ball_into_target.yaml", {"objects.target.sampling.count": 50000}),
}


def run_point(name: str, threads: int, warmup: float, span: float) -> dict:
    import numpy as np
    import taichi as ti

    from experiments.scene import load_scene

    path, sets = SCENES[name]
    sim = load_scene(str(ROOT / path), sets=sets).build(threads=threads)
    sim.advance(warmup)
    ti.sync()
    steps0 = sim.step_count
    t0, c0 = time.perf_counter(), time.process_time()
    sim.advance(sim.t + span)
    ti.sync()
    out = timed(sim.n_active, sim.step_count - steps0, t0, c0)
    box = getattr(sim.solver, "box", None)
    share = None
    if box is not None:
        b = box.to_numpy()
        lo, hi = b[0] if b.ndim == 3 else b  # (worlds, 2, dim) since the engine has worlds
        share = float(np.prod(np.maximum(hi - lo, 0)) / np.prod(sim.grid_shape))
    return dict(out, scene=name, substeps=sim.step_count - steps0, ms_per_substep=1e3 * sim.n_active / out["rate"],
                nodes=int(np.prod(sim.grid_shape)), box_share=share)


def measure(name: str, threads: int, warmup: float, span: float, tree: str | None) -> dict:
    tree = str(Path(tree or ROOT).resolve())
    cmd = [sys.executable, __file__, "--worker", name, "--threads", str(threads), "--warmup", str(warmup),
           "--span", str(span), "--tree", tree]
    out = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=tree)
    if out.returncode != 0:
        raise RuntimeError(f"{name} ({tree}) failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES))
    ap.add_argument("--threads", type=int, default=1, help="Taichi CPU threads (default 1, as sweep points run)")
    ap.add_argument("--repeats", type=int, default=3, help="runs per scene and side (median)")
    ap.add_argument("--warmup", type=float, default=0.02, help="simulated s before timing (default 0.02)")
    ap.add_argument("--span", type=float, default=0.05, help="simulated s timed (default 0.05)")
    ap.add_argument("--baseline", metavar="CHECKOUT", help="also time the engine of another checkout, alternating")
    ap.add_argument("--worker", choices=list(SCENES), help=argparse.SUPPRESS)
    ap.add_argument("--tree", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        if args.tree:
            use_checkout(args.tree)
        print(json.dumps(run_point(args.worker, args.threads, args.warmup, args.span)))
        return 0
    load_before = os.getloadavg()
    print(f"load average before: {load_before[0]:.2f}  threads {args.threads}")
    sides = [("engine", None)] + ([("baseline", args.baseline)] if args.baseline else [])
    rows = []
    for name in args.scenes:
        runs: dict = {side: [] for side, _ in sides}
        for _ in range(args.repeats):
            for side, tree in sides:
                runs[side].append(measure(name, args.threads, args.warmup, args.span, tree))
        row = {"scene": name}
        for side, pts in runs.items():
            row[side] = {"rate": statistics.median(p["rate"] for p in pts),
                         "ms_per_substep": statistics.median(p["ms_per_substep"] for p in pts),
                         "cpu_wall": statistics.median(p["cpu_wall"] for p in pts),
                         "particles": pts[0]["n"], "nodes": pts[0]["nodes"], "box_share": pts[0]["box_share"]}
        if args.baseline:
            row["new_over_baseline"] = row["engine"]["rate"] / row["baseline"]["rate"]
        e = row["engine"]
        share = f"{e['box_share']:.2f}" if e["box_share"] is not None else "-"
        line = (f"{name:<16} particles {e['particles']:>7} nodes {e['nodes']:>7} box share {share} "
                f"rate {e['rate']:.3e} ({e['ms_per_substep']:.3f} ms/substep, cpu/wall {e['cpu_wall']:.2f})")
        if args.baseline:
            b = row["baseline"]
            line += f"  baseline {b['rate']:.3e} ({b['ms_per_substep']:.3f} ms)"
            line += f"  new/base {row['new_over_baseline']:.2f}"
        print(line, flush=True)
        rows.append(row)
    load_after = os.getloadavg()
    print(f"load average after: {load_after[0]:.2f}")
    print(json.dumps({"unit": "particle-substeps/s", "threads": args.threads, "load_before": load_before,
                      "load_after": load_after, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
